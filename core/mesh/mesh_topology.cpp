#include "mesh/mesh_topology.h"

#include <algorithm>
#include <map>
#include <numeric>
#include <utility>
#include <vector>

#include "mesh/repair_mesh.h"

namespace shape {
namespace {

int find(std::vector<int>& parent, int x) {
  while (parent[x] != x) x = parent[x] = parent[parent[x]];
  return x;
}

}  // namespace

MeshTopology meshTopology(const Mesh& mesh) {
  MeshTopology t;
  const int n = mesh.numVertices();
  t.faces = mesh.numFaces();
  // Undirected edge -> (faces using it a->b, faces using it b->a).
  std::map<std::pair<int, int>, std::pair<int, int>> edges;
  std::vector<std::vector<int>> faces_of(n);
  for (int f = 0; f < t.faces; ++f)
    for (int c = 0; c < 3; ++c) {
      const int a = mesh.F(f, c), b = mesh.F(f, (c + 1) % 3);
      auto& e = edges[{std::min(a, b), std::max(a, b)}];
      (a < b ? e.first : e.second) += 1;
      faces_of[a].push_back(f);
    }
  t.edges = static_cast<int>(edges.size());
  for (const auto& [key, uses] : edges) {
    const int count = uses.first + uses.second;
    if (count == 1) ++t.boundary_edges;
    if (count >= 3) ++t.nonmanifold_edges;
    if (count == 2 && (uses.first == 2 || uses.second == 2)) ++t.inconsistent_edges;
  }
  for (int v = 0; v < n; ++v)
    if (!faces_of[v].empty()) ++t.vertices;
  t.components = countComponents(mesh);
  // A vertex is manifold when its faces form one fan: faces around it joined through the
  // edges at the vertex.
  for (int v = 0; v < n; ++v) {
    const std::vector<int>& around = faces_of[v];
    if (around.size() < 2) continue;
    std::vector<int> parent(around.size());
    std::iota(parent.begin(), parent.end(), 0);
    std::map<int, int> first_with;  // other vertex of an edge at v -> a face index in `around`
    for (size_t i = 0; i < around.size(); ++i)
      for (int c = 0; c < 3; ++c) {
        const int w = mesh.F(around[i], c);
        if (w == v) continue;
        auto [it, fresh] = first_with.emplace(w, static_cast<int>(i));
        if (!fresh) parent[find(parent, static_cast<int>(i))] = find(parent, it->second);
      }
    int fans = 0;
    for (size_t i = 0; i < around.size(); ++i)
      fans += find(parent, static_cast<int>(i)) == static_cast<int>(i);
    if (fans > 1) ++t.nonmanifold_vertices;
  }
  return t;
}

}  // namespace shape
