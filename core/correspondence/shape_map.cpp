#include "correspondence/shape_map.h"

#include <cmath>

#include "util/error.h"

namespace shape {

ShapeDenseMap shapeDenseMap(const FsgShape& a, const FsgShape& b, const DenseMapOptions& o,
                            const Cancellation& cancel) {
  ShapeDenseMap r;
  r.prepared = denseMap(a.mesh.mesh, a.basis, b.mesh.mesh, b.basis, o, cancel);
  for (int p : a.mesh.vertex_map) r.map.push_back(p >= 0 ? b.input_of[r.prepared.map[p]] : -1);
  return r;
}

ShapeCorrespondence sparseFromDense(const FsgShape& a, const FsgShape& b, const DenseMap& map,
                                    int points) {
  if (static_cast<int>(map.map.size()) != a.mesh.mesh.numVertices())
    throw Error(ErrorCode::kInvalidArgument, "sparse from dense: the map is not A's");
  ShapeCorrespondence r;
  r.chosen = farthestPoints(a.mesh.mesh.V, points);
  const bool described = a.descriptor.rows() == a.mesh.mesh.numVertices() &&
                         b.descriptor.rows() == b.mesh.mesh.numVertices() &&
                         a.descriptor.cols() == b.descriptor.cols();
  for (int v : r.chosen) {
    const int w = map.map[v];
    const double d = described ? (a.descriptor.row(v) - b.descriptor.row(w)).norm() : 0.0;
    r.prepared.push_back({v, w, d});
    r.matches.push_back({a.input_of[v], b.input_of[w], d});
  }
  return r;
}

}  // namespace shape
