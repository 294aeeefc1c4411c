// The whole input path of a mesh: read, validate and repair, optionally decimate, and
// normalise to unit area (SPEC §1). Every layer above takes a PreparedMesh's `mesh`.
#pragma once

#include <string>

#include "mesh/mesh.h"
#include "mesh/read_mesh.h"
#include "mesh/repair_mesh.h"

namespace shape {

struct PrepareOptions {
  int target_faces = 0;        // decimate to at most this many faces first; 0 keeps the mesh
  bool normalize_area = true;  // scale to total area 1 about the area-weighted centroid
};

struct PreparedMesh {
  Mesh mesh;                 // repaired, decimated and normalised
  ReadReport read;           // what the reader did (format, triangulation)
  MeshRepairs repairs;       // what repairMesh did
  double original_area = 0;  // total area before normalisation
  int faces_before_decimation = 0;
  int faces_left_out = 0;       // faces the decimation could not hold (non-manifold), left out
  std::vector<int> vertex_map;  // input vertex -> vertex of `mesh`, -1 if removed (no decimation)
};

// Validates, repairs, decimates and normalises an in-memory mesh. Throws Error(kInvalidMesh).
PreparedMesh prepareMesh(const Mesh& raw, const PrepareOptions& options = {});

// readMesh + prepareMesh. `limits` bound what is read (Error(kResourceExhausted) above them,
// before the body is parsed when a header announces the counts).
PreparedMesh loadMesh(const std::string& path, const PrepareOptions& options = {},
                      const ReadLimits& limits = {});

// readMeshFromBytes + prepareMesh, with the same limits.
PreparedMesh loadMeshFromBytes(const std::string& bytes, const std::string& format,
                               const PrepareOptions& options = {}, const ReadLimits& limits = {});

// Translates the area-weighted centroid to the origin and scales to total area 1.
// Returns the area before scaling.
double normalizeArea(Mesh& mesh);

}  // namespace shape
