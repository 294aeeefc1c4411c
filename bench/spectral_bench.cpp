// shape-bench-spectral: times load, operator assembly, the eigen-solve, SGWS and the geodesic
// channel's kernel (simplification to 1,000 faces included) on tori of about 250, 2,000,
// 10,000 and 50,000 vertices (or the sizes given), or on the meshes given
// with --mesh (prepared as `evaluate` prepares them: repaired, unit area), and reports peak
// memory. --export DIR writes each mesh's C and M (Matrix Market, exact to the last bit), the
// shift and the eigenvalues found, for bench/eigsh_vs_scipy.py.
// Usage: shape-bench-spectral [--k 150] [--sizes 256,2025,10000,50176] [--mesh A.off,B.off]
// [--repeat 3] [--ncv N] [--no-sgws] [--no-geodesic] [--export DIR] [--profile]
#include <sys/resource.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "descriptors/geodesic_spectrum.h"
#include "descriptors/sgws.h"
#include "mesh/prepare_mesh.h"
#include "mesh/primitives.h"
#include "spectral/eigenbasis.h"
#include "util/allocator.h"
#include "util/timer.h"

namespace {

double peakRssMiB() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_maxrss / 1024.0;
}

// Matrix Market, %.17g: the reader gets the same doubles back.
void writeMatrixMarket(const Eigen::SparseMatrix<double>& C, const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) throw std::runtime_error("cannot write " + path);
  std::fprintf(f, "%%%%MatrixMarket matrix coordinate real general\n%ld %ld %ld\n",
               static_cast<long>(C.rows()), static_cast<long>(C.cols()),
               static_cast<long>(C.nonZeros()));
  for (Eigen::Index j = 0; j < C.outerSize(); ++j)
    for (Eigen::SparseMatrix<double>::InnerIterator it(C, j); it; ++it)
      std::fprintf(f, "%ld %ld %.17g\n", static_cast<long>(it.row() + 1),
                   static_cast<long>(it.col() + 1), it.value());
  std::fclose(f);
}

void writeVector(const Eigen::VectorXd& v, const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) throw std::runtime_error("cannot write " + path);
  std::fprintf(f, "%%%%MatrixMarket matrix array real general\n%ld 1\n",
               static_cast<long>(v.size()));
  for (Eigen::Index i = 0; i < v.size(); ++i) std::fprintf(f, "%.17g\n", v[i]);
  std::fclose(f);
}

