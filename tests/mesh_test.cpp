// Mesh input: formats, the broken-mesh folder, repairs, normalisation and decimation.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <iostream>
#include <map>

#include "mesh/decimate_mesh.h"
#include "mesh/mesh_topology.h"
#include "mesh/prepare_mesh.h"
#include "mesh/primitives.h"
#include "mesh/write_mesh.h"
#include "test_util.h"
#include "util/error.h"

namespace shape {
namespace {

using test::TempDir;
using test::writeText;

// Expects loadMesh(path) to throw Error(kInvalidMesh) whose message contains `needle`.
void expectInvalid(const std::string& path, const std::string& needle) {
  try {
    loadMesh(path);
    ADD_FAILURE() << path << " was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidMesh) << e.what();
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos)
        << "message '" << e.what() << "' does not mention '" << needle << "'";
  }
}

TEST(MeshInput, BrokenMeshFolderGivesTheExpectedErrors) {
  TempDir dir("broken");
  const std::string tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
  const std::vector<std::pair<std::string, std::pair<std::string, std::string>>> cases = {
      {"empty.obj", {"", "empty"}},
      {"blank.off", {"\n  \n", "empty"}},
      {"no_faces.obj", {tri, "no faces"}},
      {"nan.obj", {"v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", "non-finite"}},
      {"inf.off", {"OFF\n3 1 0\n0 0 0\n1 0 0\n0 inf 0\n3 0 1 2\n", "non-finite"}},
      {"index_obj.obj", {tri + "f 1 2 4\n", "out of range"}},
      {"index_zero.obj", {tri + "f 0 1 2\n", "out of range"}},
      {"index_off.off", {"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n", "out of range"}},
      {"negative_off.off", {"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n", "out of range"}},
      {"zero_area.obj", {"v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n", "zero"}},
      {"truncated.off", {"OFF\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n", "truncated"}},
      {"truncated_face.off", {"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1\n", "truncated"}},
      {"no_header.off", {"3 1 0\n0 0 0\n", "OFF"}},
      {"garbage.ply", {"ply\nthis is not a ply header\n", "cannot parse"}},
      {"unknown.xyz", {"hello world\n", "format"}},
  };
  for (const auto& [name, content_needle] : cases) {
    SCOPED_TRACE(name);
    writeText(dir.file(name), content_needle.first);
    expectInvalid(dir.file(name), content_needle.second);
  }
  // A binary STL that announces more triangles than it holds.
  std::string stl(80, '\0');
  const uint32_t count = 10;
  stl.append(reinterpret_cast<const char*>(&count), 4);
  stl.append(50 * 3, '\0');
  writeText(dir.file("truncated.stl"), stl);
  expectInvalid(dir.file("truncated.stl"), "truncated");
}

TEST(MeshInput, MissingFileIsAnIoError) {
  try {
    loadMesh("/nonexistent/mesh.obj");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kIo);
  }
}

TEST(MeshInput, EveryFormatReadsTheSameTorus) {
  TempDir dir("formats");
  const Mesh t = torus(1.0, 0.4, 20, 12);
  writeMesh(dir.file("t.obj"), t);
  writeMesh(dir.file("t.off"), t);
  writeMesh(dir.file("t.ply"), t);
  test::writeBinaryStl(dir.file("t.stl"), t);
  test::writeBinaryPly(dir.file("tb.ply"), t);
  // ASCII STL
  {
    std::ofstream o(dir.file("ta.stl"));
    o << "solid t\n";
    for (int f = 0; f < t.numFaces(); ++f) {
      o << "facet normal 0 0 0\nouter loop\n";
      for (int c = 0; c < 3; ++c)
        o << "vertex " << t.V(t.F(f, c), 0) << ' ' << t.V(t.F(f, c), 1) << ' ' << t.V(t.F(f, c), 2)
          << "\n";
      o << "endloop\nendfacet\n";
    }
    o << "endsolid t\n";
  }
  const double area = surfaceArea(t);
  for (const char* name : {"t.obj", "t.off", "t.ply", "t.stl", "tb.ply", "ta.stl"}) {
    SCOPED_TRACE(name);
    const PreparedMesh p = loadMesh(dir.file(name));
    EXPECT_EQ(p.mesh.numVertices(), t.numVertices());
    EXPECT_EQ(p.mesh.numFaces(), t.numFaces());
    EXPECT_EQ(p.repairs.components, 1);
    EXPECT_NEAR(p.original_area, area, 1e-5 * area);
    EXPECT_NEAR(surfaceArea(p.mesh), 1.0, 1e-12);
  }
}

