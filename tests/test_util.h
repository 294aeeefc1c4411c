// Helpers shared by the test files: temporary folders, the shared data path, rigid motions,
// and writers for formats the product does not write (binary STL and PLY).
#pragma once

#include <Eigen/Geometry>
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "mesh/mesh.h"
#include "mesh/primitives.h"
#include "mesh/write_mesh.h"
#include "util/cancel.h"
#include "util/error.h"

namespace shape::test {

// ../shared next to the repository, or "" when absent.
inline std::filesystem::path sharedDir() {
  const std::filesystem::path p = std::filesystem::path(SHAPE_SOURCE_DIR) / ".." / "shared";
  return std::filesystem::exists(p) ? std::filesystem::canonical(p) : std::filesystem::path();
}

inline std::filesystem::path shrecDir() {
  const auto s = sharedDir();
  if (s.empty()) return {};
  const auto d = s / "data" / "shrec11-simplified";
  return std::filesystem::exists(d / "meshes") ? d : std::filesystem::path();
}

// A packed data set of ../shared/data unpacked by its own `unpack` script (once, into its
// cache folder), or "" when the data or the script is absent.
inline std::filesystem::path unpackedDataset(const std::string& name) {
  const auto s = sharedDir();
  if (s.empty() || !std::filesystem::exists(s / "data" / "unpack")) return {};
  const std::string command = "'" + (s / "data" / "unpack").string() + "' " + name + " 2>/dev/null";
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) return {};
  std::string out;
  char buffer[4096];
  while (size_t n = fread(buffer, 1, sizeof buffer, pipe)) out.append(buffer, n);
  if (pclose(pipe) != 0) return {};
  while (!out.empty() && (out.back() == '\n' || out.back() == '\r')) out.pop_back();
  return std::filesystem::exists(out) ? std::filesystem::path(out) : std::filesystem::path();
}

