#include "mesh/primitives.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <utility>
#include <vector>

#include "util/error.h"

namespace shape {

Mesh icosphere(int subdivisions) {
  if (subdivisions < 0 || subdivisions > 8)
    throw Error(ErrorCode::kInvalidArgument, "icosphere subdivisions must be in 0..8");
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                                    {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                                    {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  for (auto& p : v) p.normalize();
  std::vector<Eigen::Vector3i> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                    {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                    {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                    {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (int s = 0; s < subdivisions; ++s) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      const int idx = static_cast<int>(v.size()) - 1;
      mid.emplace(key, idx);
      return idx;
    };
    std::vector<Eigen::Vector3i> nf;
    nf.reserve(f.size() * 4);
    for (const auto& tri : f) {
      const int a = midpoint(tri[0], tri[1]), b = midpoint(tri[1], tri[2]),
                c = midpoint(tri[2], tri[0]);
      nf.emplace_back(tri[0], a, c);
      nf.emplace_back(tri[1], b, a);
      nf.emplace_back(tri[2], c, b);
      nf.emplace_back(a, b, c);
    }
    f.swap(nf);
  }
  Mesh m;
  m.V.resize(static_cast<Eigen::Index>(v.size()), 3);
  for (size_t i = 0; i < v.size(); ++i) m.V.row(static_cast<Eigen::Index>(i)) = v[i];
  m.F.resize(static_cast<Eigen::Index>(f.size()), 3);
  for (size_t i = 0; i < f.size(); ++i) m.F.row(static_cast<Eigen::Index>(i)) = f[i];
  return m;
}

Mesh torus(double R, double r, int nu, int nv) {
  if (nu < 3 || nv < 3 || !(R > r) || !(r > 0))
    throw Error(ErrorCode::kInvalidArgument, "torus needs nu, nv >= 3 and R > r > 0");
  Mesh m;
  m.V.resize(nu * nv, 3);
  m.F.resize(2 * nu * nv, 3);
  for (int i = 0; i < nu; ++i) {
    const double u = 2 * M_PI * i / nu;
    for (int j = 0; j < nv; ++j) {
      const double w = 2 * M_PI * j / nv;
      m.V.row(i * nv + j) << (R + r * std::cos(w)) * std::cos(u),
          (R + r * std::cos(w)) * std::sin(u), r * std::sin(w);
    }
  }
  int f = 0;
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      const int a = i * nv + j, b = ((i + 1) % nu) * nv + j, c = ((i + 1) % nu) * nv + (j + 1) % nv,
                d = i * nv + (j + 1) % nv;
      m.F.row(f++) << a, b, c;
      m.F.row(f++) << a, c, d;
    }
  return m;
}

Mesh grid(int nx, int ny) {
  if (nx < 2 || ny < 2) throw Error(ErrorCode::kInvalidArgument, "grid needs nx, ny >= 2");
  Mesh m;
  m.V.resize(nx * ny, 3);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i)
      m.V.row(j * nx + i) << double(i) / (nx - 1), double(j) / (ny - 1), 0;
  m.F.resize(2 * (nx - 1) * (ny - 1), 3);
  int f = 0;
  for (int j = 0; j + 1 < ny; ++j)
    for (int i = 0; i + 1 < nx; ++i) {
      const int a = j * nx + i, b = a + 1, c = a + nx + 1, d = a + nx;
      m.F.row(f++) << a, b, c;
      m.F.row(f++) << a, c, d;
    }
  return m;
}

}  // namespace shape

namespace shape {

Mesh capsule(double radius, double length, int nu, int nv) {
  if (nu < 3 || nv < 4 || !(radius > 0) || !(length >= 0))
    throw Error(ErrorCode::kInvalidArgument, "capsule needs nu >= 3, nv >= 4, radius > 0");
  // Rings by arc length along the profile: cap quarter circle, straight part, cap.
  const double cap = M_PI / 2 * radius, total = 2 * cap + length;
  std::vector<std::pair<double, double>> rings;  // (z, r) excluding the poles
  for (int j = 1; j < nv; ++j) {
    const double s = total * j / nv;
    if (s < cap) {
      const double a = s / radius;  // angle from the bottom pole
      rings.emplace_back(-radius * std::cos(a), radius * std::sin(a));
    } else if (s <= cap + length) {
      rings.emplace_back(s - cap, radius);
    } else {
      const double a = (total - s) / radius;
      rings.emplace_back(length + radius * std::cos(a), radius * std::sin(a));
    }
  }
  const int nr = static_cast<int>(rings.size());
  Mesh m;
  m.V.resize(nr * nu + 2, 3);
  for (int j = 0; j < nr; ++j)
    for (int i = 0; i < nu; ++i) {
      const double u = 2 * M_PI * i / nu;
      m.V.row(j * nu + i) << rings[j].second * std::cos(u), rings[j].second * std::sin(u),
          rings[j].first;
    }
  const int bottom = nr * nu, top = nr * nu + 1;
  m.V.row(bottom) << 0, 0, -radius;
  m.V.row(top) << 0, 0, length + radius;
  std::vector<Eigen::Vector3i> f;
  for (int i = 0; i < nu; ++i) f.emplace_back(bottom, (i + 1) % nu, i);
  for (int j = 0; j + 1 < nr; ++j)
    for (int i = 0; i < nu; ++i) {
      const int a = j * nu + i, b = j * nu + (i + 1) % nu, c = (j + 1) * nu + (i + 1) % nu,
                d = (j + 1) * nu + i;
      f.emplace_back(a, b, c);
      f.emplace_back(a, c, d);
    }
  for (int i = 0; i < nu; ++i) f.emplace_back(top, (nr - 1) * nu + i, (nr - 1) * nu + (i + 1) % nu);
  m.F.resize(static_cast<Eigen::Index>(f.size()), 3);
  for (size_t i = 0; i < f.size(); ++i) m.F.row(static_cast<Eigen::Index>(i)) = f[i];
  return m;
}

Mesh bendMesh(const Mesh& mesh, double joint_z, double angle, double width) {
  Mesh out = mesh;
  for (int v = 0; v < mesh.numVertices(); ++v) {
    const double z = mesh.V(v, 2);
    double t = (z - joint_z) / std::max(width, 1e-9) + 0.5;
    t = std::min(1.0, std::max(0.0, t));
    const double a = angle * t * t * (3 - 2 * t);  // smoothstep blend of the rotation
    if (a == 0) continue;
    const double y = mesh.V(v, 1), dz = z - joint_z;
    out.V(v, 1) = std::cos(a) * y - std::sin(a) * dz;
    out.V(v, 2) = joint_z + std::sin(a) * y + std::cos(a) * dz;
  }
  return out;
}

Mesh lumpyCapsule(int nu, int nv) {
  const double radius = 0.2, length = 2.0;
  Mesh m = capsule(radius, length, nu, nv);
  struct Bump {
    double angle, z, height, width;
  };
  const Bump bumps[] = {{0.0, 0.35, 0.10, 0.10}, {3.5, 1.55, 0.07, 0.07}, {1.75, 1.9, 0.14, 0.12}};
  const RowMatrixX3d V = m.V;
  for (int v = 0; v < m.numVertices(); ++v) {
    const Eigen::RowVector3d p = V.row(v);
    // Outward direction: away from the nearest point of the axis segment.
    const Eigen::RowVector3d axis(0, 0, std::clamp(p[2], 0.0, length));
    const Eigen::RowVector3d out = (p - axis).normalized();
    double d = 0;
    for (const Bump& b : bumps) {
      const Eigen::RowVector3d c(radius * std::cos(b.angle), radius * std::sin(b.angle), b.z);
      d += b.height * std::exp(-(p - c).squaredNorm() / (2 * b.width * b.width));
    }
    m.V.row(v) = p + d * out;
  }
  return m;
}

}  // namespace shape