TEST(MeshInput, BytesWithoutFormatAreDetected) {
  const std::string off = "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  EXPECT_EQ(detectFormat(off), "off");
  EXPECT_EQ(detectFormat("ply\nformat ascii 1.0\n"), "ply");
  EXPECT_EQ(detectFormat("# comment\nv 0 0 0\n"), "obj");
  const PreparedMesh p = loadMeshFromBytes(off, "");
  EXPECT_EQ(p.mesh.numFaces(), 1);
}

TEST(MeshInput, PolygonsAreTriangulated) {
  TempDir dir("poly");
  writeText(dir.file("quad.off"),
            "OFF\n5 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n0.5 2 0\n4 0 1 2 3\n3 3 2 4\n");
  const PreparedMesh p = loadMesh(dir.file("quad.off"));
  EXPECT_EQ(p.mesh.numFaces(), 3);
  EXPECT_EQ(p.read.polygons_triangulated, 1);
}

TEST(MeshRepair, RepairsAreMadeAndCounted) {
  // Two triangles sharing an edge by position only (duplicate vertices), an unreferenced
  // vertex, a degenerate face and a duplicated face.
  Mesh m;
  m.V.resize(7, 3);
  m.V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0, 5, 5, 5;
  m.F.resize(4, 3);
  m.F << 0, 1, 2,  // first triangle
      3, 5, 4,     // second, on duplicates of vertices 1 and 2
      0, 1, 3,     // degenerate once 3 is merged into 1
      2, 1, 0;     // the first triangle again
  MeshRepairs rep;
  std::vector<int> map;
  const Mesh r = repairMesh(m, &rep, &map);
  EXPECT_EQ(rep.duplicate_vertices, 2);
  EXPECT_EQ(rep.unreferenced_vertices, 1);
  EXPECT_EQ(rep.degenerate_faces, 1);
  EXPECT_EQ(rep.duplicate_faces, 1);
  EXPECT_EQ(rep.components, 1);
  EXPECT_EQ(r.numVertices(), 4);
  EXPECT_EQ(r.numFaces(), 2);
  EXPECT_EQ(map[3], map[1]);
  EXPECT_EQ(map[6], -1);
  EXPECT_EQ(rep.describe().size(), 4u);
}

TEST(MeshRepair, SeveralComponentsAreLegalAndCounted) {
  Mesh a = icosphere(1), b = torus(1.0, 0.3, 10, 8);
  Mesh m;
  m.V.resize(a.numVertices() + b.numVertices(), 3);
  m.V << a.V, (b.V.rowwise() + Eigen::RowVector3d(5, 0, 0));
  m.F.resize(a.numFaces() + b.numFaces(), 3);
  m.F << a.F, (b.F.array() + a.numVertices()).matrix();
  MeshRepairs rep;
  repairMesh(m, &rep);
  EXPECT_EQ(rep.components, 2);
  EXPECT_FALSE(rep.any());
}

TEST(MeshPrepare, NormalisesAreaAndCentres) {
  Mesh s = icosphere(2);
  s.V = (s.V * 7.0).rowwise() + Eigen::RowVector3d(3, -2, 1);
  PreparedMesh p = prepareMesh(s);
  EXPECT_NEAR(surfaceArea(p.mesh), 1.0, 1e-12);
  EXPECT_LT(p.mesh.V.colwise().mean().norm(), 1e-9);
  EXPECT_NEAR(p.original_area, surfaceArea(s), 1e-9);
}

// Per-vertex normals (area-weighted face normals).
RowMatrixX3d vertexNormals(const Mesh& m) {
  RowMatrixX3d N = RowMatrixX3d::Zero(m.numVertices(), 3);
  for (int f = 0; f < m.numFaces(); ++f) {
    const Eigen::RowVector3d a = m.V.row(m.F(f, 0)), b = m.V.row(m.F(f, 1)), c = m.V.row(m.F(f, 2));
    const Eigen::RowVector3d n = (b - a).cross(c - a);
    for (int k = 0; k < 3; ++k) N.row(m.F(f, k)) += n;
  }
  for (int v = 0; v < m.numVertices(); ++v) N.row(v).normalize();
  return N;
}

