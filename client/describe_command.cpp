#include "describe_command.h"

#include <CLI/CLI.hpp>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <ostream>

#include "command_util.h"
#include "mesh/write_mesh.h"
#include "util/error.h"
#include "util/timer.h"

namespace shape {

int runDescribe(const DescribeArgs& args, std::ostream& out, std::ostream& err) {
  return guardCommand(err, [&]() -> int {
    Stopwatch watch;
    const PreparedMesh pm = loadMesh(args.mesh_path, args.prepare);
    if (!args.mesh_out.empty()) writeMesh(args.mesh_out, pm.mesh);
    const double t_load = watch.lap();
    const Eigen::SparseMatrix<double> C = cotanStiffness(pm.mesh);
    const Eigen::VectorXd M = lumpedMass(pm.mesh, args.eigen.mass);
    const double t_ops = watch.lap();
    const Eigenbasis basis = computeEigenbasis(C, M, args.eigen);
    const double t_eig = watch.lap();
    const Eigen::MatrixXd desc = computeDescriptor(basis, args.descriptor);
    const double t_desc = watch.lap();
    if (!args.out_csv.empty()) {
      std::ofstream csv(args.out_csv);
      if (!csv) throw Error(ErrorCode::kIo, "cannot write '" + args.out_csv + "'");
      csv << std::setprecision(17);
      for (Eigen::Index i = 0; i < desc.rows(); ++i) {
        for (Eigen::Index j = 0; j < desc.cols(); ++j) csv << (j ? "," : "") << desc(i, j);
        csv << '\n';
      }
      if (!csv) throw Error(ErrorCode::kIo, "writing '" + args.out_csv + "' failed");
    }
    const double t_write = watch.lap();

    if (args.json) {
      nlohmann::json j;
      j["mesh"] = args.mesh_path;
      j["format"] = pm.read.format;
      j["vertices"] = pm.mesh.numVertices();
      j["faces"] = pm.mesh.numFaces();
      j["components"] = pm.repairs.components;
      j["original_area"] = pm.original_area;
      j["faces_before_decimation"] = pm.faces_before_decimation;
      j["faces_left_out"] = pm.faces_left_out;
      j["repairs"] = {{"duplicate_vertices", pm.repairs.duplicate_vertices},
                      {"unreferenced_vertices", pm.repairs.unreferenced_vertices},
                      {"degenerate_faces", pm.repairs.degenerate_faces},
                      {"duplicate_faces", pm.repairs.duplicate_faces},
                      {"polygons_triangulated", pm.read.polygons_triangulated}};
      j["eigenvalues"] =
          std::vector<double>(basis.values.data(), basis.values.data() + basis.values.size());
      j["max_residual"] = basis.max_residual;
      j["relative_residual"] = basis.relative_residual;
      j["orthonormality_error"] = basis.orthonormality_error;
      j["solver"] = basis.method;
      j["descriptor"] = descriptorTypeName(args.descriptor.type);
      j["descriptor_dimension"] = desc.cols();
      j["seconds"] = {{"load", t_load},      {"operators", t_ops},
                      {"eigensolve", t_eig}, {"descriptor", t_desc},
                      {"write", t_write},    {"total", t_load + t_ops + t_eig + t_desc + t_write}};
      out << j.dump(2) << '\n';
      return 0;
    }
    out << args.mesh_path << " (" << pm.read.format << ")\n"
        << "  vertices " << pm.mesh.numVertices() << ", faces " << pm.mesh.numFaces()
        << ", components " << pm.repairs.components << ", area before normalisation "
        << pm.original_area << "\n";
    if (pm.faces_before_decimation != pm.mesh.numFaces())
      out << "  decimated from " << pm.faces_before_decimation << " faces\n";
    if (pm.faces_left_out > 0)
      out << "  left out of the decimation: " << pm.faces_left_out
          << " faces on non-manifold edges or vertices\n";
    auto repairs = pm.repairs.describe();
    if (pm.read.polygons_triangulated)
      repairs.push_back("triangulated polygons: " + std::to_string(pm.read.polygons_triangulated));
    out << "  repairs: " << (repairs.empty() ? "none" : "") << "\n";
    for (const auto& r : repairs) out << "    " << r << "\n";
    out << "  eigenvalues (" << basis.size() << ", unit-area mesh, " << basis.method << "):\n";
    out << std::setprecision(6);
    for (int l = 0; l < basis.size(); ++l)
      out << (l % 8 == 0 ? "    " : " ") << basis.values[l] << ((l % 8 == 7) ? "\n" : "");
    if (basis.size() % 8) out << "\n";
    out << "  max residual ‖Cφ-λMφ‖ " << basis.max_residual << " (relative "
        << basis.relative_residual << "), M-orthonormality error " << basis.orthonormality_error
        << "\n";
    out << "  descriptor " << descriptorTypeName(args.descriptor.type) << ": " << desc.rows()
        << " x " << desc.cols() << (args.out_csv.empty() ? "" : " written to " + args.out_csv)
        << "\n";
    out << "  seconds: load " << t_load << ", operators " << t_ops << ", eigensolve " << t_eig
        << ", descriptor " << t_desc << "\n";
    return 0;
  });
}

ClientCommand addDescribeCommand(CLI::App& app) {
  struct Args {
    DescribeArgs describe;
    std::string descriptor = "sgws", mass = "barycentric", scales = "paper";
  };
  auto a = std::make_shared<Args>();
  DescribeArgs& d = a->describe;
  CLI::App* c = app.add_subcommand(
      "describe", "Read a mesh and print its repairs, Laplace-Beltrami spectrum and timings");
  c->add_option("MESH", d.mesh_path, "Mesh file (.off, .obj, .ply, .stl)")->required();
  c->add_option("--k", d.eigen.k, "Number of eigenpairs (capped at #V - 1)")
      ->default_val(150)
      ->check(CLI::Range(1, 100000));
  c->add_option("--descriptor", a->descriptor, "Point signature: sgws, hks, wks, sihks")
      ->default_val("sgws")
      ->check(CLI::IsMember({"sgws", "hks", "wks", "sihks"}));
  c->add_option("--R", d.descriptor.sgws.resolution, "SGWS resolution R")
      ->default_val(2)
      ->check(CLI::Range(1, 12));
  c->add_option("--scales", a->scales, "SGWS scale variant: paper or authors")
      ->default_val("paper")
      ->check(CLI::IsMember({"paper", "authors"}));
  c->add_option("--mass", a->mass, "Lumped mass: barycentric or voronoi")
      ->default_val("barycentric")
      ->check(CLI::IsMember({"barycentric", "voronoi"}));
  c->add_option("--faces", d.prepare.target_faces,
                "Decimate to at most this many faces first (0 = keep)")
      ->default_val(0)
      ->check(CLI::NonNegativeNumber);
  c->add_option("--out", d.out_csv, "Write the #V x d descriptor matrix as CSV");
  c->add_option("--mesh-out", d.mesh_out,
                "Write the mesh the spectrum is computed on (.obj, .off or .ply): repaired, "
                "decimated and at unit area");
  c->add_flag("--json", d.json, "Print one JSON object instead of the report");
  return {c, [a](Connection&) {
            DescribeArgs& d = a->describe;
            d.descriptor.type = parseDescriptorType(a->descriptor);
            d.eigen.mass = a->mass == "voronoi" ? MassType::kMixedVoronoi : MassType::kBarycentric;
            d.descriptor.sgws.scales =
                a->scales == "authors" ? SgwsScales::kAuthors : SgwsScales::kPaper;
            return runDescribe(d, std::cout, std::cerr);
          }};
}

}  // namespace shape
