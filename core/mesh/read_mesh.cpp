// Every OpenMesh call of the reader is here. OpenMesh's reader registry and its error stream
// are process-global, so reads are serialised by one mutex (reading is never the bottleneck:
// the eigen-solve is).
#include "mesh/read_mesh.h"

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/PolyMesh_ArrayKernelT.hh>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <vector>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <unistd.h>

#include "util/error.h"
#include "util/file.h"

namespace shape {
namespace {

struct DoubleTraits : public OpenMesh::DefaultTraits {
  using Point = OpenMesh::Vec3d;
  using Normal = OpenMesh::Vec3d;
};
using PolyMesh = OpenMesh::PolyMesh_ArrayKernelT<DoubleTraits>;

std::mutex& readerMutex() {
  static std::mutex m;
  return m;
}

int countOccurrences(const std::string& text, const std::string& needle) {
  int n = 0;
  for (size_t pos = text.find(needle); pos != std::string::npos;
       pos = text.find(needle, pos + needle.size()))
    ++n;
  return n;
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

void checkFinite(const Eigen::Vector3d& p, size_t index) {
  if (!p.allFinite())
    throw Error(ErrorCode::kInvalidMesh, "vertex " + std::to_string(index) +
                                             " has a non-finite coordinate (NaN or inf)");
}

Eigen::Vector3d parsePoint(const std::string& text) {
  std::istringstream ps(text);
  std::string a, b, c;
  ps >> a >> b >> c;
  return {std::strtod(a.c_str(), nullptr), std::strtod(b.c_str(), nullptr),
          std::strtod(c.c_str(), nullptr)};
}

// Pre-parses an ASCII OBJ or OFF file: checks face indices (OpenMesh does not, and an
// out-of-range index would read past its arrays) and coordinates, and returns the vertex
// positions in double precision (OpenMesh parses these formats as float).
std::vector<Eigen::Vector3d> preparseAscii(const std::string& content, const std::string& format) {
  std::istringstream in(content);
  std::string line;
  std::vector<Eigen::Vector3d> points;
  if (format == "obj") {
    long vertices = 0;
    while (std::getline(in, line)) {
      if (line.size() > 1 && line[0] == 'v' && (line[1] == ' ' || line[1] == '\t')) {
        ++vertices;
        points.push_back(parsePoint(line.substr(2)));
        checkFinite(points.back(), points.size() - 1);
      } else if (line.size() > 1 && line[0] == 'f' && (line[1] == ' ' || line[1] == '\t')) {
        std::istringstream fs(line.substr(2));
        std::string corner;
        while (fs >> corner) {
          const long idx = std::strtol(corner.c_str(), nullptr, 10);
          const long resolved = idx < 0 ? vertices + idx + 1 : idx;
          if (idx == 0 || resolved < 1 || resolved > vertices)
            throw Error(ErrorCode::kInvalidMesh,
                        "face index " + std::to_string(idx) + " is out of range (the file has " +
                            std::to_string(vertices) + " vertices before that face)");
        }
      }
    }
  } else if (format == "off") {
    // Line-based: header "OFF" (counts may follow on the same line), counts, #V vertex
    // lines, #F face lines "n i_1 .. i_n [colour]". Comments and blank lines are skipped.
    std::vector<std::string> lines;
    while (std::getline(in, line)) {
      const size_t hash = line.find('#');
      if (hash != std::string::npos) line.resize(hash);
      if (line.find_first_not_of(" \t\r") != std::string::npos) lines.push_back(line);
    }
    size_t li = 0;
    std::istringstream header(li < lines.size() ? lines[li] : "");
    std::string magic;
    header >> magic;
    if (lower(magic).find("off") == std::string::npos)
      throw Error(ErrorCode::kInvalidMesh, "OFF file does not start with 'OFF'");
    long nv = -1, nf = -1;
    if (!(header >> nv >> nf)) {
      ++li;
      std::istringstream counts(li < lines.size() ? lines[li] : "");
      if (!(counts >> nv >> nf))
        throw Error(ErrorCode::kInvalidMesh, "OFF header is truncated (no vertex and face counts)");
    }
    if (nv < 0 || nf < 0) throw Error(ErrorCode::kInvalidMesh, "OFF header has negative counts");
    ++li;
    if (lines.size() < li + static_cast<size_t>(nv) + static_cast<size_t>(nf))
      throw Error(ErrorCode::kInvalidMesh,
                  "OFF file is truncated: it announces " + std::to_string(nv) + " vertices and " +
                      std::to_string(nf) + " faces but has fewer lines");
    for (long v = 0; v < nv; ++v, ++li) {
      points.push_back(parsePoint(lines[li]));
      checkFinite(points.back(), points.size() - 1);
    }
    for (long f = 0; f < nf; ++f, ++li) {
      std::istringstream fs(lines[li]);
      long corners = 0;
      if (!(fs >> corners) || corners < 3)
        throw Error(ErrorCode::kInvalidMesh,
                    "OFF face " + std::to_string(f) + " has fewer than 3 corners");
      for (long c = 0; c < corners; ++c) {
        long idx = -1;
        if (!(fs >> idx))
          throw Error(ErrorCode::kInvalidMesh, "OFF face " + std::to_string(f) + " is truncated");
        if (idx < 0 || idx >= nv)
          throw Error(ErrorCode::kInvalidMesh,
                      "OFF face " + std::to_string(f) + " has vertex index " +
                          std::to_string(idx) + ", out of range 0.." + std::to_string(nv - 1));
      }
    }
  }
  return points;
}

bool looksBinary(const std::string& bytes) {
  const size_t n = std::min<size_t>(bytes.size(), 512);
  for (size_t i = 0; i < n; ++i)
    if (bytes[i] == '\0') return true;
  return false;
}

}  // namespace

std::string formatFromPath(const std::string& path) {
  std::string ext = lower(std::filesystem::path(path).extension().string());
  if (!ext.empty() && ext[0] == '.') ext.erase(0, 1);
  if (ext == "off" || ext == "obj" || ext == "ply" || ext == "stl") return ext;
  return "";
}

std::string detectFormat(const std::string& bytes) {
  std::string head = lower(bytes.substr(0, std::min<size_t>(bytes.size(), 256)));
  const size_t first = head.find_first_not_of(" \t\r\n");
  if (first == std::string::npos) return "";
  head.erase(0, first);
  if (head.rfind("ply", 0) == 0) return "ply";
  if (head.rfind("off", 0) == 0 || head.rfind("coff", 0) == 0 || head.rfind("noff", 0) == 0)
    return "off";
  if (head.rfind("solid", 0) == 0 && !looksBinary(bytes)) return "stl";
  if (bytes.size() >= 84) {
    uint32_t count = 0;
    std::memcpy(&count, bytes.data() + 80, 4);
    if (bytes.size() == 84 + 50ull * count) return "stl";
  }
  if (!looksBinary(bytes) && (head.rfind("v ", 0) == 0 || head.find("\nv ") != std::string::npos ||
                              head[0] == '#' || head.rfind("mtllib", 0) == 0 ||
                              head.rfind("o ", 0) == 0 || head.rfind("g ", 0) == 0))
    return "obj";
  return "";
}

Mesh readMeshFromBytes(const std::string& bytes, const std::string& format_in,
                       ReadReport* report) {
  if (bytes.find_first_not_of(" \t\r\n") == std::string::npos)
    throw Error(ErrorCode::kInvalidMesh, "the mesh file is empty");
  const std::string format = format_in.empty() ? detectFormat(bytes) : lower(format_in);
  if (format != "off" && format != "obj" && format != "ply" && format != "stl")
    throw Error(ErrorCode::kInvalidMesh,
                format_in.empty()
                    ? "cannot tell the mesh format from its content; name it (off, obj, ply, stl)"
                    : "unknown mesh format '" + format_in + "' (use off, obj, ply or stl)");
  std::vector<Eigen::Vector3d> exact;
  if (!looksBinary(bytes)) exact = preparseAscii(bytes, format);
  if (format == "stl" && bytes.size() >= 84 && looksBinary(bytes)) {
    uint32_t count = 0;
    std::memcpy(&count, bytes.data() + 80, 4);
    if (bytes.size() < 84 + 50ull * count)
      throw Error(ErrorCode::kInvalidMesh, "binary STL is truncated: it announces " +
                                               std::to_string(count) + " triangles");
  }

  // OpenMesh reads from files by extension; a private temporary file keeps every reader
  // (binary PLY, binary STL) on its well-tested path.
  std::string tmpl =
      (std::filesystem::temp_directory_path() / "shape-mesh-XXXXXX").string() + "." + format;
  std::vector<char> name(tmpl.begin(), tmpl.end());
  name.push_back('\0');
  const int fd = mkstemps(name.data(), static_cast<int>(format.size() + 1));
  if (fd < 0) throw Error(ErrorCode::kIo, "cannot create a temporary file to read the mesh");
  const std::string tmp_path(name.data());
  {
    FILE* f = fdopen(fd, "wb");
    const bool ok = f && std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
    if (f) std::fclose(f);
    if (!ok) {
      std::remove(tmp_path.c_str());
      throw Error(ErrorCode::kIo, "cannot write a temporary file to read the mesh");
    }
  }

  PolyMesh pm;
  bool ok = false;
  std::string messages;
  {
    std::lock_guard<std::mutex> lock(readerMutex());
    std::ostringstream err;
    omerr().connect(err);
    omerr().disconnect(std::cerr);
    OpenMesh::IO::Options opt;
    try {
      ok = OpenMesh::IO::read_mesh(pm, tmp_path, opt);
    } catch (...) {
      ok = false;
    }
    omerr().flush();
    omerr().disconnect(err);
    omerr().connect(std::cerr);
    messages = err.str();
  }
  std::remove(tmp_path.c_str());
  if (!ok)
    throw Error(ErrorCode::kInvalidMesh,
                "cannot parse the " + format + " file (unreadable or truncated)" +
                    (messages.empty() ? "" : ": " + messages.substr(0, 200)));

  ReadReport local;
  local.format = format;
  local.nonmanifold_faces_dropped =
      countOccurrences(messages, "complex edge") + countOccurrences(messages, "complex vertex");

  Mesh mesh;
  mesh.V.resize(static_cast<Eigen::Index>(pm.n_vertices()), 3);
  for (const auto vh : pm.vertices()) {
    const auto& p = pm.point(vh);
    mesh.V.row(vh.idx()) << p[0], p[1], p[2];
  }
  // OpenMesh keeps the file's vertex order: restore full precision where we parsed it.
  if (!exact.empty() && exact.size() == pm.n_vertices())
    for (size_t v = 0; v < exact.size(); ++v) mesh.V.row(static_cast<Eigen::Index>(v)) = exact[v];
  std::vector<Eigen::Vector3i> tris;
  tris.reserve(pm.n_faces() * 2);
  std::vector<int> corners;
  for (const auto fh : pm.faces()) {
    corners.clear();
    for (const auto vh : pm.fv_range(fh)) corners.push_back(vh.idx());
    if (corners.size() > 3) ++local.polygons_triangulated;
    for (size_t c = 1; c + 1 < corners.size(); ++c)
      tris.emplace_back(corners[0], corners[c], corners[c + 1]);
  }
  mesh.F.resize(static_cast<Eigen::Index>(tris.size()), 3);
  for (size_t t = 0; t < tris.size(); ++t) mesh.F.row(static_cast<Eigen::Index>(t)) = tris[t];
  if (report) *report = local;
  return mesh;
}

Mesh readMesh(const std::string& path, ReadReport* report) {
  const std::string content = readFileBytes(path, "mesh file");
  std::string format = formatFromPath(path);
  try {
    return readMeshFromBytes(content, format, report);
  } catch (const Error& e) {
    throw Error(e.code(), path + ": " + e.what());
  }
}

}  // namespace shape
