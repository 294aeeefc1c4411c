// The mesh reader on hostile and unusual bytes: overflowing and lying counts, NUL bytes,
// mtllib, huge polygons, extreme coordinates, every PLY scalar type and byte order, limits,
// mismatched formats, and the polygon rules (repeated corners, complex edges).
#include "mesh/read_mesh.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <new>
#include <string>
#include <vector>

#include "test_util.h"
#include "util/error.h"

// The largest single operator-new request while `g_track` is on: lets a test check that a
// header's counts never size an allocation beyond what the input holds.
namespace {
std::atomic<bool> g_track{false};
std::atomic<size_t> g_largest{0};
}  // namespace

void* operator new(size_t n) {
  if (g_track.load(std::memory_order_relaxed)) {
    size_t seen = g_largest.load(std::memory_order_relaxed);
    while (n > seen && !g_largest.compare_exchange_weak(seen, n)) {
    }
  }
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
// g++ 12 takes operator new for the library's and warns that free() does not match it.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, size_t) noexcept { std::free(p); }
#pragma GCC diagnostic pop

namespace shape {
namespace {

const std::string kTriangleOff = "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";

Mesh read(const std::string& bytes, const std::string& format, ReadReport* report = nullptr,
          const ReadLimits& limits = {}) {
  return readMeshFromBytes(bytes, format, report, limits);
}

// The code of the Error that reading throws (failing the test when it throws nothing);
// `message` receives its text.
ErrorCode errorOf(const std::string& bytes, const std::string& format,
                  std::string* message = nullptr, const ReadLimits& limits = {}) {
  try {
    read(bytes, format, nullptr, limits);
  } catch (const Error& e) {
    if (message) *message = e.what();
    return e.code();
  }
  ADD_FAILURE() << "accepted: " << bytes.substr(0, 80);
  return ErrorCode::kInternal;
}

void expectError(const std::string& bytes, const std::string& format, ErrorCode code,
                 const std::string& needle = "") {
  std::string message;
  EXPECT_EQ(errorOf(bytes, format, &message), code) << message;
  EXPECT_NE(message.find(needle), std::string::npos)
      << "message '" << message << "' does not mention '" << needle << "'";
}

// The faces as rows, or an empty matrix of the wrong width when the counts differ (so that
// comparing never indexes past either matrix).
Eigen::MatrixXi rowsOf(const RowMatrixX3i& F) { return F; }
Eigen::MatrixXi facesOf(std::initializer_list<std::array<int, 3>> rows) {
  Eigen::MatrixXi F(static_cast<Eigen::Index>(rows.size()), 3);
  Eigen::Index r = 0;
  for (const auto& row : rows) F.row(r++) << row[0], row[1], row[2];
  return F;
}
#define EXPECT_FACES(F, ...)                                            \
  do {                                                                  \
    const Eigen::MatrixXi got = rowsOf(F), want = facesOf(__VA_ARGS__); \
    ASSERT_EQ(got.rows(), want.rows()) << got;                          \
    EXPECT_EQ(got, want);                                               \
  } while (0)

// ------------------------------------------------------------------------- counts and sizes

TEST(ReadMeshHostile, OffCountsThatOverflowAreRejected) {
  // The 48-byte OFF that crashed the old reader: both counts near 2^63. Counts the bytes
  // cannot hold make a malformed file, whatever the limits.
  std::string crash = "OFF\n9223372036854775807 9223372036854775807 0\n";
  crash.resize(48, ' ');
  expectError(crash, "off", ErrorCode::kInvalidMesh, "truncated");
  expectError(crash, "", ErrorCode::kInvalidMesh, "9223372036854775807");
  ReadLimits huge;
  huge.max_vertices = huge.max_faces = std::numeric_limits<int64_t>::max();
  EXPECT_EQ(errorOf(crash, "off", nullptr, huge), ErrorCode::kInvalidMesh);
  for (const char* counts : {"9223372036854775808 1 0", "18446744073709551615 1 0",
                             "18446744073709551616 18446744073709551616 0",
                             "99999999999999999999999999999 3 0", "3 9223372036854775807 0"})
    EXPECT_EQ(errorOf(std::string("OFF\n") + counts + "\n0 0 0\n", "off"), ErrorCode::kInvalidMesh)
        << counts;
  // Counts the bytes could hold but above the limits are a size refusal, from the header.
  ReadLimits small;
  small.max_vertices = 10;
  std::string big = "OFF\n100 1 0\n";
  big.append(2000, ' ');
  std::string message;
  EXPECT_EQ(errorOf(big, "off", &message, small), ErrorCode::kResourceExhausted);
  EXPECT_NE(message.find("--max-vertices"), std::string::npos) << message;
  for (const char* counts :
       {"-1 1 0", "3 -1 0", "-9223372036854775808 1 0", "-18446744073709551616 1"})
    expectError(std::string("OFF\n") + counts + "\n0 0 0\n", "off", ErrorCode::kInvalidMesh,
                "negative");
}

TEST(ReadMeshHostile, LyingCountsAreTruncationErrors) {
  expectError("OFF\n1000 1000 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", "off", ErrorCode::kInvalidMesh,
              "truncated");
  // Within the byte bound, but the lines run out.
  expectError("OFF\n4 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2 # a long comment to pad the size\n", "off",
              ErrorCode::kInvalidMesh, "truncated");
  expectError(
      "ply\nformat ascii 1.0\nelement vertex 1000\nproperty float x\nproperty float y\n"
      "property float z\nend_header\n0 0 0\n1 0 0\n",
      "ply", ErrorCode::kInvalidMesh, "truncated");
  expectError(
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0 1 0 0 0 1 0 3 0 1 2 3 0 1\n",
      "ply", ErrorCode::kInvalidMesh, "truncated");
  std::string ply =
      "ply\nformat binary_little_endian 1.0\nelement vertex 100\nproperty float x\n"
      "property float y\nproperty float z\nend_header\n";
  ply.append(12 * 3, '\0');
  expectError(ply, "ply", ErrorCode::kInvalidMesh, "truncated");
  std::string stl(80, '\0');
  const uint32_t count = 1000;
  stl.append(reinterpret_cast<const char*>(&count), 4);
  stl.append(50 * 3, '\0');
  expectError(stl, "stl", ErrorCode::kInvalidMesh, "truncated");
  expectError(std::string(40, '\0'), "stl", ErrorCode::kInvalidMesh, "truncated");
}

TEST(ReadMeshHostile, PlyCountsThatOverflowAreRejected) {
  const std::string tail =
      "\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n";
  for (const char* count : {"9223372036854775807", "9223372036854775808", "18446744073709551615",
                            "18446744073709551616", "1000000000"})
    EXPECT_EQ(errorOf(std::string("ply\nformat ascii 1.0\nelement vertex ") + count + tail, "ply"),
              ErrorCode::kInvalidMesh)
        << count;
  ReadLimits small;
  small.max_vertices = 2;
  EXPECT_EQ(
      errorOf(std::string("ply\nformat ascii 1.0\nelement vertex 3") + tail + "1 0 0\n0 1 0\n",
              "ply", nullptr, small),
      ErrorCode::kResourceExhausted);
  expectError("ply\nformat ascii 1.0\nelement vertex -1" + tail, "ply", ErrorCode::kInvalidMesh,
              "negative");
  // An element that is skipped still has its count checked against the bytes.
  expectError(
      "ply\nformat binary_little_endian 1.0\nelement junk 9223372036854775807\nproperty uchar a\n"
      "element vertex 0\nproperty float x\nproperty float y\nproperty float z\nend_header\n",
      "ply", ErrorCode::kInvalidMesh, "truncated");
  // An element without properties costs nothing, whatever its count.
  EXPECT_EQ(read("ply\nformat ascii 1.0\nelement nothing 9223372036854775807\n"
                 "element vertex 1" +
                     tail,
                 "ply")
                .numVertices(),
            1);
}

std::string binaryPlyHeader(const std::string& face_list) {
  return "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
         "property float y\nproperty float z\nelement face 1\nproperty list " +
         face_list + " vertex_indices\nend_header\n" + std::string(36, '\0');
}

TEST(ReadMeshHostile, PlyListCountOf2To32Minus1IsATruncationError) {
  std::string ply = binaryPlyHeader("uint int");
  const uint32_t n = 0xFFFFFFFFu;
  ply.append(reinterpret_cast<const char*>(&n), 4);
  ply.append(12, '\0');
  expectError(ply, "ply", ErrorCode::kInvalidMesh, "list announces 4294967295 items");
  // The same in a list that is skipped (an element other than face).
  std::string other =
      "ply\nformat binary_little_endian 1.0\nelement vertex 0\nproperty float x\n"
      "property float y\nproperty float z\nelement edge 1\nproperty list uint uchar ends\n"
      "end_header\n";
  other.append(reinterpret_cast<const char*>(&n), 4);
  expectError(other, "ply", ErrorCode::kInvalidMesh, "4294967295");
  expectError(
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uint int vertex_indices\nend_header\n"
      "0 0 0\n1 0 0\n0 1 0\n4294967295 0 1 2\n",
      "ply", ErrorCode::kInvalidMesh, "4294967295");
  expectError(
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list int int vertex_indices\nend_header\n"
      "0 0 0\n1 0 0\n0 1 0\n-3 0 1 2\n",
      "ply", ErrorCode::kInvalidMesh, "negative");
}

TEST(ReadMeshHostile, StlAndObjCountsThatOverflowAreRejected) {
  std::string stl(80, '\0');
  const uint32_t count = 0xFFFFFFFFu;
  stl.append(reinterpret_cast<const char*>(&count), 4);
  stl.append(50, '\0');
  expectError(stl, "stl", ErrorCode::kInvalidMesh, "4294967295");
  const std::string tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
  for (const char* face :
       {"f 1 2 99999999999999999999999", "f 1 2 9223372036854775807", "f -9223372036854775808 1 2",
        "f 1 2 -18446744073709551617", "f 1 2 -4", "f 1 2 4294967297"})
    expectError(tri + face + "\n", "obj", ErrorCode::kInvalidMesh, "out of range");
}

TEST(ReadMeshHostile, HostileHeadersAllocateInProportionToTheInput) {
  std::string stl(80, '\0');
  const uint32_t count = 100000;
  stl.append(reinterpret_cast<const char*>(&count), 4);
  const std::vector<std::pair<std::string, std::string>> inputs = {
      {"OFF\n100000000 100000000 0\n0 0 0\n", "off"},
      {"OFF\n9000000 0 0\n" + std::string(1000, '\n'), "off"},
      {"ply\nformat binary_little_endian 1.0\nelement vertex 90000000\nproperty uchar x\n"
       "property uchar y\nproperty uchar z\nend_header\n" +
           std::string(64, '\0'),
       "ply"},
      {binaryPlyHeader("uint int") + std::string("\xff\xff\xff\x0f", 4), "ply"},
      {stl, "stl"},
  };
  for (const auto& [bytes, format] : inputs) {
    g_largest = 0;
    g_track = true;
    std::string message;
    errorOf(bytes, format, &message);
    g_track = false;
    EXPECT_LT(g_largest.load(), 64 * bytes.size() + 4096) << message;
  }
}

// --------------------------------------------------------------------------------- content

TEST(ReadMeshHostile, NulBytesInTextFormatsAreErrors) {
  const std::string nul(1, '\0');
  for (const auto& [bytes, format] : std::vector<std::pair<std::string, std::string>>{
           {"OFF\n3 1 0\n0 0 0\n1 0" + nul + " 0\n0 1 0\n3 0 1 2\n", "off"},
           {"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2" + nul + "\n", "off"},
           {"v 0 0 0\nv 1 0" + nul + "\nv 0 1 0\nf 1 2 3\n", "obj"},
           {"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3" + nul + "\n", "obj"},
           {"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
            "property float z\nend_header\n0 0 0\n1 0" +
                nul + "\n0 1 0\n",
            "ply"},
           {"solid x\nfacet normal 0 0 0\nouter loop\nvertex 0 0 0\nvertex 1 0" + nul +
                "\nvertex 0 1 0\nendloop\nendfacet\nendsolid x\n",
            "stl"},
       }) {
    SCOPED_TRACE(format);
    std::string message;
    EXPECT_EQ(errorOf(bytes, format, &message), ErrorCode::kInvalidMesh) << message;
    EXPECT_EQ(message.find(nul), std::string::npos);
  }
}

TEST(ReadMeshHostile, ObjMaterialLibrariesAreNeverOpened) {
  const std::string body = "v 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl skin\nf 1 2 3\n";
  for (const char* lib : {"mtllib /dev/zero\n", "mtllib /etc/passwd\n",
                          "mtllib ../../../../etc/shadow missing.mtl\n"}) {
    SCOPED_TRACE(lib);
    ReadReport report;
    const Mesh m = read(lib + body, "obj", &report);
    EXPECT_EQ(m.numVertices(), 3);
    EXPECT_FACES(m.F, {{0, 1, 2}});
    EXPECT_EQ(report.format, "obj");
    EXPECT_EQ(read(lib + body, "").numFaces(), 1);  // detected as OBJ
    // A broken mesh's error says what is wrong with the mesh, nothing about the path.
    std::string message;
    EXPECT_EQ(errorOf(lib + body + "f 1 2 9\n", "obj", &message), ErrorCode::kInvalidMesh);
    EXPECT_EQ(message.find("/etc"), std::string::npos) << message;
    EXPECT_EQ(message.find("/dev"), std::string::npos) << message;
  }
}

TEST(ReadMeshHostile, AMillionCornerPolygonIsFanTriangulated) {
  const int n = 1000000;
  std::string obj, face = "f";
  obj.reserve(30 * static_cast<size_t>(n));
  face.reserve(9 * static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    const double a = 2 * std::acos(-1.0) * i / n;
    obj += "v " + std::to_string(std::cos(a)) + " " + std::to_string(std::sin(a)) + " 0\n";
    face += " " + std::to_string(i + 1);
  }
  ReadReport report;
  const Mesh m = read(obj + face + "\n", "obj", &report);
  EXPECT_EQ(m.numVertices(), n);
  ASSERT_EQ(m.numFaces(), n - 2);
  EXPECT_EQ(report.polygons_triangulated, 1);
  EXPECT_EQ(m.F.row(n - 3), Eigen::RowVector3i(0, n - 2, n - 1));
}

TEST(ReadMeshHostile, ExtremeCoordinates) {
  const Mesh m = read(
      "OFF\n3 1 0\n1e308 -1e308 0\n4.9406564584124654e-324 1e-310 0\n"
      "2.2250738585072014e-308 0 1e-400\n3 0 1 2\n",
      "off");
  EXPECT_EQ(m.V(0, 0), 1e308);
  EXPECT_EQ(m.V(0, 1), -1e308);
  EXPECT_EQ(m.V(1, 0), std::numeric_limits<double>::denorm_min());
  EXPECT_EQ(m.V(1, 1), 1e-310);
  EXPECT_EQ(m.V(2, 0), std::numeric_limits<double>::min());
  EXPECT_EQ(m.V(2, 2), 0.0);
  for (const char* bad : {"1e999", "-1e999", "inf", "nan", "-nan", "infinity"})
    expectError(std::string("OFF\n3 1 0\n0 0 0\n1 ") + bad + " 0\n0 1 0\n3 0 1 2\n", "off",
                ErrorCode::kInvalidMesh, "non-finite");
  expectError("v 0 0 0\nv 1e999 0 0\nv 0 1 0\nf 1 2 3\n", "obj", ErrorCode::kInvalidMesh,
              "non-finite");
  // A float property beyond the float range is inf.
  expectError(
      "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
      "property float z\nend_header\n1e300 0 0\n",
      "ply", ErrorCode::kInvalidMesh, "non-finite");
}

// ------------------------------------------------------------------------------------ PLY

struct PlyTypeCase {
  const char* name;
  int size;
  bool integer;
  bool is_signed;
};

const PlyTypeCase kPlyTypes[] = {
    {"char", 1, true, true},    {"uchar", 1, true, false},  {"short", 2, true, true},
    {"ushort", 2, true, false}, {"int", 4, true, true},     {"uint", 4, true, false},
    {"float", 4, false, true},  {"double", 8, false, true}, {"int8", 1, true, true},
    {"uint8", 1, true, false},  {"int16", 2, true, true},   {"uint16", 2, true, false},
    {"int32", 4, true, true},   {"uint32", 4, true, false}, {"float32", 4, false, true},
    {"float64", 8, false, true}};

// `value` stored as `type` in the given byte order.
std::string encode(const PlyTypeCase& type, double value, bool big_endian) {
  unsigned char b[8] = {0};
  if (type.integer) {
    const int64_t v = static_cast<int64_t>(value);
    for (int i = 0; i < type.size; ++i) b[i] = static_cast<unsigned char>(v >> (8 * i));
  } else if (type.size == 4) {
    const float f = static_cast<float>(value);
    std::memcpy(b, &f, 4);
  } else {
    std::memcpy(b, &value, 8);
  }
  std::string s(reinterpret_cast<char*>(b), static_cast<size_t>(type.size));
  if (big_endian) std::reverse(s.begin(), s.end());
  return s;
}

// A unit right triangle and a second one sharing its hypotenuse, in PLY with coordinates of
// `coord` type and face lists of `list` type, surrounded by properties and elements to skip.
std::string typedPly(const std::string& format, const PlyTypeCase& coord, const PlyTypeCase& list) {
  const double V[4][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}};
  const int F[2][3] = {{0, 1, 2}, {2, 1, 3}};
  std::string s = "ply\nformat " + format +
                  " 1.0\ncomment every type\nobj_info test\nelement material 1\n"
                  "property list uchar float weights\nproperty int id\n"
                  "element vertex 4\nproperty uchar red\nproperty " +
                  coord.name + " z\n" + "property " + coord.name +
                  " x\nproperty list ushort short junk\n" + "property " + coord.name +
                  " y\nproperty double nx\n" +
                  "element face 2\nproperty uchar flags\nproperty list " + list.name + " " +
                  list.name + " vertex_indices\nproperty float quality\n" +
                  "element edge 1\nproperty int a\nproperty int b\nend_header\n";
  const bool ascii = format == "ascii";
  const bool be = format == "binary_big_endian";
  const PlyTypeCase uchar{"uchar", 1, true, false}, ushort{"ushort", 2, true, false},
      shrt{"short", 2, true, true}, flt{"float", 4, false, true}, dbl{"double", 8, false, true},
      i32{"int", 4, true, true};
  const auto put = [&](const PlyTypeCase& t, double v) {
    if (!ascii)
      s += encode(t, v, be);
    else
      s += (t.integer ? std::to_string(static_cast<int64_t>(v)) : std::to_string(v)) + " ";
  };
  put(uchar, 2);  // material: weights list of 2, id
  put(flt, 0.5);
  put(flt, 0.25);
  put(i32, 7);
  if (ascii) s += "\n";
  for (const auto& p : V) {
    put(uchar, 200);
    put(coord, p[2]);
    put(coord, p[0]);
    put(ushort, 1);
    put(shrt, -5);
    put(coord, p[1]);
    put(dbl, 0.125);
    if (ascii) s += "\n";
  }
  for (const auto& f : F) {
    put(uchar, 1);
    put(list, 3);
    for (int c : f) put(list, c);
    put(flt, 0.75);
    if (ascii) s += "\n";
  }
  put(i32, 0);
  put(i32, 1);
  return s;
}

TEST(ReadMeshPly, EveryScalarTypeInEveryEncoding) {
  const PlyTypeCase int_list{"int", 4, true, true};
  for (const char* format : {"ascii", "binary_little_endian", "binary_big_endian"})
    for (const PlyTypeCase& type : kPlyTypes) {
      SCOPED_TRACE(std::string(format) + " " + type.name);
      const Mesh m = read(typedPly(format, type, type.integer ? type : int_list), "ply");
      ASSERT_EQ(m.numVertices(), 4);
      EXPECT_EQ(m.V.row(3), Eigen::RowVector3d(1, 1, 0));
      EXPECT_EQ(m.V.row(2), Eigen::RowVector3d(0, 1, 0));
      EXPECT_FACES(m.F, {{0, 1, 2}, {2, 1, 3}});
      EXPECT_EQ(read(typedPly(format, type, int_list), "").numFaces(), 2);  // detected
    }
}

TEST(ReadMeshPly, FloatAndDoubleKeepTheirPrecision) {
  const std::string head = "ply\nformat ascii 1.0\nelement vertex 1\nproperty ";
  const std::string rest = " x\nproperty double y\nproperty double z\nend_header\n0.1 0.1 1e308\n";
  const Mesh f = read(head + "float" + rest, "ply");
  EXPECT_EQ(f.V(0, 0), static_cast<double>(0.1f));
  EXPECT_EQ(f.V(0, 1), 0.1);
  EXPECT_EQ(f.V(0, 2), 1e308);
}

TEST(ReadMeshPly, MalformedHeadersNameTheProblem) {
  expectError("ply\nformat ascii 2.0\nend_header\n", "ply", ErrorCode::kInvalidMesh, "1.0");
  expectError("ply\nformat ascii 1.0\nelement vertex 1\nproperty int128 x\nend_header\n", "ply",
              ErrorCode::kInvalidMesh, "int128");
  expectError("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n", "ply",
              ErrorCode::kInvalidMesh, "end_header");
  expectError(
      "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
      "end_header\n0 0\n",
      "ply", ErrorCode::kInvalidMesh, "x, y and z");
  expectError(
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar float vertex_indices\n"
      "end_header\n",
      "ply", ErrorCode::kInvalidMesh, "integer");
  expectError(
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
      "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n",
      "ply", ErrorCode::kInvalidMesh, "out of range");
}

// ------------------------------------------------------------------------------- OFF, OBJ

TEST(ReadMeshOff, VariantsCommentsAndColoursAreRead) {
  for (const std::string& off :
       {std::string("COFF\n3 1 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n0 1 0 0 0 255 255\n"
                    "3 0 1 2 10 20 30\n"),
        std::string("NOFF\n3 1 0\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n3 0 1 2\n"),
        std::string("CNOFF 3 1 0\n0 0 0 0 0 1 1 1 1 1\n1 0 0 0 0 1 1 1 1 1\n"
                    "0 1 0 0 0 1 1 1 1 1\n3 0 1 2 0.5 0.5 0.5 1\n"),
        std::string("STOFF\n3 1\n0 0 0 0 0\n1 0 0 1 0\n0 1 0 0 1\n3 0 1 2\n"),
        std::string("# made by hand\n\noff # lower case\n# the counts:\n3 1 0\n"
                    "0 0 0 # first\n\n1 0 0\n0 1 0\r\n3 0 1 2 # face\n"),
        std::string("OFF 3 1 0\n0 0 0\n1 0 0\n0 1 0\n3\t0\t1\t2\n")}) {
    SCOPED_TRACE(off);
    ReadReport report;
    const Mesh m = read(off, "off", &report);
    ASSERT_EQ(m.numVertices(), 3);
    EXPECT_EQ(m.V.row(1), Eigen::RowVector3d(1, 0, 0));
    EXPECT_FACES(m.F, {{0, 1, 2}});
    EXPECT_EQ(report.format, "off");
    EXPECT_FACES(read(off, "").F, {{0, 1, 2}});  // detected
  }
  expectError("OFF BINARY\n" + std::string(12, '\0'), "off", ErrorCode::kInvalidMesh,
              "not supported");
  expectError("4OFF\n3 1 0\n0 0 0 1\n1 0 0 1\n0 1 0 1\n3 0 1 2\n", "off", ErrorCode::kInvalidMesh,
              "not supported");
  expectError("OFF\n3 1 0\n0 0 0\n1 0 0\n0.5 1.5\n3 0 1 2\n", "off", ErrorCode::kInvalidMesh,
              "fewer than 3 coordinates");
  expectError("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n2 0 1 # 2 corners\n", "off",
              ErrorCode::kInvalidMesh, "fewer than 3 corners");
}

TEST(ReadMeshObj, CornerFormsAndRelativeIndices) {
  const std::string obj =
      "# corners of every form\no thing\ng group\ns off\nv 0 0 0\nv 1 0 0 1\nv 1 1 0 0.5 0.5 "
      "0.5\nv 0 1 0\nvt 0 0\nvt 1 0\nvn 0 0 1\nf 1/1 2/2 3/1\nf 1//1 3//1 4//1\n"
      "v 2 0 0\nf -4/-1/-1 -1/2/1 -3\nl 1 2\np 3\ncurv 0 1 1 2\n";
  ReadReport report;
  const Mesh m = read(obj, "obj", &report);
  ASSERT_EQ(m.numVertices(), 5);
  EXPECT_EQ(m.V.row(1), Eigen::RowVector3d(1, 0, 0));
  EXPECT_FACES(m.F, {{0, 1, 2}, {0, 2, 3}, {1, 4, 2}});
  EXPECT_EQ(report.polygons_triangulated, 0);
  expectError("v 0 0 0\nv 1 0\n", "obj", ErrorCode::kInvalidMesh, "3 coordinates");
  expectError("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n", "obj", ErrorCode::kInvalidMesh,
              "vertex index");
  // A face may not use a vertex defined after it.
  expectError("v 0 0 0\nv 1 0 0\nf 1 2 3\nv 0 1 0\n", "obj", ErrorCode::kInvalidMesh,
              "out of range");
}

TEST(ReadMeshPolygons, RepeatedCornersFollowTheOldReader) {
  ReadReport report;
  // OBJ drops the repeated corners (OpenMesh did), OFF drops the whole face.
  const Mesh obj =
      read("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 2 3\nf 1 3 4 3\nf 1 1 2\n", "obj", &report);
  EXPECT_FACES(obj.F, {{0, 1, 2}, {0, 2, 3}});
  EXPECT_EQ(report.degenerate_faces_dropped, 1);
  const Mesh off =
      read("OFF\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 1 2\n3 0 2 3\n", "off", &report);
  EXPECT_FACES(off.F, {{0, 2, 3}});
  EXPECT_EQ(report.degenerate_faces_dropped, 1);
}

TEST(ReadMeshPolygons, TrianglesOnAnUsedDirectedEdgeAreKept) {
  // Faces 0 and 1 share the edge 0->1 in the same direction (inconsistent orientation), face
  // 3 uses it a third time (a non-manifold edge): all are kept, as the old reader did in
  // effect, so no hole is cut; the Laplacian needs neither orientation nor manifold edges.
  ReadReport report;
  const Mesh m =
      read("OFF\n5 4 0\n0 0 0\n1 0 0\n0 1 0\n0 -1 0\n0 0 1\n3 0 1 2\n3 0 1 3\n3 1 0 3\n3 4 0 1\n",
           "off", &report);
  EXPECT_FACES(m.F, {{0, 1, 2}, {0, 1, 3}, {1, 0, 3}, {4, 0, 1}});
  EXPECT_EQ(report.degenerate_faces_dropped, 0);
}

// ------------------------------------------------------------------------------------ STL

std::string binaryStl(const std::string& header, const std::vector<std::array<float, 9>>& tris) {
  std::string s = header;
  s.resize(80, ' ');
  const uint32_t n = static_cast<uint32_t>(tris.size());
  s.append(reinterpret_cast<const char*>(&n), 4);
  for (const auto& t : tris) {
    s.append(12, '\0');
    s.append(reinterpret_cast<const char*>(t.data()), 36);
    s.append(2, '\0');
  }
  return s;
}

TEST(ReadMeshStl, BinaryWithASolidHeaderIsReadAsBinary) {
  const std::string stl = binaryStl("solid made by a CAD program",
                                    {{0, 0, 0, 1, 0, 0, 0, 1, 0}, {1, 0, 0, 1, 1, 0, 0, 1, 0}});
  EXPECT_EQ(detectFormat(stl), "stl");
  for (const char* format : {"stl", ""}) {
    ReadReport report;
    const Mesh m = read(stl, format, &report);
    ASSERT_EQ(m.numVertices(), 4);  // corners welded, in first-seen order
    EXPECT_EQ(m.V.row(3), Eigen::RowVector3d(1, 1, 0));
    EXPECT_FACES(m.F, {{0, 1, 2}, {1, 3, 2}});
    EXPECT_EQ(report.format, "stl");
  }
}

TEST(ReadMeshStl, AsciiWeldsCornersInFirstSeenOrder) {
  const std::string stl =
      "solid part\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 0\n"
      "   vertex 0 1 0\n  endloop\n endfacet\n FACET NORMAL 0 0 1\n  OUTER LOOP\n"
      "   VERTEX 1 0 0\n   VERTEX 1 1 0\n   VERTEX -0 1 0\n  ENDLOOP\n ENDFACET\nendsolid part\n";
  const Mesh m = read(stl, "");
  EXPECT_EQ(m.numVertices(), 4);
  EXPECT_FACES(m.F, {{0, 1, 2}, {1, 3, 2}});
  expectError("solid x\nfacet normal 0 0 0\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nendloop\n",
              "stl", ErrorCode::kInvalidMesh, "2 vertices");
}

// ------------------------------------------------------------------------ limits, formats

TEST(ReadMeshLimits, AHeaderOverTheVertexLimitIsRefusedFromTheHeaderAlone) {
  // 1,000 announced vertices in bytes that could hold them (the body is blank: a parse would
  // fail, so the refusal comes from the header alone).
  ReadLimits small;
  small.max_vertices = 999;
  std::string off = "OFF\n1000 1 0\n";
  off.resize(8000, '\n');
  std::string message;
  EXPECT_EQ(errorOf(off, "off", &message, small), ErrorCode::kResourceExhausted);
  EXPECT_NE(message.find("1000"), std::string::npos) << message;
  EXPECT_NE(message.find("999"), std::string::npos) << message;  // the limit
  EXPECT_NE(message.find("--max-vertices"), std::string::npos) << message;
  // A count the bytes cannot hold is a malformed file instead, whatever the limit.
  off = "OFF\n1000000000 1 0\n0 0 0\n";
  off.resize(100, '\n');
  EXPECT_EQ(errorOf(off, "off", &message), ErrorCode::kInvalidMesh);
  EXPECT_NE(message.find("truncated"), std::string::npos) << message;
  small.max_vertices = 2;
  EXPECT_EQ(errorOf(kTriangleOff, "off", &message, small), ErrorCode::kResourceExhausted);
  EXPECT_EQ(errorOf("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "obj", &message, small),
            ErrorCode::kResourceExhausted);
  EXPECT_NE(message.find("--max-vertices"), std::string::npos) << message;
  small = {};
  small.max_faces = 1;
  EXPECT_EQ(errorOf("OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n", "off", &message, small),
            ErrorCode::kResourceExhausted);
  EXPECT_EQ(errorOf(binaryStl("", {{0, 0, 0, 1, 0, 0, 0, 1, 0}, {0, 0, 0, 1, 0, 0, 0, 1, 0}}),
                    "stl", &message, small),
            ErrorCode::kResourceExhausted);
  EXPECT_EQ(read(kTriangleOff, "off", nullptr, small).numFaces(), 1);
}

TEST(ReadMeshFormats, ADeclaredFormatThatDoesNotMatchIsAClearError) {
  const std::string ply =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  const std::string obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
  const std::string stl =
      "solid x\nfacet normal 0 0 0\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
      "vertex 0 1 0\nendloop\nendfacet\nendsolid x\n";
  expectError(ply, "off", ErrorCode::kInvalidMesh, "looks like ply");
  expectError(ply, "obj", ErrorCode::kInvalidMesh, "looks like ply");
  expectError(kTriangleOff, "ply", ErrorCode::kInvalidMesh, "looks like off");
  expectError(kTriangleOff, "stl", ErrorCode::kInvalidMesh, "looks like off");
  expectError(stl, "obj", ErrorCode::kInvalidMesh, "looks like stl");
  expectError(obj, "off", ErrorCode::kInvalidMesh, "looks like obj");
  expectError(obj, "ply", ErrorCode::kInvalidMesh, "looks like obj");
  expectError(obj, "stl", ErrorCode::kInvalidMesh, "looks like obj");
  expectError(obj, "xyz", ErrorCode::kInvalidMesh, "unknown mesh format");
  for (const auto& [bytes, format] : std::vector<std::pair<std::string, std::string>>{
           {ply, "ply"}, {obj, "obj"}, {stl, "stl"}, {kTriangleOff, "off"}}) {
    EXPECT_EQ(detectFormat(bytes), format);
    EXPECT_FACES(read(bytes, "").F, {{0, 1, 2}});
    EXPECT_FACES(read(bytes, format).F, {{0, 1, 2}});
  }
  EXPECT_EQ(detectFormat("# exported\n# by hand\nOFF\n3 1 0\n"), "off");
  EXPECT_EQ(detectFormat(std::string("\x7f\x45LF\0\0", 6)), "");
}

}  // namespace
}  // namespace shape
