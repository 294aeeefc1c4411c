#include "mesh/prepare_mesh.h"

#include <cmath>

#include "mesh/decimate_mesh.h"
#include "util/error.h"

namespace shape {

double normalizeArea(Mesh& mesh) {
  const Eigen::VectorXd areas = faceAreas(mesh);
  const double area = areas.sum();
  if (!(area > 0)) throw Error(ErrorCode::kInvalidMesh, "the mesh has zero total area");
  Eigen::RowVector3d centroid = Eigen::RowVector3d::Zero();
  for (int f = 0; f < mesh.numFaces(); ++f)
    centroid += areas[f] *
                (mesh.V.row(mesh.F(f, 0)) + mesh.V.row(mesh.F(f, 1)) + mesh.V.row(mesh.F(f, 2))) /
                3.0;
  centroid /= area;
  mesh.V.rowwise() -= centroid;
  mesh.V *= 1.0 / std::sqrt(area);
  return area;
}

PreparedMesh prepareMesh(const Mesh& raw, const PrepareOptions& options) {
  PreparedMesh out;
  out.mesh = repairMesh(raw, &out.repairs, &out.vertex_map);
  out.faces_before_decimation = out.mesh.numFaces();
  if (options.target_faces > 0 && out.mesh.numFaces() > options.target_faces) {
    out.mesh = repairMesh(decimateMesh(out.mesh, options.target_faces, &out.faces_left_out));
    out.vertex_map.clear();  // decimation moves vertices: no map to the input survives
    out.repairs.components = countComponents(out.mesh);
  }
  out.original_area = surfaceArea(out.mesh);
  if (options.normalize_area) normalizeArea(out.mesh);
  return out;
}

PreparedMesh loadMesh(const std::string& path, const PrepareOptions& options,
                      const ReadLimits& limits) {
  ReadReport read;
  Mesh raw = readMesh(path, &read, limits);
  try {
    PreparedMesh p = prepareMesh(raw, options);
    p.read = read;
    return p;
  } catch (const Error& e) {
    throw Error(e.code(), path + ": " + e.what());
  }
}

PreparedMesh loadMeshFromBytes(const std::string& bytes, const std::string& format,
                               const PrepareOptions& options, const ReadLimits& limits) {
  ReadReport read;
  Mesh raw = readMeshFromBytes(bytes, format, &read, limits);
  PreparedMesh p = prepareMesh(raw, options);
  p.read = read;
  return p;
}

}  // namespace shape
