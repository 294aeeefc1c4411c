#include "mesh/mesh.h"

#include <Eigen/Geometry>

namespace shape {

Eigen::VectorXd faceAreas(const Mesh& mesh) {
  Eigen::VectorXd areas(mesh.numFaces());
  for (int f = 0; f < mesh.numFaces(); ++f) {
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0));
    const Eigen::Vector3d b = mesh.V.row(mesh.F(f, 1));
    const Eigen::Vector3d c = mesh.V.row(mesh.F(f, 2));
    areas[f] = 0.5 * (b - a).cross(c - a).norm();
  }
  return areas;
}

double surfaceArea(const Mesh& mesh) { return faceAreas(mesh).sum(); }

double meanEdgeLength(const Mesh& mesh) {
  if (mesh.numFaces() == 0) return 0;
  double sum = 0;
  for (int f = 0; f < mesh.numFaces(); ++f)
    for (int e = 0; e < 3; ++e)
      sum += (mesh.V.row(mesh.F(f, e)) - mesh.V.row(mesh.F(f, (e + 1) % 3))).norm();
  return sum / (3.0 * mesh.numFaces());
}

}  // namespace shape
