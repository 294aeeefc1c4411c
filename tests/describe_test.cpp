// The describe command, in-process and as the real binary.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "describe_command.h"
#include "mesh/primitives.h"
#include "mesh/read_mesh.h"
#include "mesh/write_mesh.h"
#include "test_util.h"

namespace shape {
namespace {

TEST(Describe, JsonReportsMeshSpectrumAndTimes) {
  test::TempDir dir("describe");
  writeMesh(dir.file("t.off"), torus(1.0, 0.4, 24, 12));
  DescribeArgs a;
  a.mesh_path = dir.file("t.off");
  a.eigen.k = 30;
  a.json = true;
  a.out_csv = dir.file("d.csv");
  a.descriptor.sgws.resolution = 4;
  std::ostringstream out, err;
  ASSERT_EQ(runDescribe(a, out, err), 0) << err.str();
  const nlohmann::json j = nlohmann::json::parse(out.str());
  EXPECT_EQ(j["vertices"], 288);
  EXPECT_EQ(j["faces"], 576);
  EXPECT_EQ(j["components"], 1);
  EXPECT_EQ(j["eigenvalues"].size(), 30u);
  EXPECT_LT(j["max_residual"].get<double>(), 1e-6);
  EXPECT_TRUE(j["seconds"].contains("eigensolve"));
  EXPECT_EQ(j["repairs"]["duplicate_vertices"], 0);
  std::ifstream csv(a.out_csv);
  std::string line;
  int rows = 0, cols = 0;
  while (std::getline(csv, line)) {
    ++rows;
    cols = static_cast<int>(std::count(line.begin(), line.end(), ',')) + 1;
  }
  EXPECT_EQ(rows, 288);
  EXPECT_EQ(cols, 14);  // R = 4
}

TEST(Describe, MeshOutIsTheDecimatedUnitAreaMeshTheSpectrumIsOf) {
  test::TempDir dir("describe-mesh-out");
  writeMesh(dir.file("t.off"), torus(3.0, 1.2, 24, 12));  // 576 faces, area far from 1
  DescribeArgs a;
  a.mesh_path = dir.file("t.off");
  a.eigen.k = 12;
  a.json = true;
  a.prepare.target_faces = 300;
  a.mesh_out = dir.file("prepared.obj");
  std::ostringstream out, err;
  ASSERT_EQ(runDescribe(a, out, err), 0) << err.str();
  const nlohmann::json j = nlohmann::json::parse(out.str());
  const Mesh written = readMesh(a.mesh_out);
  EXPECT_EQ(written.numFaces(), j["faces"].get<int>());
  EXPECT_EQ(written.numVertices(), j["vertices"].get<int>());
  EXPECT_LE(written.numFaces(), 300);
  EXPECT_NEAR(surfaceArea(written), 1.0, 1e-9);
  // The spectrum of the written mesh is the one reported.
  a.mesh_path = a.mesh_out;
  a.prepare.target_faces = 0;
  a.mesh_out.clear();
  std::ostringstream again, err2;
  ASSERT_EQ(runDescribe(a, again, err2), 0) << err2.str();
  const nlohmann::json k = nlohmann::json::parse(again.str());
  for (int i = 1; i < 12; ++i)
    EXPECT_NEAR(k["eigenvalues"][i].get<double>(), j["eigenvalues"][i].get<double>(),
                1e-6 * j["eigenvalues"][i].get<double>());
  a.mesh_out = dir.file("no-such-dir/x.obj");
  std::ostringstream out3, err3;
  EXPECT_EQ(runDescribe(a, out3, err3), 1);
  EXPECT_NE(err3.str().find("no-such-dir"), std::string::npos) << err3.str();
}

TEST(Describe, InvalidMeshExitsNonZeroWithTheReason) {
  test::TempDir dir("describe-bad");
  test::writeText(dir.file("bad.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n");
  DescribeArgs a;
  a.mesh_path = dir.file("bad.obj");
  std::ostringstream out, err;
  EXPECT_EQ(runDescribe(a, out, err), 1);
  EXPECT_NE(err.str().find("out of range"), std::string::npos) << err.str();
  EXPECT_NE(err.str().find("invalid_mesh"), std::string::npos) << err.str();
}

TEST(Describe, TheBinaryRunsAndFailsCleanly) {
  test::TempDir dir("describe-bin");
  writeMesh(dir.file("s.obj"), icosphere(2));
  test::writeText(dir.file("empty.off"), "");
  const std::string bin = SHAPE_CLIENT_BINARY;
  const std::string ok =
      bin + " describe " + dir.file("s.obj") + " --k 20 --json > " + dir.file("out.json") + " 2>&1";
  ASSERT_EQ(std::system(ok.c_str()), 0);
  std::ifstream in(dir.file("out.json"));
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["vertices"], 162);
  const std::string bad = bin + " describe " + dir.file("empty.off") + " 2> " + dir.file("err.txt");
  EXPECT_NE(std::system(bad.c_str()), 0);
  std::ifstream e(dir.file("err.txt"));
  std::stringstream es;
  es << e.rdbuf();
  EXPECT_NE(es.str().find("empty"), std::string::npos) << es.str();
  const std::string unknown =
      bin + " describe " + dir.file("s.obj") + " --descriptor nope > /dev/null 2>&1";
  EXPECT_NE(std::system(unknown.c_str()), 0);
}

}  // namespace
}  // namespace shape
