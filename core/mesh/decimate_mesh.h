// Simplification to a target face count with OpenMesh's quadric-error decimater (the paper
// simplified every SHREC mesh to 2,000 faces before computing descriptors).
#pragma once

#include "mesh/mesh.h"

namespace shape {

// Collapses edges by quadric error until at most `target_faces` faces remain (or no legal
// collapse is left). A collapse is legal when it keeps the topology and manifoldness
// (OpenMesh's link condition) and turns no remaining face by more than 45°, so no face flips
// or degenerates in a collapse. Vertices stay where they were (halfedge collapses). Returns the
// mesh unchanged when it already has that few faces. A face that OpenMesh's halfedge mesh
// cannot hold (a third face on an edge, or one that a non-manifold vertex's fans cannot take)
// is left out of the result and counted in *left_out (when given); nothing is printed.
// Throws Error(kInvalidArgument) when target_faces < 4.
Mesh decimateMesh(const Mesh& mesh, int target_faces, int* left_out = nullptr);

}  // namespace shape