// Faces of `coarse` that face against the surface they replace: against the sum of the
// original normals at their three corners. Decimation by halfedge collapse keeps every
// remaining vertex where it was, so each corner is an original vertex (found by position).
int flippedFaces(const Mesh& original, const Mesh& coarse) {
  const RowMatrixX3d N = vertexNormals(original);
  std::map<std::array<double, 3>, int> at;
  for (int v = 0; v < original.numVertices(); ++v)
    at[{original.V(v, 0), original.V(v, 1), original.V(v, 2)}] = v;
  int flipped = 0;
  for (int f = 0; f < coarse.numFaces(); ++f) {
    const Eigen::RowVector3d a = coarse.V.row(coarse.F(f, 0)), b = coarse.V.row(coarse.F(f, 1)),
                             c = coarse.V.row(coarse.F(f, 2));
    Eigen::RowVector3d expected = Eigen::RowVector3d::Zero();
    for (int k = 0; k < 3; ++k) {
      const int v = coarse.F(f, k);
      auto it = at.find({coarse.V(v, 0), coarse.V(v, 1), coarse.V(v, 2)});
      EXPECT_NE(it, at.end()) << "vertex " << v << " is not an original vertex";
      if (it != at.end()) expected += N.row(it->second);
    }
    if ((b - a).cross(c - a).dot(expected) < 0) ++flipped;
  }
  return flipped;
}

// Interior edges where the surface folds back on itself: the two faces' normals more than
// 120° apart (a face flipped over its neighbour).
int foldedEdges(const Mesh& m) {
  std::map<std::pair<int, int>, std::vector<int>> faces_of;
  for (int f = 0; f < m.numFaces(); ++f)
    for (int c = 0; c < 3; ++c) {
      const int a = m.F(f, c), b = m.F(f, (c + 1) % 3);
      faces_of[{std::min(a, b), std::max(a, b)}].push_back(f);
    }
  auto normal = [&](int f) {
    const Eigen::RowVector3d a = m.V.row(m.F(f, 0)), b = m.V.row(m.F(f, 1)), c = m.V.row(m.F(f, 2));
    return Eigen::RowVector3d((b - a).cross(c - a).normalized());
  };
  int folded = 0;
  for (const auto& [edge, faces] : faces_of)
    if (faces.size() == 2 && normal(faces[0]).dot(normal(faces[1])) < -0.5) ++folded;
  return folded;
}

// What decimation must keep: the topology, manifoldness, a coherent orientation, and every
// face facing the way the surface it replaces faced.
// `flip_share`: the share of faces allowed to face against their corners' original normals
// (0 on smooth shapes; on scanned detail finer than the target's faces, such as fingers a
// face wide, the corners' normals disagree among themselves).
void expectCleanDecimation(const Mesh& original, const Mesh& coarse, int target,
                           const std::string& what, double flip_share = 0) {
  const MeshTopology before = meshTopology(original), after = meshTopology(coarse);
  EXPECT_LE(coarse.numFaces(), target) << what;
  EXPECT_GE(coarse.numFaces(), target * 9 / 10) << what;
  EXPECT_EQ(after.euler(), before.euler()) << what;
  EXPECT_EQ(after.components, before.components) << what;
  EXPECT_EQ(after.boundary_edges > 0, before.boundary_edges > 0) << what;
  EXPECT_TRUE(after.manifold()) << what << ": " << after.nonmanifold_edges << " edges, "
                                << after.nonmanifold_vertices << " vertices";
  EXPECT_EQ(after.inconsistent_edges, 0) << what;
  const int flipped = flippedFaces(original, coarse);
  EXPECT_LE(flipped, flip_share * coarse.numFaces()) << what;
  std::cout << what << ": " << coarse.numFaces() << " faces, " << flipped
            << " against their corners' normals; folded edges (> 120°) " << foldedEdges(original)
            << " before, " << foldedEdges(coarse) << " after\n";
  const Eigen::VectorXd areas = faceAreas(coarse);
  EXPECT_GT(areas.minCoeff(), 1e-12 * areas.sum()) << what << ": a degenerate face";
}

