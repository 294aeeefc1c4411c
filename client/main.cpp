// shape-client: thin main. Parses flags and calls the command functions.
#include <CLI/CLI.hpp>
#include <iostream>

#include "describe_command.h"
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
  } catch (const shape::Error& e) {
    std::cerr << "error (" << shape::errorCodeName(e.code()) << "): " << e.what() << "\n";
    return 1;
  }
  return 0;
}
