// Every parameter of the retrieval method, with the defaults a user gets, and the one-line
// descriptions stored with a database and its vocabularies.
#pragma once

#include <string>
#include <vector>

#include "bof/pyramid.h"
#include "bof/vocabulary.h"
#include "descriptors/descriptor.h"
#include "fsg/fsg_descriptor.h"
#include "mesh/prepare_mesh.h"
#include "retrieval/diffusion.h"
#include "spectral/eigenbasis.h"

namespace shape {

struct RetrievalOptions {
  PrepareOptions prepare;  // decimation (0 = keep) and area normalisation
  EigenOptions eigen;      // k = 150 eigenpairs
  // The point-signature channels: descriptor.type, then the fused ones (late fusion: each
  // gets its own vocabulary and histograms, weighted so that every channel contributes the
  // same mean distance; a shape's vector holds them side by side in every partition).
  // Default SGWS alone (docs/design.md "SGWS alone at 256 words").
  DescriptorOptions descriptor;
  std::vector<DescriptorType> fused;
  // Instead of the spectral channels: the feature structural graph descriptor alone
  // (core/fsg/), with these options.
  bool use_fsg = false;
  FsgOptions fsg;
  VocabularyOptions vocabulary;   // 256 words per channel
  Coding coding = Coding::kSoft;  // kernel codebook
  PyramidOptions pyramid;         // levels, level combination, per-level metric
  bool area_weighted = false;     // weight each vertex's code by its lumped mass
  // Query expansion: rank by the mean of the query's distances and those of its m nearest
  // shapes, (d(q, x) + Σ_i d(n_i, x)) / (m + 1); 0 = plain distances. Not in the paper
  // (docs/design.md). A query-time option, so it is not part of describeOptions(). Off by
  // default: diffusion re-ranking measured better on every development set.
  int query_expansion = 0;
  // Diffusion re-ranking of the (expanded) distances over the query's 100 nearest, 10
  // neighbours per node, α = 0.7 (retrieval/diffusion.h; docs/design.md "Diffusion's α").
  // A query-time option too.
  DiffusionOptions diffusion{10, 0.7, 100};
  // Local scaling of the histogram distances before any re-ranking: each shape's σ is its
  // histogram distance to its local_scale-th nearest other shape (retrieval/local_scale.h);
  // 0 = off. Not in the paper (docs/design.md "Local scaling"). A query-time option too.
  int local_scale = 20;
  // Cap on k as a fraction of a shape's vertex count (0 = no cap): on coarse meshes the
  // upper spectrum is discretisation, not shape. By Weyl's law (λ_l ≈ 4πl/A) 12 % keeps the
  // eigenpairs whose wavelength 2π/√λ spans at least 4.8 edges of a mesh of equilateral
  // triangles (docs/design.md).
  double k_fraction = 0.12;
  // The same criterion measured on each mesh instead (0 = off): keep the eigenpairs whose
  // wavelength spans at least this many of the mesh's mean edge lengths h, λ h² ≤ (2π/s)²,
  // the product that bounds a linear element's relative eigenvalue error. It varies k
  // between meshes of one vertex count and measured no better (docs/design.md).
  double edges_per_wavelength = 0;
  // The geodesic channel's features: the magnitudes of the geodesic distance kernel's
  // eigenvalues (descriptors/geodesic_spectrum.h), computed on a copy of each mesh simplified to
  // at most this many faces; 0 = none. Which of them a vector uses is pyramid.geodesic.
  int geodesic_faces = 1000;
  RetrievalOptions() {
    descriptor.sgws.resolution = 3;
    vocabulary.size = 256;
    pyramid.levels = 1;
    pyramid.combine = Combine::kSum;
    pyramid.distance = HistogramDistance::kChi2;
    pyramid.spectrum = 80;  // the spectrum channel over up to 80 eigenvalues (docs/design.md)
    pyramid.geodesic = 80;  // the geodesic channel over the kernel's 80 largest (docs/design.md)
    pyramid.global_weight = 0.7;  // each global channel at 0.7 of a descriptor channel
  }
};

// A one-line description of the options that change a histogram (stored with vocabularies).
std::string describeOptions(const RetrievalOptions& options);

// describeOptions and the query-time options (query expansion): what a ranking depends on.
std::string describeAllOptions(const RetrievalOptions& options);

// The part of describeOptions that shapes a spectrum and a point descriptor (everything
// before the vocabulary): a database holds features of one such kind only.
std::string describeFeatureOptions(const RetrievalOptions& options);

// `base` with the feature options of a describeFeatureOptions() line (a database's): faces, k,
// k_fraction, edges_per_wavelength, mass, descriptor and the SGWS settings. Throws
// Error(kInvalidArgument) for a line it cannot read back exactly (an unknown key or value,
// the FSG descriptor) or with a value outside the command lines' bounds, naming the line.
RetrievalOptions withFeatureOptions(const RetrievalOptions& base, const std::string& description);

// The eigen options used to solve a mesh: k capped by k_fraction and, with
// edges_per_wavelength, by Weyl's prediction of the resolved count (with a margin, so that
// resolvedEigenpairs can cut on the computed eigenvalues).
EigenOptions eigenOptionsFor(const RetrievalOptions& options, const Mesh& mesh);

// The eigenpairs eigenOptionsFor gives a mesh of this many vertices by the cap and k_fraction
// alone (edges_per_wavelength, which needs the geometry, left out).
int eigenpairsForVertices(const RetrievalOptions& options, int vertices);

// How many of `values` (ascending) the mesh resolves: those with λ h² ≤ (2π/s)² for the
// mesh's mean edge length h and s = edges_per_wavelength (all when s = 0), at least 8.
int resolvedEigenpairs(const Eigen::VectorXd& values, const RetrievalOptions& options,
                       const Mesh& mesh);

// One DescriptorOptions per spectral channel: descriptor, then a copy for each fused type
// ({} with use_fsg).
std::vector<DescriptorOptions> channelOptions(const RetrievalOptions& options);

// "sgws", "sgws+sihks" or "fsg": the channels by name.
std::string descriptorChannelsName(const RetrievalOptions& options);
// Parses that form into descriptor.type, fused and use_fsg; throws Error(kInvalidArgument)
// for an unknown name, a repeated one, or fsg fused with anything.
void setDescriptorChannels(RetrievalOptions& options, const std::string& names);

// Columns of each descriptor channel ({} for FSG, whose width varies).
std::vector<int> channelDimensions(const RetrievalOptions& options);

}  // namespace shape
