// shape-client: thin main. Parses flags and calls the command functions.
#include <CLI/CLI.hpp>
#include <iostream>

#include "describe_command.h"
#include "evaluate_command.h"
#include "util/error.h"

int main(int argc, char** argv) {
  CLI::App app{"shape-client: non-rigid 3D shape retrieval (spectral graph wavelet signatures)"};
  app.require_subcommand(1);

  shape::DescribeArgs d;
  std::string descriptor = "sgws", mass = "barycentric", scales = "paper";
  auto* describe = app.add_subcommand(
      "describe", "Read a mesh and print its repairs, Laplace-Beltrami spectrum and timings");
  describe->add_option("MESH", d.mesh_path, "Mesh file (.off, .obj, .ply, .stl)")->required();
  describe->add_option("--k", d.eigen.k, "Number of eigenpairs (capped at #V - 1)")
      ->default_val(150)->check(CLI::Range(1, 100000));
  describe->add_option("--descriptor", descriptor, "Point signature: sgws, hks, wks, sihks")
      ->default_val("sgws")->check(CLI::IsMember({"sgws", "hks", "wks", "sihks"}));
  describe->add_option("--R", d.descriptor.sgws.resolution, "SGWS resolution R")
      ->default_val(2)->check(CLI::Range(1, 12));
  describe->add_option("--scales", scales, "SGWS scale variant: paper or authors")
      ->default_val("paper")->check(CLI::IsMember({"paper", "authors"}));
  describe->add_option("--mass", mass, "Lumped mass: barycentric or voronoi")
      ->default_val("barycentric")->check(CLI::IsMember({"barycentric", "voronoi"}));
  describe->add_option("--faces", d.prepare.target_faces,
                       "Decimate to at most this many faces first (0 = keep)")
      ->default_val(0)->check(CLI::NonNegativeNumber);
  describe->add_option("--out", d.out_csv, "Write the #V x d descriptor matrix as CSV");
  describe->add_flag("--json", d.json, "Print one JSON object instead of the report");

  shape::EvaluateArgs ev;
  std::string ev_descriptor = "sgws", ev_coding, ev_combine, ev_distance, ev_scales = "paper";
  bool local = false;
  auto* evaluate = app.add_subcommand(
      "evaluate", "SHREC-style retrieval evaluation of a labelled data set (NN, FT, ST, E, DCG)");
  evaluate->add_option("DATASET", ev.dataset,
                       "Folder of meshes with labels.tsv or a .cla file (meshes/ subfolder ok)")
      ->required();
  evaluate->add_flag("--local", local, "Compute everything in this process");
  evaluate->add_option("--labels", ev.labels, "Label file (labels.tsv or .cla) to use");
  evaluate->add_option("--descriptor", ev_descriptor, "Point signature: sgws, hks, wks, sihks")
      ->default_val("sgws")->check(CLI::IsMember({"sgws", "hks", "wks", "sihks"}));
  evaluate->add_option("--R", ev.options.descriptor.sgws.resolution, "SGWS resolution R")
      ->default_val(ev.options.descriptor.sgws.resolution)->check(CLI::Range(1, 12));
  evaluate->add_option("--scales", ev_scales, "SGWS scale variant: paper or authors")
      ->default_val("paper")->check(CLI::IsMember({"paper", "authors"}));
  evaluate->add_flag("--dedup", ev.options.descriptor.sgws.drop_duplicates,
                     "Drop SGWS's duplicate columns");
  evaluate->add_option("--levels", ev.options.pyramid.levels, "ISPM levels 0..L (0 = no partitions)")
      ->default_val(ev.options.pyramid.levels)->check(CLI::Range(0, 7));
  evaluate->add_option("--combine", ev_combine, "Level combination: single, sum, spm")
      ->default_val(shape::combineName(ev.options.pyramid.combine))
      ->check(CLI::IsMember({"single", "sum", "spm"}));
  evaluate->add_option("--vocab", ev.options.vocabulary.size, "Vocabulary size")
      ->default_val(ev.options.vocabulary.size)->check(CLI::Range(2, 4096));
  evaluate->add_option("--coding", ev_coding, "Coding: hard, soft, uncertainty")
      ->default_val(shape::codingName(ev.options.coding))
      ->check(CLI::IsMember({"hard", "soft", "uncertainty"}));
  evaluate->add_option("--distance", ev_distance, "Histogram distance: l1, l2, chi2")
      ->default_val(shape::histogramDistanceName(ev.options.pyramid.distance))
      ->check(CLI::IsMember({"l1", "l2", "chi2"}));
  evaluate->add_option("--k", ev.options.eigen.k, "Eigenpairs per shape")
      ->default_val(ev.options.eigen.k)->check(CLI::Range(2, 100000));
  evaluate->add_option("--k-fraction", ev.options.k_fraction,
                       "Cap k at this fraction of each mesh's vertex count (0 = no cap)")
      ->default_val(ev.options.k_fraction)->check(CLI::Range(0.0, 1.0));
  evaluate->add_option("--faces", ev.options.prepare.target_faces,
                       "Simplify every mesh to at most N faces first (0 = keep)")
      ->default_val(0)->check(CLI::NonNegativeNumber);
  evaluate->add_option("--seed", ev.options.vocabulary.seed, "k-means seed")
      ->default_val(ev.options.vocabulary.seed);
  bool raw = false;
  evaluate->add_flag("--raw-descriptors", raw,
                     "Do not L2-normalize descriptors before coding (SPEC says normalize)");
  evaluate->add_flag("--area-weighted", ev.options.area_weighted,
                     "Weight each vertex's code by its area");
  evaluate->add_option("--cache", ev.cache_dir,
                       "Spectrum cache folder (default $XDG_CACHE_HOME/shape-retrieval)");
  evaluate->add_flag("--no-cache", ev.no_cache, "Neither read nor write the spectrum cache");
  evaluate->add_flag("--json", ev.json, "Print one JSON object instead of the table");
  evaluate->add_option("--plot", ev.plot_svg, "Write the precision-recall curve as SVG");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  try {
    if (describe->parsed()) {
      d.descriptor.type = shape::parseDescriptorType(descriptor);
      d.eigen.mass = mass == "voronoi" ? shape::MassType::kMixedVoronoi
                                       : shape::MassType::kBarycentric;
      d.descriptor.sgws.scales =
          scales == "authors" ? shape::SgwsScales::kAuthors : shape::SgwsScales::kPaper;
      return shape::runDescribe(d, std::cout, std::cerr);
    }
    if (evaluate->parsed()) {
      if (!local) {
        std::cerr << "error (invalid_argument): evaluate needs --local (the --server form "
                     "comes with the retrieval service)\n";
        return 2;
      }
      ev.options.descriptor.type = shape::parseDescriptorType(ev_descriptor);
      ev.options.descriptor.sgws.scales =
          ev_scales == "authors" ? shape::SgwsScales::kAuthors : shape::SgwsScales::kPaper;
      ev.options.coding = shape::parseCoding(ev_coding);
      ev.options.vocabulary.normalize_rows = !raw;
      ev.options.pyramid.combine = shape::parseCombine(ev_combine);
      ev.options.pyramid.distance = shape::parseHistogramDistance(ev_distance);
      return shape::runEvaluate(ev, std::cout, std::cerr);
    }
  } catch (const shape::Error& e) {
    std::cerr << "error (" << shape::errorCodeName(e.code()) << "): " << e.what() << "\n";
    return 1;
  }
  return 0;
}
