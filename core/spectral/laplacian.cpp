#include "spectral/laplacian.h"

#include <Eigen/Geometry>
#include <vector>

#include "util/enum_names.h"

namespace shape {

Eigen::SparseMatrix<double> cotanStiffness(const Mesh& mesh) {
  const int n = mesh.numVertices();
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(static_cast<size_t>(mesh.numFaces()) * 12);
  for (int f = 0; f < mesh.numFaces(); ++f) {
    for (int c = 0; c < 3; ++c) {
      // The angle at corner c is opposite the edge (i, j).
      const int o = mesh.F(f, c), i = mesh.F(f, (c + 1) % 3), j = mesh.F(f, (c + 2) % 3);
      const Eigen::Vector3d u = mesh.V.row(i) - mesh.V.row(o);
      const Eigen::Vector3d v = mesh.V.row(j) - mesh.V.row(o);
      const double cot = u.dot(v) / u.cross(v).norm();
      const double w = 0.5 * cot;
      trip.emplace_back(i, j, -w);
      trip.emplace_back(j, i, -w);
      trip.emplace_back(i, i, w);
      trip.emplace_back(j, j, w);
    }
  }
  Eigen::SparseMatrix<double> C(n, n);
  C.setFromTriplets(trip.begin(), trip.end());
  return C;
}

Eigen::VectorXd lumpedMass(const Mesh& mesh, MassType type) {
  Eigen::VectorXd m = Eigen::VectorXd::Zero(mesh.numVertices());
  for (int f = 0; f < mesh.numFaces(); ++f) {
    const Eigen::Vector3d p[3] = {mesh.V.row(mesh.F(f, 0)), mesh.V.row(mesh.F(f, 1)),
                                  mesh.V.row(mesh.F(f, 2))};
    const double area = 0.5 * (p[1] - p[0]).cross(p[2] - p[0]).norm();
    if (type == MassType::kBarycentric) {
      for (int c = 0; c < 3; ++c) m[mesh.F(f, c)] += area / 3.0;
      continue;
    }
    // Mixed Voronoi (Meyer, Desbrun, Schröder, Barr 2003, fig. 4).
    int obtuse = -1;
    for (int c = 0; c < 3; ++c)
      if ((p[(c + 1) % 3] - p[c]).dot(p[(c + 2) % 3] - p[c]) < 0) obtuse = c;
    if (obtuse >= 0) {
      for (int c = 0; c < 3; ++c) m[mesh.F(f, c)] += (c == obtuse ? area / 2.0 : area / 4.0);
      continue;
    }
    for (int c = 0; c < 3; ++c) {
      const int a = (c + 1) % 3, b = (c + 2) % 3;
      // Voronoi area at corner c: (|e_ca|² cot(angle at b) + |e_cb|² cot(angle at a)) / 8.
      auto cotAt = [&](int q) {
        const Eigen::Vector3d u = p[(q + 1) % 3] - p[q], v = p[(q + 2) % 3] - p[q];
        return u.dot(v) / u.cross(v).norm();
      };
      m[mesh.F(f, c)] +=
          ((p[a] - p[c]).squaredNorm() * cotAt(b) + (p[b] - p[c]).squaredNorm() * cotAt(a)) / 8.0;
    }
  }
  return m;
}

namespace {
constexpr EnumName<MassType> kMassNames[] = {{MassType::kBarycentric, "barycentric"},
                                             {MassType::kMixedVoronoi, "voronoi"}};
}  // namespace

MassType parseMassType(const std::string& name) { return parseEnum(kMassNames, name, "mass"); }
const char* massTypeName(MassType type) { return enumName(kMassNames, type); }

}  // namespace shape
