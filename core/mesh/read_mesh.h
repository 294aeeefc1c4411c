// Reading meshes from files or bytes: OFF, OBJ, PLY and STL, ASCII and binary (SPEC §1),
// through OpenMesh. Polygons are fan-triangulated. The result is NOT validated or repaired:
// call repairMesh() (repair_mesh.h) or prepareMesh() (prepare_mesh.h) next.
#pragma once

#include <string>

#include "mesh/mesh.h"

namespace shape {

struct ReadReport {
  std::string format;                 // "off", "obj", "ply" or "stl"
  int polygons_triangulated = 0;      // faces with more than 3 corners split into triangles
  int nonmanifold_faces_dropped = 0;  // faces OpenMesh could not add (complex edge/vertex)
};

// Format from a file name's extension ("off", "obj", "ply", "stl"), or "" when unknown.
std::string formatFromPath(const std::string& path);

// Format from the content's first bytes, or "" when it cannot be told.
std::string detectFormat(const std::string& bytes);

// Reads a mesh file. Throws Error(kIo) when the file cannot be opened, Error(kInvalidMesh)
// when it is empty, of an unknown format, unparsable or truncated.
Mesh readMesh(const std::string& path, ReadReport* report = nullptr);

// Reads a mesh from its file content; format "" means detect it. Same errors as readMesh.
Mesh readMeshFromBytes(const std::string& bytes, const std::string& format,
                       ReadReport* report = nullptr);

}  // namespace shape
