// shape-bench-spectral: times load, operator assembly, the eigen-solve and SGWS on tori of
// about 250, 2,000, 10,000 and 50,000 vertices (or the sizes given), and reports peak memory.
// Usage: shape-bench-spectral [--k 150] [--sizes 256,2025,10000,50176] [--repeat 3] [--ncv N]
// [--profile]
#include <sys/resource.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "descriptors/sgws.h"
#include "mesh/prepare_mesh.h"
#include "mesh/primitives.h"
#include "spectral/eigenbasis.h"
#include "util/timer.h"

namespace {

double peakRssMiB() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_maxrss / 1024.0;
}

void writeObj(const shape::Mesh& m, const std::string& path) {
  std::ofstream o(path);
  o.precision(17);
  for (int v = 0; v < m.numVertices(); ++v)
    o << "v " << m.V(v, 0) << ' ' << m.V(v, 1) << ' ' << m.V(v, 2) << '\n';
  for (int f = 0; f < m.numFaces(); ++f)
    o << "f " << m.F(f, 0) + 1 << ' ' << m.F(f, 1) + 1 << ' ' << m.F(f, 2) + 1 << '\n';
}

}  // namespace

int main(int argc, char** argv) {
  int k = 150, repeat = 3, ncv = 0;
  bool spectra = false, profile = false;
  int block = 6, slices = 2;
  double tol = 1e-10;
  std::vector<int> sizes = {256, 2025, 10000, 50176};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::cerr << a << " needs a value\n";
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--k")
      k = std::stoi(next());
    else if (a == "--repeat")
      repeat = std::stoi(next());
    else if (a == "--ncv")
      ncv = std::stoi(next());
    else if (a == "--spectra")
      spectra = true;
    else if (a == "--profile")
      profile = true;
    else if (a == "--block")
      block = std::stoi(next());
    else if (a == "--slices")
      slices = std::stoi(next());
    else if (a == "--tol")
      tol = std::stod(next());
    else if (a == "--sizes") {
      sizes.clear();
      std::stringstream ss(next());
      std::string tok;
      while (std::getline(ss, tok, ',')) sizes.push_back(std::stoi(tok));
    } else {
      std::cerr << "usage: shape-bench-spectral [--k 150] [--sizes 256,2025,10000,50176] "
                   "[--repeat 3] [--ncv N] [--spectra] [--block B] [--slices 1|2] [--tol T] "
                   "[--profile]\n";
      return a == "--help" || a == "-h" ? 0 : 2;
    }
  }
  std::printf("k = %d, best of %d runs, torus meshes written to OBJ and read back\n", k, repeat);
  std::printf("%9s %9s %9s %11s %11s %9s %9s %10s %s\n", "vertices", "load_s", "ops_s", "eigen_s",
              "sgws_s", "total_s", "solves", "peak_MiB", "solver");
  for (int n : sizes) {
    const int side = std::max(3, static_cast<int>(std::lround(std::sqrt(double(n)))));
    const shape::Mesh tor = shape::torus(1.0, 0.35, side, side);
    const std::string path =
        (std::filesystem::temp_directory_path() / ("shape-bench-" + std::to_string(n) + ".obj"))
            .string();
    writeObj(tor, path);
    double best[4] = {1e30, 1e30, 1e30, 1e30};
    shape::Eigenbasis basis;
    for (int r = 0; r < repeat; ++r) {
      shape::Stopwatch w;
      const shape::PreparedMesh pm = shape::loadMesh(path);
      const double t0 = w.lap();
      const auto C = shape::cotanStiffness(pm.mesh);
      const auto M = shape::lumpedMass(pm.mesh);
      const double t1 = w.lap();
      shape::EigenOptions eo;
      eo.k = k;
      eo.ncv = ncv;
      eo.block_size = block;
      eo.slices = slices;
      eo.tolerance = tol;
      eo.profile = profile;  // block Lanczos: each stage's time on stderr
      if (spectra) eo.solver = shape::EigenSolver::kSpectra;
      basis = shape::computeEigenbasis(C, M, eo);
      const double t2 = w.lap();
      shape::SgwsOptions so;
      so.resolution = 4;
      const Eigen::MatrixXd d = shape::sgws(basis, so);
      const double t3 = w.lap();
      best[0] = std::min(best[0], t0);
      best[1] = std::min(best[1], t1);
      best[2] = std::min(best[2], t2);
      best[3] = std::min(best[3], t3);
      if (d.rows() != tor.numVertices()) return 1;
    }
    std::printf("%9d %9.4f %9.4f %11.4f %11.4f %9.4f %9d %10.1f %s\n", tor.numVertices(), best[0],
                best[1], best[2], best[3], best[0] + best[1] + best[2] + best[3],
                basis.operator_applications, peakRssMiB(), basis.method.c_str());
    std::fflush(stdout);
    std::filesystem::remove(path);
  }
  return 0;
}
