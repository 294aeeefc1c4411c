#include "fsg/fsg_apps.h"

#include <algorithm>
#include <limits>
#include <numeric>
#include <string>

#include "bof/kmeans.h"
#include "util/error.h"
#include "util/timer.h"

namespace shape {

FsgShape shapeWithBasis(PreparedMesh mesh, int eigenpairs, const Cancellation& cancel) {
  FsgShape s;
  s.mesh = std::move(mesh);
  Stopwatch w;
  EigenOptions e;
  e.k = eigenpairs;
  s.basis = computeEigenbasis(s.mesh.mesh, e, cancel);
  s.seconds["spectrum"] = w.lap();
  s.input_of.assign(s.mesh.mesh.numVertices(), -1);
  for (size_t in = 0; in < s.mesh.vertex_map.size(); ++in) {
    const int p = s.mesh.vertex_map[in];
    if (p >= 0 && s.input_of[p] < 0) s.input_of[p] = static_cast<int>(in);
  }
  return s;
}

FsgShape fsgShape(PreparedMesh mesh, const FsgOptions& options, int eigenpairs,
                  const Cancellation& cancel) {
  FsgShape s = shapeWithBasis(std::move(mesh), eigenpairs, cancel);
  Stopwatch w;
  s.descriptor = fsgDescriptor(s.basis, options, cancel);
  s.seconds["descriptor"] = w.lap();
  return s;
}

int FsgShape::preparedVertex(int input_vertex) const {
  if (input_vertex < 0 || input_vertex >= static_cast<int>(mesh.vertex_map.size()))
    throw Error(ErrorCode::kInvalidArgument,
                "vertex " + std::to_string(input_vertex) + " is not in the mesh (0.." +
                    std::to_string(static_cast<int>(mesh.vertex_map.size()) - 1) + ")");
  const int p = mesh.vertex_map[input_vertex];
  if (p < 0)
    throw Error(ErrorCode::kInvalidArgument,
                "vertex " + std::to_string(input_vertex) +
                    " was removed by repair (unreferenced); pick another");
  return p;
}

Eigen::MatrixXd registrationDistances(const Eigen::MatrixXd& descriptor, const Eigenbasis& basis,
                                      const FsgOptions& options, int v) {
  if (v < 0 || v >= descriptor.rows())
    throw Error(ErrorCode::kInvalidArgument, "vertex " + std::to_string(v) + " is not in 0.." +
                                                 std::to_string(descriptor.rows() - 1));
  const int S = static_cast<int>(options.scales.size());
  Eigen::MatrixXd D(descriptor.rows(), S);
  for (int s = 0; s < S; ++s) {
    const Eigen::MatrixXd X = fsgScale(descriptor, basis, options, s);
    D.col(s) = (X.rowwise() - X.row(v)).rowwise().norm();
  }
  return D;
}

std::vector<int> farthestPoints(const Eigen::MatrixXd& P, int count) {
  const int n = static_cast<int>(P.rows());
  if (count < 1) throw Error(ErrorCode::kInvalidArgument, "ask for at least one point");
  count = std::min(count, n);
  Eigen::Index first = 0;
  (P.rowwise() - P.colwise().mean()).rowwise().squaredNorm().maxCoeff(&first);
  std::vector<int> out = {static_cast<int>(first)};
  Eigen::VectorXd d = Eigen::VectorXd::Constant(n, std::numeric_limits<double>::infinity());
  while (static_cast<int>(out.size()) < count) {
    d = d.cwiseMin((P.rowwise() - P.row(out.back())).rowwise().squaredNorm());
    Eigen::Index next = 0;
    d.maxCoeff(&next);
    out.push_back(static_cast<int>(next));
  }
  return out;
}

std::vector<PointMatch> correspond(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                                   const std::vector<int>& points, const Cancellation& cancel) {
  if (A.cols() != B.cols())
    throw Error(ErrorCode::kInvalidArgument, "the two descriptors have different dimensions");
  std::vector<PointMatch> out;
  for (int a : points) {
    cancel.check("the correspondence");
    if (a < 0 || a >= A.rows()) throw Error(ErrorCode::kInvalidArgument, "point out of range");
    Eigen::Index b = 0;
    const double d2 = (B.rowwise() - A.row(a)).rowwise().squaredNorm().minCoeff(&b);
    out.push_back({a, static_cast<int>(b), std::sqrt(d2)});
  }
  return out;
}

Eigen::VectorXi segment(const Eigen::MatrixXd& descriptor, const Eigen::MatrixXd& positions,
                        const SegmentOptions& o, const Cancellation& cancel) {
  if (descriptor.rows() != positions.rows())
    throw Error(ErrorCode::kInvalidArgument, "descriptor and positions differ in vertex count");
  if (o.k < 1 || o.k > descriptor.rows())
    throw Error(ErrorCode::kInvalidArgument, "k must be 1..#vertices");
  Eigen::MatrixXd X(descriptor.rows(), descriptor.cols() + positions.cols());
  X << descriptor, o.coordinate_weight * positions;
  KMeansOptions km;
  km.k = o.k;
  km.seed = o.seed;
  km.restarts = o.restarts;
  return kmeans(X, km, cancel).labels;
}

ShapeRegistration shapeRegistration(const FsgShape& s, const FsgOptions& options, int v, int top) {
  ShapeRegistration r;
  r.distances = registrationDistances(s.descriptor, s.basis, options, v);
  const Eigen::MatrixXd& D = r.distances;
  for (int c = 0; c < D.cols(); ++c) {
    ScaleRegistration out;
    out.scale = options.scales[c];
    for (int p : s.mesh.vertex_map)  // file vertex -> prepared vertex
      out.distances.push_back(p >= 0 ? D(p, c) : std::numeric_limits<double>::quiet_NaN());
    std::vector<int> order(D.rows());
    std::iota(order.begin(), order.end(), 0);
    const int n = std::max(0, std::min<int>(top, static_cast<int>(order.size())));
    std::partial_sort(order.begin(), order.begin() + n, order.end(), [&](int a, int b) {
      return D(a, c) < D(b, c) || (D(a, c) == D(b, c) && a < b);
    });
    for (int i = 0; i < n; ++i) out.most_similar.push_back({s.input_of[order[i]], D(order[i], c)});
    r.scales.push_back(std::move(out));
  }
  return r;
}

ShapeCorrespondence shapeCorrespondence(const FsgShape& a, const FsgShape& b, int points,
                                        const Cancellation& cancel) {
  ShapeCorrespondence r;
  r.chosen = farthestPoints(a.mesh.mesh.V, points);
  r.prepared = correspond(a.descriptor, b.descriptor, r.chosen, cancel);
  for (const PointMatch& m : r.prepared)
    r.matches.push_back({a.input_of[m.a], b.input_of[m.b], m.distance});
  return r;
}

ShapeSegmentation shapeSegmentation(const FsgShape& s, const SegmentOptions& o,
                                    const Cancellation& cancel) {
  ShapeSegmentation r;
  r.labels = segment(s.descriptor, s.mesh.mesh.V, o, cancel);
  const Eigen::VectorXi& labels = r.labels;
  if (labels.size() != s.mesh.mesh.numVertices())
    throw Error(ErrorCode::kNumericalFailure,
                "segmentation gave " + std::to_string(labels.size()) + " labels for " +
                    std::to_string(s.mesh.mesh.numVertices()) + " vertices");
  r.sizes.assign(o.k, 0);
  for (Eigen::Index v = 0; v < labels.size(); ++v) {
    if (labels[v] < 0 || labels[v] >= o.k)
      throw Error(ErrorCode::kNumericalFailure, "segmentation gave label " +
                                                    std::to_string(labels[v]) + " outside 0.." +
                                                    std::to_string(o.k - 1));
    ++r.sizes[labels[v]];
  }
  for (int p : s.mesh.vertex_map) r.input_labels.push_back(p >= 0 ? labels[p] : -1);
  return r;
}

}  // namespace shape
