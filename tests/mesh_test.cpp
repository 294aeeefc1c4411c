// Mesh input: formats, the broken-mesh folder, repairs, normalisation and decimation.
#include <gtest/gtest.h>

#include <cmath>

#include "mesh/decimate_mesh.h"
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
