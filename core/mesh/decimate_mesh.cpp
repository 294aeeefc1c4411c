// Every OpenMesh decimater call is here.
#include "mesh/decimate_mesh.h"

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Core/System/omstream.hh>
#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModNormalFlippingT.hh>
#include <OpenMesh/Tools/Decimater/ModQuadricT.hh>
#include <mutex>
#include <vector>

#include "util/error.h"

namespace shape {
namespace {
struct DoubleTraits : public OpenMesh::DefaultTraits {
  using Point = OpenMesh::Vec3d;
  using Normal = OpenMesh::Vec3d;
};
using TriMesh = OpenMesh::TriMesh_ArrayKernelT<DoubleTraits>;
constexpr double kMaxNormalDeviationDegrees = 45;
}  // namespace

Mesh decimateMesh(const Mesh& mesh, int target_faces, int* left_out) {
  if (target_faces < 4)
    throw Error(ErrorCode::kInvalidArgument, "decimation target must be at least 4 faces");
  if (left_out) *left_out = 0;
  if (mesh.numFaces() <= target_faces) return mesh;
  // OpenMesh writes a line to its error stream for every face it cannot add: a client's mesh
  // with many non-manifold edges would write thousands into the server's log. They are
  // counted instead (the stream is off for the whole process; nothing else here uses it).
  static std::once_flag quiet;
  std::call_once(quiet, [] { omerr().disable(); });
  TriMesh tm;
  std::vector<TriMesh::VertexHandle> vh(mesh.numVertices());
  for (int v = 0; v < mesh.numVertices(); ++v)
    vh[v] = tm.add_vertex(TriMesh::Point(mesh.V(v, 0), mesh.V(v, 1), mesh.V(v, 2)));
  int rejected = 0;
  for (int f = 0; f < mesh.numFaces(); ++f)
    if (!tm.add_face(vh[mesh.F(f, 0)], vh[mesh.F(f, 1)], vh[mesh.F(f, 2)]).is_valid()) ++rejected;
  if (left_out) *left_out = rejected;

  tm.request_face_normals();
  tm.update_face_normals();
  OpenMesh::Decimater::DecimaterT<TriMesh> decimater(tm);
  OpenMesh::Decimater::ModQuadricT<TriMesh>::Handle quadric;
  decimater.add(quadric);
  decimater.module(quadric).unset_max_err();
  // A collapse that turns any remaining face by more than this is refused: no face flips or
  // degenerates, however many collapses it goes through.
  OpenMesh::Decimater::ModNormalFlippingT<TriMesh>::Handle no_flips;
  decimater.add(no_flips);
  decimater.module(no_flips).set_max_normal_deviation(kMaxNormalDeviationDegrees);
  if (!decimater.initialize())
    throw Error(ErrorCode::kInternal, "the decimater could not be initialised");
  decimater.decimate_to_faces(0, static_cast<size_t>(target_faces));
  tm.garbage_collection();

  Mesh out;
  out.V.resize(static_cast<Eigen::Index>(tm.n_vertices()), 3);
  for (const auto v : tm.vertices()) {
    const auto& p = tm.point(v);
    out.V.row(v.idx()) << p[0], p[1], p[2];
  }
  out.F.resize(static_cast<Eigen::Index>(tm.n_faces()), 3);
  for (const auto f : tm.faces()) {
    int c = 0;
    for (const auto v : tm.fv_range(f)) out.F(f.idx(), c++) = v.idx();
  }
  return out;
}

}  // namespace shape
