// The geodesic spectrum of a shape: the eigenvalues of its geodesic distance kernel, a global
// signature beside the Laplace–Beltrami spectrum (after the spectral decomposition of the
// geodesic distance matrix, SD-GDM, of Smeets et al. 2012, "Isometric deformation invariant
// 3D shape recognition"). Isometries keep geodesic distances, so it is pose-invariant; and
// where two parts of a shape touch and are fused (a handle of contact), geodesic distances
// change only between the parts near the contact, where a Laplace–Beltrami eigenvalue can
// vanish from the spectrum altogether (docs/design.md "Geodesic channel").
#pragma once

#include <Eigen/Core>

#include "mesh/mesh.h"

namespace shape {

struct GeodesicSpectrumOptions {
  int terms = 100;       // magnitudes returned, largest first (fewer on smaller meshes)
  int max_faces = 1000;  // the kernel is built on a copy simplified to at most this many faces
};

// For a unit-area mesh: the mesh is simplified to at most max_faces faces by quadric
// decimation (as --faces does) and scaled back to unit area; g(x, y) is the geodesic distance
// between its vertices x and y along the edge graph with a shortcut across each pair of
// faces (a straight segment in the two faces unfolded; Dijkstra, mesh/geodesic_distance.h), m the
// barycentric lumped masses. The kernel K = M^½ G M^½ (#V by #V, symmetric) discretises the
// integral operator f ↦ ∫ g(·, y) f(y) dA(y), so its eigenvalues depend on the surface, not on
// the vertex count. Returns the min(terms, #V) largest magnitudes |μ_i| of K, descending, each
// at least 1e-12 of the largest. Vertices on different connected pieces are put at the
// largest distance within a piece. A copy still above max(max_faces, 64) vertices (a mesh of
// many pieces or handles, which decimation keeps) gets no magnitudes (an empty vector), so the
// kernel never exceeds that size. Deterministic; O(#V² log #V) for the distances and O(#V³)
// for the eigenvalues of at most about max_faces / 2 vertices in a closed piece. Throws
// Error(kInvalidArgument) when terms < 1 or max_faces < 4, and what decimateMesh throws.
Eigen::VectorXd geodesicSpectrum(const Mesh& mesh, const GeodesicSpectrumOptions& options = {});

}  // namespace shape
