// shape-bench-fsg: the FSG descriptor of every vertex of a torus of about N vertices, at each
// scale on its own and at the default two together (eigen-solve timed apart).
// Usage: shape-bench-fsg [--side 100] [--eigenpairs 100] [--scales 0.05,0.25]
#include <omp.h>

#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "fsg/fsg_descriptor.h"
#include "mesh/prepare_mesh.h"
#include "mesh/primitives.h"
#include "util/allocator.h"
#include "util/timer.h"

int main(int argc, char** argv) {
  shape::tuneAllocatorForLargeMatrices();
  int side = 100, k = 100;
  std::vector<double> scales = {0.05, 0.25};
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string f = argv[i], v = argv[i + 1];
    if (f == "--side")
      side = std::atoi(v.c_str());
    else if (f == "--eigenpairs")
      k = std::atoi(v.c_str());
    else if (f == "--scales") {
      scales.clear();
      std::stringstream s(v);
      for (std::string x; std::getline(s, x, ',');) scales.push_back(std::atof(x.c_str()));
    } else {
      std::fprintf(stderr,
                   "usage: shape-bench-fsg [--side 100] [--eigenpairs 100] [--scales 0.05,0.25]\n");
      return 2;
    }
  }
  shape::Stopwatch w;
  const shape::PreparedMesh pm = shape::prepareMesh(shape::torus(1.0, 0.35, side, side));
  shape::EigenOptions e;
  e.k = k;
  const shape::Eigenbasis basis = shape::computeEigenbasis(pm.mesh, e);
  std::printf("torus %d vertices, %d threads; eigen-solve (k = %d): %.2f s\n",
              pm.mesh.numVertices(), omp_get_max_threads(), basis.size(), w.lap());
  for (double s : scales) {
    shape::FsgOptions o;
    o.scales = {s};
    w.lap();
    const Eigen::MatrixXd d = shape::fsgDescriptor(basis, o);
    std::printf("FSG, one scale %.3g: %.2f s (%ld x %ld)\n", s, w.lap(),
                static_cast<long>(d.rows()), static_cast<long>(d.cols()));
  }
  shape::FsgOptions o;
  o.scales = scales;
  w.lap();
  shape::fsgDescriptor(basis, o);
  std::printf("FSG, all %zu scales together: %.2f s\n", scales.size(), w.lap());
  return 0;
}
