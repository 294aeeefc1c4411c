#include "mesh/repair_mesh.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <numeric>
#include <set>

#include "util/error.h"

namespace shape {
namespace {

struct UnionFind {
  std::vector<int> parent;
  explicit UnionFind(int n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int find(int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  void unite(int a, int b) { parent[find(a)] = find(b); }
};

}  // namespace

std::vector<std::string> MeshRepairs::describe() const {
  std::vector<std::string> out;
  auto add = [&](int n, const char* what) {
    if (n > 0) out.push_back(std::string(what) + ": " + std::to_string(n));
  };
  add(duplicate_vertices, "merged duplicate vertices");
  add(unreferenced_vertices, "removed unreferenced vertices");
  add(degenerate_faces, "removed degenerate faces");
  add(duplicate_faces, "removed duplicate faces");
  return out;
}

int countComponents(const Mesh& mesh) {
  UnionFind uf(mesh.numVertices());
  std::vector<char> used(mesh.numVertices(), 0);
  for (int f = 0; f < mesh.numFaces(); ++f) {
    for (int c = 0; c < 3; ++c) used[mesh.F(f, c)] = 1;
    uf.unite(mesh.F(f, 0), mesh.F(f, 1));
    uf.unite(mesh.F(f, 0), mesh.F(f, 2));
  }
  int n = 0;
  for (int v = 0; v < mesh.numVertices(); ++v)
    if (used[v] && uf.find(v) == v) ++n;
  return n;
}

Mesh repairMesh(const Mesh& in, MeshRepairs* report, std::vector<int>* vertex_map) {
  MeshRepairs rep;
  const int nv = in.numVertices();
  if (nv == 0) throw Error(ErrorCode::kInvalidMesh, "the mesh has no vertices");
  if (in.numFaces() == 0) throw Error(ErrorCode::kInvalidMesh, "the mesh has no faces");
  for (int v = 0; v < nv; ++v)
    if (!in.V.row(v).allFinite())
      throw Error(ErrorCode::kInvalidMesh,
                  "vertex " + std::to_string(v) + " has a non-finite coordinate (NaN or inf)");
  for (int f = 0; f < in.numFaces(); ++f)
    for (int c = 0; c < 3; ++c)
      if (in.F(f, c) < 0 || in.F(f, c) >= nv)
        throw Error(ErrorCode::kInvalidMesh, "face " + std::to_string(f) + " has vertex index " +
                                                 std::to_string(in.F(f, c)) + ", out of range 0.." +
                                                 std::to_string(nv - 1));

  // Merge vertices at identical positions (exact comparison: welding by tolerance would
  // change the geometry of fine meshes).
  std::vector<int> canon(nv);
  {
    std::map<std::array<double, 3>, int> seen;
    for (int v = 0; v < nv; ++v) {
      const std::array<double, 3> key{in.V(v, 0), in.V(v, 1), in.V(v, 2)};
      auto [it, inserted] = seen.emplace(key, v);
      canon[v] = it->second;
      if (!inserted) ++rep.duplicate_vertices;
    }
  }

  // Degenerate faces: a repeated corner after merging, or an area that is zero relative to
  // the mesh's size (those make the cotangent weights infinite).
  const double diag = (in.V.colwise().maxCoeff() - in.V.colwise().minCoeff()).norm();
  const double area_eps = 1e-14 * diag * diag;
  std::vector<Eigen::Vector3i> faces;
  faces.reserve(in.numFaces());
  std::set<std::array<int, 3>> face_keys;
  for (int f = 0; f < in.numFaces(); ++f) {
    const Eigen::Vector3i t(canon[in.F(f, 0)], canon[in.F(f, 1)], canon[in.F(f, 2)]);
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
      ++rep.degenerate_faces;
      continue;
    }
    const Eigen::Vector3d a = in.V.row(t[0]), b = in.V.row(t[1]), c = in.V.row(t[2]);
    if (!(0.5 * (b - a).cross(c - a).norm() > area_eps)) {
      ++rep.degenerate_faces;
      continue;
    }
    std::array<int, 3> key{t[0], t[1], t[2]};
    std::sort(key.begin(), key.end());
    if (!face_keys.insert(key).second) {
      ++rep.duplicate_faces;
      continue;
    }
    faces.push_back(t);
  }
  if (faces.empty())
    throw Error(ErrorCode::kInvalidMesh,
                "every face is degenerate (zero area or repeated corners): total area is zero");

  // Drop unreferenced vertices (including the merged duplicates), keeping the order.
  std::vector<char> used(nv, 0);
  for (const auto& t : faces)
    for (int c = 0; c < 3; ++c) used[t[c]] = 1;
  std::vector<int> new_index(nv, -1);
  int next = 0;
  for (int v = 0; v < nv; ++v)
    if (used[v]) new_index[v] = next++;
  int merged_unused = 0;
  for (int v = 0; v < nv; ++v)
    if (!used[v] && canon[v] == v) ++merged_unused;
  rep.unreferenced_vertices = merged_unused;

  Mesh out;
  out.V.resize(next, 3);
  for (int v = 0; v < nv; ++v)
    if (used[v]) out.V.row(new_index[v]) = in.V.row(v);
  out.F.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f)
    for (int c = 0; c < 3; ++c) out.F(static_cast<Eigen::Index>(f), c) = new_index[faces[f][c]];
  if (!(surfaceArea(out) > 0)) throw Error(ErrorCode::kInvalidMesh, "the mesh has zero total area");
  rep.components = countComponents(out);
  if (vertex_map) {
    vertex_map->assign(nv, -1);
    for (int v = 0; v < nv; ++v) (*vertex_map)[v] = new_index[canon[v]];
  }
  if (report) *report = rep;
  return out;
}

}  // namespace shape
