// The combinatorial facts of a triangle mesh that a simplification must keep: Euler
// characteristic, components, boundary and non-manifold edges and vertices.
#pragma once

#include "mesh/mesh.h"

namespace shape {

struct MeshTopology {
  int vertices = 0, edges = 0, faces = 0;  // referenced vertices, distinct undirected edges
  int components = 0;                      // connected through faces
  int boundary_edges = 0;                  // edges of exactly one face
  int nonmanifold_edges = 0;               // edges of three or more faces
  int nonmanifold_vertices = 0;            // vertices whose faces form more than one fan
  int inconsistent_edges = 0;              // interior edges whose two faces run the same way
                                           // (orientation not coherent)

  int euler() const { return vertices - edges + faces; }  // χ = 2 − 2g per closed component
  bool manifold() const { return nonmanifold_edges == 0 && nonmanifold_vertices == 0; }
};

MeshTopology meshTopology(const Mesh& mesh);

}  // namespace shape