std::vector<std::string> splitList(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string tok;
  while (std::getline(ss, tok, ',')) out.push_back(tok);
  return out;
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
  shape::tuneAllocatorForLargeMatrices();
  int k = 150, repeat = 3, ncv = 0;
  bool spectra = false, profile = false, with_sgws = true, with_geodesic = true;
  int block = 6, slices = 2;
  double tol = 1e-10;
  std::vector<int> sizes = {256, 2025, 10000, 50176};
  std::vector<std::string> meshes;
  std::string export_dir;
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
    else if (a == "--no-geodesic")
      with_geodesic = false;
    else if (a == "--no-sgws")
      with_sgws = false;
    else if (a == "--block")
      block = std::stoi(next());
    else if (a == "--slices")
      slices = std::stoi(next());
    else if (a == "--tol")
      tol = std::stod(next());
    else if (a == "--mesh")
      for (const std::string& m : splitList(next())) meshes.push_back(m);
    else if (a == "--export")
      export_dir = next();
    else if (a == "--sizes") {
      sizes.clear();
      for (const std::string& t : splitList(next())) sizes.push_back(std::stoi(t));
    } else {
      std::cerr << "usage: shape-bench-spectral [--k 150] [--sizes 256,2025,10000,50176] "
                   "[--mesh A.off,B.off] [--repeat 3] [--ncv N] [--spectra] [--block B] "
                   "[--slices S] [--tol T] [--no-sgws] [--no-geodesic] [--export DIR] "
                   "[--profile]\n";
      return a == "--help" || a == "-h" ? 0 : 2;
    }
  }
  // The inputs: tori written to OBJ and read back, or the given meshes.
  struct Input {
    std::string path, name;
    bool temporary = false;
  };
  std::vector<Input> inputs;
  if (meshes.empty()) {
    for (int n : sizes) {
      const int side = std::max(3, static_cast<int>(std::lround(std::sqrt(double(n)))));
      const std::string path =
          (std::filesystem::temp_directory_path() / ("shape-bench-" + std::to_string(n) + ".obj"))
              .string();
      writeObj(shape::torus(1.0, 0.35, side, side), path);
      inputs.push_back({path, "torus" + std::to_string(n), true});
    }
    std::printf("k = %d, best of %d runs, torus meshes written to OBJ and read back\n", k, repeat);
  } else {
    for (const std::string& m : meshes)
      inputs.push_back({m, std::filesystem::path(m).stem().string(), false});
    std::printf("k = %d, best of %d runs, meshes prepared as evaluate does (unit area)\n", k,
                repeat);
  }
  std::printf("%9s %9s %9s %11s %11s %11s %9s %9s %10s %s\n", "vertices", "load_s", "ops_s",
              "eigen_s", "sgws_s", "geodesic_s", "total_s", "solves", "peak_MiB", "solver");
  for (const Input& in : inputs) {
    double best[5] = {1e30, 1e30, 1e30, 1e30, 1e30};
    shape::Eigenbasis basis;
    int vertices = 0;
    Eigen::SparseMatrix<double> C;
    Eigen::VectorXd M;
    shape::EigenOptions eo;
    for (int r = 0; r < repeat; ++r) {
      shape::Stopwatch w;
      const shape::PreparedMesh pm = shape::loadMesh(in.path);
      const double t0 = w.lap();
      C = shape::cotanStiffness(pm.mesh);
      M = shape::lumpedMass(pm.mesh);
      const double t1 = w.lap();
      eo.k = k;
      eo.ncv = ncv;
      eo.block_size = block;
      eo.slices = slices;
      eo.tolerance = tol;
      eo.profile = profile;  // block Lanczos: each stage's time on stderr
      if (spectra) eo.solver = shape::EigenSolver::kSpectra;
      basis = shape::computeEigenbasis(C, M, eo);
      const double t2 = w.lap();
      double t3 = 0;
      if (with_sgws) {
        shape::SgwsOptions so;
        so.resolution = 4;
        const Eigen::MatrixXd d = shape::sgws(basis, so);
        t3 = w.lap();
        if (d.rows() != pm.mesh.numVertices()) return 1;
      }
      double t4 = 0;
      if (with_geodesic) {
        const Eigen::VectorXd mu = shape::geodesicSpectrum(pm.mesh);  // 1,000 faces, 100 terms
        t4 = w.lap();
        if (mu.size() == 0) return 1;
      }
      vertices = pm.mesh.numVertices();
      best[0] = std::min(best[0], t0);
      best[1] = std::min(best[1], t1);
      best[2] = std::min(best[2], t2);
      best[3] = std::min(best[3], t3);
      best[4] = std::min(best[4], t4);
    }
    std::printf("%9d %9.4f %9.4f %11.4f %11.4f %11.4f %9.4f %9d %10.1f %s %s\n", vertices, best[0],
                best[1], best[2], best[3], best[4], best[0] + best[1] + best[2] + best[3] + best[4],
                basis.operator_applications, peakRssMiB(), basis.method.c_str(), in.name.c_str());
    std::fflush(stdout);
    if (!export_dir.empty()) {
      std::filesystem::create_directories(export_dir);
      const std::string stem = (std::filesystem::path(export_dir) / in.name).string();
      writeMatrixMarket(C, stem + ".C.mtx");
      writeVector(M, stem + ".M.mtx");
      writeVector(basis.values, stem + ".values.mtx");
      // The shift the solver used, in the units of C and M (EigenOptions::shift / area).
      std::ofstream(stem + ".sigma") << std::setprecision(17) << eo.shift / M.sum() << '\n';
    }
    if (in.temporary) std::filesystem::remove(in.path);
  }
  return 0;
}
