// The triangle mesh every layer above works on: plain Eigen arrays, no OpenMesh types.
#pragma once

#include <Eigen/Core>

namespace shape {

using RowMatrixX3d = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
using RowMatrixX3i = Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>;

struct Mesh {
  RowMatrixX3d V;  // #V by 3 vertex positions
  RowMatrixX3i F;  // #F by 3 vertex indices per triangle, counter-clockwise seen from outside

  int numVertices() const { return static_cast<int>(V.rows()); }
  int numFaces() const { return static_cast<int>(F.rows()); }
};

// Area of every face (#F), by the cross product; no validation.
Eigen::VectorXd faceAreas(const Mesh& mesh);

// Total surface area.
double surfaceArea(const Mesh& mesh);

// Mean length of the faces' edges (each face's three; an interior edge counts twice).
double meanEdgeLength(const Mesh& mesh);

}  // namespace shape
