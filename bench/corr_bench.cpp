// shape-bench-corr: the time of one dense map between two meshes, eigen-solves included, by
// stage. Without files: a lumpy capsule of ~25,000 vertices and a bent copy of it (exact
// ground truth: vertex i is vertex i), whose map is also scored.
// Usage: shape-bench-corr [A B] [--nu 100 --nv 251] [--eigenpairs 100] [--repeat 1]
//        [--zoomout-samples 1000] [--plain-point-map] [--one-way]   (the dense map's options)
#include <omp.h>
#include <time.h>

#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "correspondence/map_evaluation.h"
#include "correspondence/shape_map.h"
#include "mesh/geodesic_distance.h"
#include "mesh/prepare_mesh.h"
#include "mesh/primitives.h"
#include "util/allocator.h"
#include "util/timer.h"

namespace {

// CPU seconds of the whole process (every thread, user + system): less sensitive to other
// jobs on the machine than wall time.
double cpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

}  // namespace

int main(int argc, char** argv) {
  shape::tuneAllocatorForLargeMatrices();
  int nu = 100, nv = 251, k = 100, repeat = 1;
  bool score = true;
  shape::DenseMapOptions options;
  std::vector<std::string> files;
  for (int i = 1; i < argc; ++i) {
    const std::string f = argv[i];
    auto value = [&] {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s needs a value\n", f.c_str());
        std::exit(2);
      }
      return std::atoi(argv[++i]);
    };
    if (f == "--nu")
      nu = value();
    else if (f == "--nv")
      nv = value();
    else if (f == "--eigenpairs")
      k = value();
    else if (f == "--repeat")
      repeat = value();
    else if (f == "--zoomout-samples")
      options.samples = value();
    else if (f == "--plain-point-map")
      options.bijective_point_map = false;
    else if (f == "--no-score")
      score = false;
    else if (f == "--one-way")
      options.zoomout.bijective = false;
    else if (!f.empty() && f[0] != '-')
      files.push_back(f);
    else {
      std::fprintf(stderr,
                   "usage: shape-bench-corr [A B] [--nu 100 --nv 251] [--eigenpairs 100] "
                   "[--repeat 1] [--zoomout-samples 1000] [--plain-point-map] [--one-way] "
                   "[--no-score]\n");
      return 2;
    }
  }
  if (files.size() != 0 && files.size() != 2) {
    std::fprintf(stderr, "give two meshes or none\n");
    return 2;
  }
  double best = 1e300;
  for (int r = 0; r < repeat; ++r) {
    shape::Stopwatch w, all;
    const double cpu0 = cpuSeconds();
    shape::PreparedMesh ma, mb;
    if (files.empty()) {
      const shape::Mesh a = shape::lumpyCapsule(nu, nv);
      ma = shape::prepareMesh(a);
      mb = shape::prepareMesh(shape::bendMesh(a, 1.0, 0.7, 1.2));
    } else {
      ma = shape::loadMesh(files[0]);
      mb = shape::loadMesh(files[1]);
    }
    const double read = w.lap();
    const shape::FsgShape a = shape::shapeWithBasis(ma, k), b = shape::shapeWithBasis(mb, k);
    const double spectra = w.lap(), cpu_spectra = cpuSeconds();
    const shape::ShapeDenseMap m = shape::shapeDenseMap(a, b, options);
    const double map = w.lap(), total = all.seconds(), cpu_end = cpuSeconds();
    best = std::min(best, total);
    std::printf(
        "%d + %d vertices, %d threads, k = %d: total %.2f s (read/prepare %.2f, two "
        "eigen-solves %.2f",
        a.mesh.mesh.numVertices(), b.mesh.mesh.numVertices(), omp_get_max_threads(), a.basis.size(),
        total, read, spectra);
    for (const auto& [stage, s] : m.prepared.seconds) std::printf(", %s %.2f", stage.c_str(), s);
    std::printf("; map %.2f)\n", map);
    std::printf(
        "CPU time (user + sys, every thread): total %.2f s (read/prepare + two eigen-solves %.2f",
        cpu_end - cpu0, cpu_spectra - cpu0);
    for (const auto& [stage, s] : m.prepared.cpu_seconds)
      std::printf(", %s %.2f", stage.c_str(), s);
    std::printf("; map %.2f)\n", cpu_end - cpu_spectra);
    if (files.empty() && r == 0 && score) {
      // Vertex i of the bent copy is vertex i: score 2,000 spread vertices.
      const std::vector<int> src = shape::farthestPoints(b.mesh.mesh.V, 2000);
      const shape::EdgeGraph g = shape::edgeGraph(b.mesh.mesh);
      std::vector<double> errors;
      const Eigen::MatrixXd D = shape::dijkstraDistances(g, src);
      for (size_t s = 0; s < src.size(); ++s)
        errors.push_back(D(m.prepared.map[src[s]], static_cast<Eigen::Index>(s)));
      const shape::MapScore sc = shape::scoreErrors(errors);
      std::printf(
          "bent copy: within 0.05 %.3f, 0.1 %.3f, 0.25 %.3f, mean error %.4f, "
          "orientation agreement %.3f\n",
          sc.within_005, sc.within_010, sc.within_025, sc.mean, m.prepared.orientation_agreement);
    }
  }
  if (repeat > 1) std::printf("best of %d: %.2f s\n", repeat, best);
  return 0;
}
