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

}  // namespace shape