// A fresh folder under the system temp dir, removed when the object dies.
class TempDir {
 public:
  explicit TempDir(const std::string& tag) {
    std::random_device rd;
    path_ =
        std::filesystem::temp_directory_path() / ("shape-test-" + tag + "-" + std::to_string(rd()));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::string file(const std::string& name) const { return (path_ / name).string(); }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

inline void writeText(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

// A random rotation (seeded), for invariance tests.
inline Eigen::Matrix3d randomRotation(unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n;
  Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
  return q.normalized().toRotationMatrix();
}

// Applies x -> s R x + t to every vertex.
inline Mesh rigidScaled(const Mesh& m, const Eigen::Matrix3d& R, double s,
                        const Eigen::RowVector3d& t) {
  Mesh out = m;
  out.V = (s * (m.V * R.transpose())).rowwise() + t;
  return out;
}

// The mesh with its vertices reordered: new vertex i is old vertex perm[i].
inline Mesh permuted(const Mesh& m, const std::vector<int>& perm) {
  Mesh out = m;
  std::vector<int> inv(perm.size());
  for (size_t i = 0; i < perm.size(); ++i) inv[perm[i]] = static_cast<int>(i);
  for (size_t i = 0; i < perm.size(); ++i)
    out.V.row(static_cast<Eigen::Index>(i)) = m.V.row(perm[i]);
  for (int f = 0; f < m.numFaces(); ++f)
    for (int c = 0; c < 3; ++c) out.F(f, c) = inv[m.F(f, c)];
  return out;
}

inline std::vector<int> randomPermutation(int n, unsigned seed) {
  std::vector<int> p(n);
  for (int i = 0; i < n; ++i) p[i] = i;
  std::shuffle(p.begin(), p.end(), std::mt19937(seed));
  return p;
}

inline void writeBinaryStl(const std::string& path, const Mesh& m) {
  std::ofstream o(path, std::ios::binary);
  char header[80] = {0};
  o.write(header, 80);
  const uint32_t n = static_cast<uint32_t>(m.numFaces());
  o.write(reinterpret_cast<const char*>(&n), 4);
  for (int f = 0; f < m.numFaces(); ++f) {
    float buf[12] = {0};
    for (int c = 0; c < 3; ++c)
      for (int d = 0; d < 3; ++d) buf[3 + 3 * c + d] = static_cast<float>(m.V(m.F(f, c), d));
    o.write(reinterpret_cast<const char*>(buf), 48);
    const uint16_t attr = 0;
    o.write(reinterpret_cast<const char*>(&attr), 2);
  }
}

inline void writeBinaryPly(const std::string& path, const Mesh& m) {
  std::ofstream o(path, std::ios::binary);
  o << "ply\nformat binary_little_endian 1.0\nelement vertex " << m.numVertices()
    << "\nproperty float x\nproperty float y\nproperty float z\nelement face " << m.numFaces()
    << "\nproperty list uchar int vertex_indices\nend_header\n";
  for (int v = 0; v < m.numVertices(); ++v)
    for (int d = 0; d < 3; ++d) {
      const float x = static_cast<float>(m.V(v, d));
      o.write(reinterpret_cast<const char*>(&x), 4);
    }
  for (int f = 0; f < m.numFaces(); ++f) {
    const unsigned char three = 3;
    o.write(reinterpret_cast<const char*>(&three), 1);
    for (int c = 0; c < 3; ++c) {
      const int32_t i = m.F(f, c);
      o.write(reinterpret_cast<const char*>(&i), 4);
    }
  }
}

// Three classes of capsules (different proportions), four poses each (bent at the middle
// by 0 to 1.5 rad), each pose meshed at a different resolution.
inline void writeArticulatedSet(const TempDir& dir, std::string* labels, std::string* cla) {
  const double radius[3] = {0.2, 0.45, 0.7}, length[3] = {3.0, 1.2, 0.2};
  const int res[4][2] = {{24, 40}, {20, 48}, {28, 36}, {22, 44}};
  std::ostringstream tsv, c;
  c << "PSB 1\n3 12\n";
  for (int k = 0; k < 3; ++k) {
    c << "\nclass" << k << " 0 4\n";
    for (int p = 0; p < 4; ++p) {
      const int id = k * 4 + p;
      const Mesh m = bendMesh(capsule(radius[k], length[k], res[p][0], res[p][1]), length[k] / 2,
                              0.5 * p, 0.6);
      writeMesh(dir.file("T" + std::to_string(id) + ".off"), m);
      tsv << "T" << id << ".off\tclass" << k << "\n";
      c << id << "\n";
    }
  }
  *labels = tsv.str();
  *cla = c.str();
}

// errorCodeName() of the Error that f() throws; "none" when it returns, "other: ..." for
// anything else.
template <class F>
inline std::string thrownCode(F&& f, std::string* message = nullptr) {
  try {
    f();
  } catch (const Error& e) {
    if (message) *message = e.what();
    return errorCodeName(e.code());
  } catch (const std::exception& e) {
    return std::string("other: ") + e.what();
  }
  return "none";
}

// A Cancellation that has already fired.
inline Cancellation fired() {
  Cancellation c([] { return false; });
  c.cancel();
  return c;
}

// The pieces side by side (disjoint, 3 apart along x), as one mesh.
inline Mesh disjointUnion(const std::vector<Mesh>& pieces) {
  Mesh out;
  int nv = 0, nf = 0;
  for (const Mesh& p : pieces) nv += p.numVertices(), nf += p.numFaces();
  out.V.resize(nv, 3);
  out.F.resize(nf, 3);
  int v0 = 0, f0 = 0;
  for (size_t c = 0; c < pieces.size(); ++c) {
    const Mesh& p = pieces[c];
    out.V.middleRows(v0, p.numVertices()) = p.V;
    out.V.middleRows(v0, p.numVertices()).col(0).array() += 3.0 * static_cast<double>(c);
    out.F.middleRows(f0, p.numFaces()) = p.F.array() + v0;
    v0 += p.numVertices();
    f0 += p.numFaces();
  }
  return out;
}

// Every triangle split in four at its edges' midpoints: the same surface, four times the faces.
inline Mesh subdivided(const Mesh& m) {
  std::map<std::pair<int, int>, int> midpoint;
  std::vector<Eigen::RowVector3d> added;
  const int nv = m.numVertices();
  auto mid = [&](int a, int b) {
    const auto key = std::minmax(a, b);
    auto it = midpoint.find(key);
    if (it != midpoint.end()) return it->second;
    added.push_back(0.5 * (m.V.row(a) + m.V.row(b)));
    return midpoint[key] = nv + static_cast<int>(added.size()) - 1;
  };
  Mesh out;
  out.F.resize(4 * m.numFaces(), 3);
  for (int f = 0; f < m.numFaces(); ++f) {
    const int a = m.F(f, 0), b = m.F(f, 1), c = m.F(f, 2);
    const int ab = mid(a, b), bc = mid(b, c), ca = mid(c, a);
    out.F.row(4 * f) << a, ab, ca;
    out.F.row(4 * f + 1) << ab, b, bc;
    out.F.row(4 * f + 2) << ca, bc, c;
    out.F.row(4 * f + 3) << ab, bc, ca;
  }
  out.V.resize(nv + static_cast<int>(added.size()), 3);
  out.V.topRows(nv) = m.V;
  for (size_t i = 0; i < added.size(); ++i) out.V.row(nv + static_cast<int>(i)) = added[i];
  return out;
}

// A mesh as the bytes of an OFF file (what a client sends).
inline std::string offBytes(const Mesh& m) {
  std::ostringstream o;
  o.precision(17);
  o << "OFF\n" << m.numVertices() << " " << m.numFaces() << " 0\n";
  for (int v = 0; v < m.numVertices(); ++v)
    o << m.V(v, 0) << " " << m.V(v, 1) << " " << m.V(v, 2) << "\n";
  for (int f = 0; f < m.numFaces(); ++f)
    o << "3 " << m.F(f, 0) << " " << m.F(f, 1) << " " << m.F(f, 2) << "\n";
  return o.str();
}

}  // namespace shape::test
