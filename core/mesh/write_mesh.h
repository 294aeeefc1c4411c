// Writing meshes: OBJ, OFF and ASCII PLY (with optional per-vertex colours, for MeshLab).
#pragma once

#include <Eigen/Core>
#include <string>

#include "mesh/mesh.h"

namespace shape {

// Writes by the path's extension (.obj, .off, .ply) at full double precision.
// `colors` (optional, #V by 3, values in 0..255) is written only to PLY.
// Throws Error(kIo) when the file cannot be written, Error(kInvalidArgument) on an unknown
// extension.
void writeMesh(const std::string& path, const Mesh& mesh,
               const Eigen::Matrix<unsigned char, Eigen::Dynamic, 3>* colors = nullptr);

}  // namespace shape
