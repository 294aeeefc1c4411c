#include "descriptors/geodesic_spectrum.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <tuple>
#include <utility>
#include <vector>

#include "mesh/decimate_mesh.h"
#include "mesh/geodesic_distance.h"
#include "mesh/prepare_mesh.h"
#include "mesh/repair_mesh.h"
#include "spectral/laplacian.h"
#include "util/error.h"

namespace shape {
namespace {

// The edge graph plus, across every interior edge ab with opposite corners c and d, the edge
// cd at the length of the straight segment from c to d in the two faces unfolded into a plane,
// where that segment crosses ab. Paths along edges alone overestimate surface distances by up to
// about 8 % on a regular triangulation, by an amount that depends on how the triangles run;
// these shortcuts bring that below about 3 % and make it depend less on the triangulation
// (a simplification of the same surface then gives about the same kernel).
EdgeGraph shortcutGraph(const Mesh& mesh) {
  const int n = mesh.numVertices();
  std::map<std::pair<int, int>, std::vector<int>> opposite;  // undirected edge -> corners
  for (int f = 0; f < mesh.numFaces(); ++f)
    for (int c = 0; c < 3; ++c) {
      const int a = mesh.F(f, c), b = mesh.F(f, (c + 1) % 3);
      opposite[{std::min(a, b), std::max(a, b)}].push_back(mesh.F(f, (c + 2) % 3));
    }
  std::vector<std::tuple<int, int, double>> edges;
  edges.reserve(4 * opposite.size());
  for (const auto& [ab, corners] : opposite) {
    const int a = ab.first, b = ab.second;  // plain names: a lambda below captures a
    const double ab_length = (mesh.V.row(b) - mesh.V.row(a)).norm();
    edges.emplace_back(a, b, ab_length);
    edges.emplace_back(b, a, ab_length);
    if (corners.size() != 2 || !(ab_length > 0)) continue;
    const Eigen::RowVector3d u = (mesh.V.row(b) - mesh.V.row(a)) / ab_length;
    // Each corner in the plane: x along ab, y its distance from the line (c above, d below).
    auto unfold = [&](int corner) {
      const Eigen::RowVector3d w = mesh.V.row(corner) - mesh.V.row(a);
      const double x = w.dot(u);
      return std::pair<double, double>{x, (w - x * u).norm()};
    };
    const auto [xc, yc] = unfold(corners[0]);
    auto [xd, yd] = unfold(corners[1]);
    yd = -yd;
    if (!(yc - yd > 0)) continue;
    const double cross = xc + yc / (yc - yd) * (xd - xc);  // where cd meets the line of ab
    if (!(cross > 0 && cross < ab_length)) continue;
    const double cd = std::hypot(xc - xd, yc - yd);
    edges.emplace_back(corners[0], corners[1], cd);
    edges.emplace_back(corners[1], corners[0], cd);
  }
  std::sort(edges.begin(), edges.end());
  EdgeGraph g;
  g.offset.assign(n + 1, 0);
  for (size_t i = 0; i < edges.size(); ++i) {
    const auto [u, v, length] = edges[i];
    // Two faces pairs can propose one shortcut; keep the shortest (sorted first).
    if (i > 0 && std::get<0>(edges[i - 1]) == u && std::get<1>(edges[i - 1]) == v) continue;
    ++g.offset[u + 1];
    g.target.push_back(v);
    g.length.push_back(length);
  }
  for (int v = 0; v < n; ++v) g.offset[v + 1] += g.offset[v];
  return g;
}

}  // namespace

Eigen::VectorXd geodesicSpectrum(const Mesh& mesh, const GeodesicSpectrumOptions& options) {
  if (options.terms < 1)
    throw Error(ErrorCode::kInvalidArgument, "the geodesic spectrum needs at least one term");
  if (options.max_faces < 4)
    throw Error(ErrorCode::kInvalidArgument, "the geodesic spectrum needs max_faces >= 4");
  Mesh coarse = mesh.numFaces() > options.max_faces
                    ? repairMesh(decimateMesh(mesh, options.max_faces))
                    : mesh;
  // A mesh whose pieces or handles stop the simplification early would make the #V² kernel
  // too large to build: it gets no terms.
  if (coarse.numVertices() > std::max(options.max_faces, 64)) return {};
  normalizeArea(coarse);
  const int n = coarse.numVertices();
  const Eigen::VectorXd mass = lumpedMass(coarse, MassType::kBarycentric);
  std::vector<int> sources(n);
  std::iota(sources.begin(), sources.end(), 0);
  Eigen::MatrixXd G = dijkstraDistances(shortcutGraph(coarse), sources);
  // Another piece: as far as the farthest two vertices of one piece.
  double far = 0;
  for (Eigen::Index i = 0; i < G.size(); ++i)
    if (std::isfinite(G.data()[i])) far = std::max(far, G.data()[i]);
  for (Eigen::Index i = 0; i < G.size(); ++i)
    if (!std::isfinite(G.data()[i])) G.data()[i] = far;
  const Eigen::VectorXd root = mass.cwiseMax(0).cwiseSqrt();
  // Dijkstra is symmetric up to the order of its sums; the kernel is made exactly so.
  const Eigen::MatrixXd K = root.asDiagonal() * (0.5 * (G + G.transpose())) * root.asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> solver(K, Eigen::EigenvaluesOnly);
  Eigen::VectorXd magnitude = solver.eigenvalues().cwiseAbs();
  std::sort(magnitude.data(), magnitude.data() + magnitude.size(), std::greater<>());
  const int count = std::min<int>(options.terms, static_cast<int>(magnitude.size()));
  Eigen::VectorXd out = magnitude.head(count);
  const double floor = count > 0 ? 1e-12 * std::max(out[0], 1e-300) : 0;
  return out.cwiseMax(floor);
}

}  // namespace shape