TEST(MeshDecimate, KeepsTopologyManifoldnessAndOrientation) {
  // Genus 0, genus 1, an open grid (a disc), two components of very different size, and a
  // bumpy sphere with slivers (a thin band of needle triangles).
  Mesh bumpy = icosphere(5);  // 20,480 faces
  for (int v = 0; v < bumpy.numVertices(); ++v) {
    const Eigen::RowVector3d p = bumpy.V.row(v);
    bumpy.V.row(v) = p * (1 + 0.2 * std::sin(5 * p.x()) * std::cos(3 * p.y()));
  }
  Mesh slivers = icosphere(4);
  for (int v = 0; v < slivers.numVertices(); ++v)
    if (std::abs(slivers.V(v, 2)) < 0.3) slivers.V(v, 2) *= 0.02;  // squash a band flat
  Mesh pair = icosphere(4);
  Mesh small = icosphere(1);
  small.V = (small.V * 0.05).rowwise() + Eigen::RowVector3d(3, 0, 0);
  pair = test::disjointUnion({pair, small});
  const std::vector<std::pair<std::string, Mesh>> cases = {{"bumpy sphere", bumpy},
                                                           {"torus", torus(1.0, 0.3, 120, 60)},
                                                           {"grid", grid(60, 60)},
                                                           {"two components", pair},
                                                           {"slivers", slivers}};
  for (const auto& [what, m] : cases) expectCleanDecimation(m, decimateMesh(m, 2000), 2000, what);
}

TEST(MeshDecimate, TOSCAMeshesTo2000FacesStayClean) {
  const auto dir = test::unpackedDataset("tosca-hires");
  if (dir.empty()) GTEST_SKIP() << "tosca-hires is absent (../shared/data/unpack tosca-hires)";
  // The smallest and the largest character, and two in between.
  for (const char* name : {"wolf0.off", "cat0.off", "centaur0.off", "david0.off"}) {
    const PreparedMesh p = loadMesh((dir / "meshes" / name).string());
    expectCleanDecimation(p.mesh, decimateMesh(p.mesh, 2000), 2000, name, 0.01);
  }
}

// Faces past the second on an edge (a fin of 300 triangles on one edge of a sphere) cannot be
// held by the halfedge mesh: they are left out and counted, silently (OpenMesh would print a
// line for each, into a server's log), and what remains decimates cleanly.
TEST(MeshDecimate, LeavesOutAndCountsFacesOnNonManifoldEdgesWithoutPrinting) {
  const Mesh sphere = icosphere(4);  // 5,120 faces
  Mesh finned = sphere;
  constexpr int kFin = 300;
  const int a = sphere.F(0, 0), b = sphere.F(0, 1);
  finned.V.conservativeResize(sphere.numVertices() + kFin, 3);
  finned.F.conservativeResize(sphere.numFaces() + kFin, 3);
  for (int i = 0; i < kFin; ++i) {
    const Eigen::RowVector3d mid = 0.5 * (sphere.V.row(a) + sphere.V.row(b));
    const double t = 2 * M_PI * i / kFin;
    finned.V.row(sphere.numVertices() + i) =
        1.3 * mid + 0.1 * Eigen::RowVector3d(std::cos(t), std::sin(t), 0.5);
    finned.F.row(sphere.numFaces() + i) << a, b, sphere.numVertices() + i;
  }
  testing::internal::CaptureStderr();
  int left_out = -1;
  const Mesh coarse = decimateMesh(finned, 1000, &left_out);
  const std::string printed = testing::internal::GetCapturedStderr();
  EXPECT_EQ(printed, "");
  EXPECT_EQ(left_out, kFin);
  expectCleanDecimation(sphere, repairMesh(coarse), 1000, "finned sphere");
  PrepareOptions o;
  o.target_faces = 1000;
  EXPECT_EQ(prepareMesh(finned, o).faces_left_out, kFin);
  EXPECT_EQ(prepareMesh(sphere, o).faces_left_out, 0);
  decimateMesh(sphere, 1000, &left_out);
  EXPECT_EQ(left_out, 0);
}

TEST(MeshPrepare, DecimatesToTheTargetAndStaysClosed) {
  const Mesh s = icosphere(4);  // 5,120 faces
  PrepareOptions o;
  o.target_faces = 1000;
  const PreparedMesh p = prepareMesh(s, o);
  EXPECT_LE(p.mesh.numFaces(), 1000);
  EXPECT_GE(p.mesh.numFaces(), 900);
  EXPECT_EQ(p.faces_before_decimation, 5120);
  // Euler characteristic of a closed genus-0 triangle mesh: V - F/2 = 2.
  EXPECT_EQ(p.mesh.numVertices() - p.mesh.numFaces() / 2, 2);
  EXPECT_THROW(decimateMesh(s, 2), Error);
}

}  // namespace
}  // namespace shape
