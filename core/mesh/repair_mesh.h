// Validation and repair of a raw mesh (SPEC §1). What cannot be used is rejected with
// Error(kInvalidMesh) naming the problem; what can be repaired is repaired and counted.
#pragma once

#include <string>
#include <vector>

#include "mesh/mesh.h"

namespace shape {

struct MeshRepairs {
  int duplicate_vertices = 0;     // vertices at exactly the position of an earlier one, merged
  int unreferenced_vertices = 0;  // vertices no face uses, removed
  int degenerate_faces = 0;       // faces with a repeated corner or (near) zero area, removed
  int duplicate_faces = 0;        // faces over the same three vertices as an earlier one, removed
  int components = 0;             // connected components after repair (>1 is legal)

  bool any() const {
    return duplicate_vertices || unreferenced_vertices || degenerate_faces || duplicate_faces;
  }
  // One human-readable line per non-zero repair, e.g. "merged 3 duplicate vertices".
  std::vector<std::string> describe() const;
};

// Rejects: no vertices, no faces, a non-finite coordinate, a face index out of range, zero
// total area, or nothing left after removing degenerate faces. Repairs the rest (see
// MeshRepairs). Vertex order is kept for the vertices that remain; `vertex_map` (when given)
// receives, for every input vertex, its index in the result or -1 when it was removed.
Mesh repairMesh(const Mesh& in, MeshRepairs* report = nullptr,
                std::vector<int>* vertex_map = nullptr);

// Number of connected components (vertices joined by faces), counting only referenced
// vertices.
int countComponents(const Mesh& mesh);

}  // namespace shape
