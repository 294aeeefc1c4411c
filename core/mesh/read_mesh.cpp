// The project's own OFF, OBJ, PLY and STL parsers: no OpenMesh, no temporary file, no lock,
// no file-system access. Safety rests on three habits kept throughout:
// - every number read from the input is an int64 (saturating, see parseInteger) or a double,
//   and a count is compared with the limits and with the bytes that remain before it sizes
//   anything (never reserve(count) from a header without that check);
// - every loop consumes input (a token, a line, bytes), so it ends with the input;
// - the polygon rule (repeated corners) is O(1) per corner.
// A count the bytes cannot hold is a malformed file (kInvalidMesh); one they could hold but
// above the limits is a size refusal (kResourceExhausted). The bytes are checked first.
#include "mesh/read_mesh.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <limits>
#include <string_view>
#include <utility>
#include <vector>

#include "util/error.h"
#include "util/file.h"

namespace shape {
namespace {

using std::string_view;

constexpr int64_t kIntMax = std::numeric_limits<int>::max();
constexpr int64_t kInt64Max = std::numeric_limits<int64_t>::max();

[[noreturn]] void invalid(const std::string& message) {
  throw Error(ErrorCode::kInvalidMesh, message);
}

std::string lower(std::string s) {
  for (char& c : s)
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  return s;
}

bool isBlank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }
bool isSpace(char c) { return isBlank(c) || c == '\n'; }

bool equalsNoCase(string_view a, string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    char x = a[i], y = b[i];
    if (x >= 'A' && x <= 'Z') x = static_cast<char>(x - 'A' + 'a');
    if (y >= 'A' && y <= 'Z') y = static_cast<char>(y - 'A' + 'a');
    if (x != y) return false;
  }
  return true;
}

bool startsWithNoCase(string_view s, string_view prefix) {
  return s.size() >= prefix.size() && equalsNoCase(s.substr(0, prefix.size()), prefix);
}

// A token for an error message: at most 8 characters, unprintable ones as '?', so that a
// message never carries more than a few bytes of the input.
std::string shown(string_view token) {
  std::string out = "'";
  for (size_t i = 0; i < token.size() && i < 8; ++i) {
    const unsigned char c = static_cast<unsigned char>(token[i]);
    out += (c >= 0x20 && c < 0x7f) ? static_cast<char>(c) : '?';
  }
  if (token.size() > 8) out += "...";
  return out + "'";
}

// A parsed count for a message (parseInteger saturates at +-kInt64Max).
std::string countText(int64_t n) {
  if (n == kInt64Max) return "9223372036854775807 or more";
  if (n == -kInt64Max) return "-9223372036854775807 or less";
  return std::to_string(n);
}

// [+-]digits. A magnitude that does not fit saturates at kInt64Max, which is above every
// limit, so callers compare without overflow and never see a wrapped value.
bool parseInteger(string_view tok, int64_t* out) {
  size_t i = 0;
  bool negative = false;
  if (i < tok.size() && (tok[i] == '+' || tok[i] == '-')) negative = tok[i++] == '-';
  if (i == tok.size()) return false;
  uint64_t v = 0;
  for (; i < tok.size(); ++i) {
    if (tok[i] < '0' || tok[i] > '9') return false;
    const uint64_t d = static_cast<uint64_t>(tok[i] - '0');
    v = v > (static_cast<uint64_t>(kInt64Max) - d) / 10 ? static_cast<uint64_t>(kInt64Max)
                                                        : v * 10 + d;
  }
  *out = negative ? -static_cast<int64_t>(v) : static_cast<int64_t>(v);
  return true;
}

// The whole token as a double, correctly rounded (as strtod, which the old reader used).
// Out-of-range values become inf ("1e999", rejected later as non-finite) or 0.
bool parseDouble(string_view tok, double* out) {
  if (tok.empty()) return false;
  const auto r = std::from_chars(tok.data(), tok.data() + tok.size(), *out);
  if (r.ec == std::errc() && r.ptr == tok.data() + tok.size()) return true;
  // strtod takes what from_chars does not: a leading '+' and out-of-range values. A NUL
  // inside the token stops it short, so the token is refused.
  const std::string copy(tok);
  char* end = nullptr;
  *out = std::strtod(copy.c_str(), &end);
  return end == copy.c_str() + copy.size();
}

string_view stripComment(string_view line) { return line.substr(0, line.find('#')); }

// The lines of a text; a line ends at '\n' (a '\r' before it is blank space to Tokens).
class Lines {
 public:
  explicit Lines(string_view text) : text_(text) {}
  bool next(string_view* line) {
    if (pos_ >= text_.size()) return false;
    const size_t end = text_.find('\n', pos_);
    const size_t stop = end == string_view::npos ? text_.size() : end;
    *line = text_.substr(pos_, stop - pos_);
    pos_ = end == string_view::npos ? text_.size() : end + 1;
    ++number_;
    return true;
  }
  int64_t number() const { return number_; }  // of the line last returned, from 1
  size_t pos() const { return pos_; }         // of the first byte not yet returned
  size_t remaining() const { return text_.size() - pos_; }

 private:
  string_view text_;
  size_t pos_ = 0;
  int64_t number_ = 0;
};

// The blank-separated tokens of one line.
class Tokens {
 public:
  explicit Tokens(string_view line) : line_(line) {}
  bool next(string_view* tok) {
    while (pos_ < line_.size() && isBlank(line_[pos_])) ++pos_;
    if (pos_ == line_.size()) return false;
    const size_t start = pos_;
    while (pos_ < line_.size() && !isBlank(line_[pos_])) ++pos_;
    *tok = line_.substr(start, pos_ - start);
    return true;
  }

 private:
  string_view line_;
  size_t pos_ = 0;
};

// The whitespace-separated tokens of a whole text (PLY ASCII bodies, ASCII STL), counting
// lines for messages.
class TextTokens {
 public:
  TextTokens(string_view text, size_t pos, int64_t line) : text_(text), pos_(pos), line_(line) {}
  bool next(string_view* tok) {
    while (pos_ < text_.size() && isSpace(text_[pos_])) {
      if (text_[pos_] == '\n') ++line_;
      ++pos_;
    }
    if (pos_ == text_.size()) return false;
    const size_t start = pos_;
    while (pos_ < text_.size() && !isSpace(text_[pos_])) ++pos_;
    *tok = text_.substr(start, pos_ - start);
    return true;
  }
  // Skips to the end of the current line (its '\n' is counted by the next call to next()).
  void skipLine() {
    const size_t end = text_.find('\n', pos_);
    pos_ = end == string_view::npos ? text_.size() : end;
  }
  int64_t line() const { return line_; }
  size_t remaining() const { return text_.size() - pos_; }

 private:
  string_view text_;
  size_t pos_;
  int64_t line_;
};

enum class Repeats {
  kDropFace,       // a polygon with a repeated corner is dropped (OFF, PLY, STL)
  kRemoveRepeats,  // the repeated corners are dropped, the rest kept (OBJ, as OpenMesh)
};

// Collects vertices and triangles within the limits. Triangles that share a directed edge
// with an earlier one (inconsistent orientation, or more than two faces on an edge) are kept,
// as the old OpenMesh-based reader did in effect: its importer re-added such a face on copies
// of its vertices, which repair then merged back. The cotangent Laplacian needs neither an
// orientation nor a manifold edge.
class MeshBuilder {
 public:
  MeshBuilder(const std::string& format, const ReadLimits& limits)
      : format_(format),
        max_vertices_(std::clamp<int64_t>(limits.max_vertices, 0, kIntMax)),
        max_triangles_(std::clamp<int64_t>(limits.max_faces, 0, kIntMax)) {}

  // A header's counts, before anything is allocated for them.
  void checkAnnouncedVertices(int64_t n) const {
    if (n > max_vertices_)
      throw Error(ErrorCode::kResourceExhausted,
                  "the " + format_ + " header announces " + countText(n) +
                      " vertices, above the limit of " + std::to_string(max_vertices_) +
                      " (server flag --max-vertices)");
  }
  void checkAnnouncedFaces(int64_t n) const {
    if (n > max_triangles_)
      throw Error(ErrorCode::kResourceExhausted, "the " + format_ + " header announces " +
                                                     countText(n) + " faces, above the limit of " +
                                                     std::to_string(max_triangles_) + " triangles");
  }

  // Room for n vertices; n has passed checkAnnouncedVertices and the caller's byte check.
  void reserveVertices(int64_t n) { coords_.reserve(static_cast<size_t>(n) * 3); }

  void addVertex(double x, double y, double z) {
    const int64_t index = numVertices();
    if (index >= max_vertices_)
      throw Error(ErrorCode::kResourceExhausted,
                  "the mesh has more than " + std::to_string(max_vertices_) +
                      " vertices, the limit (server flag --max-vertices)");
    if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z))
      invalid("vertex " + std::to_string(index) + " has a non-finite coordinate (NaN or inf)");
    coords_.push_back(x);
    coords_.push_back(y);
    coords_.push_back(z);
  }
  int64_t numVertices() const { return static_cast<int64_t>(coords_.size() / 3); }
  const double* vertex(int64_t v) const { return coords_.data() + 3 * v; }

  // The polygon being read: corner indices, each already checked to name a vertex the file
  // announces (or has defined, for OBJ).
  std::vector<int>& polygon() { return polygon_; }

  // Adds polygon() fan-triangulated from its first corner, and clears it.
  void addPolygon(Repeats repeats) {
    ++serial_;
    size_t kept = 0;
    bool repeated = false;
    for (const int c : polygon_) {
      const size_t ci = static_cast<size_t>(c);
      if (ci >= stamp_.size()) stamp_.resize(ci + 1, 0);  // c < a count checked vs the bytes
      if (stamp_[ci] == serial_) {
        repeated = true;
        continue;
      }
      stamp_[ci] = serial_;
      polygon_[kept++] = c;
    }
    if ((repeated && repeats == Repeats::kDropFace) || kept < 3) {
      ++degenerate_;
      polygon_.clear();
      return;
    }
    if (kept > 3) ++triangulated_;
    const int64_t triangles = static_cast<int64_t>(kept) - 2;
    if (triangles > max_triangles_ - numTriangles())
      throw Error(ErrorCode::kResourceExhausted,
                  "the mesh has more than " + std::to_string(max_triangles_) +
                      " triangles (after splitting polygons), the limit");
    for (size_t i = 1; i + 1 < kept; ++i) {
      triangles_.push_back(polygon_[0]);
      triangles_.push_back(polygon_[i]);
      triangles_.push_back(polygon_[i + 1]);
    }
    polygon_.clear();
  }
  int64_t numTriangles() const { return static_cast<int64_t>(triangles_.size() / 3); }

  Mesh finish(ReadReport* report) {
    Mesh mesh;
    const int64_t nv = numVertices();
    for (const int v : triangles_)
      if (v < 0 || v >= nv)
        invalid("a face has vertex index " + std::to_string(v) + ", out of range 0.." +
                std::to_string(nv - 1));
    mesh.V.resize(static_cast<Eigen::Index>(nv), 3);
    for (int64_t v = 0; v < nv; ++v)
      for (int d = 0; d < 3; ++d) mesh.V(static_cast<Eigen::Index>(v), d) = coords_[3 * v + d];
    coords_ = {};
    const int64_t nt = numTriangles();
    mesh.F.resize(static_cast<Eigen::Index>(nt), 3);
    for (int64_t t = 0; t < nt; ++t)
      for (int c = 0; c < 3; ++c) mesh.F(static_cast<Eigen::Index>(t), c) = triangles_[3 * t + c];
    if (report) {
      report->format = format_;
      const auto clamped = [](int64_t n) { return static_cast<int>(std::min(n, kIntMax)); };
      report->polygons_triangulated = clamped(triangulated_);
      report->degenerate_faces_dropped = clamped(degenerate_);
    }
    return mesh;
  }

 private:
  std::string format_;
  int64_t max_vertices_, max_triangles_;
  std::vector<double> coords_;  // 3 per vertex
  std::vector<int> triangles_;  // 3 per triangle
  std::vector<int> polygon_;
  std::vector<int64_t> stamp_;  // per vertex: the serial of the last polygon that used it
  int64_t serial_ = 0;
  int64_t triangulated_ = 0, degenerate_ = 0;
};

// ---------------------------------------------------------------------------------------- OFF

// [ST][C][N][4][n]OFF as Geomview and OpenMesh name the variants ("OFF" in any case). `4` and
// `n` (other than 3 coordinates) set *other_dimension.
bool parseOffMagic(string_view tok, bool* other_dimension) {
  size_t i = 0;
  *other_dimension = false;
  if (startsWithNoCase(tok, "st")) i += 2;
  if (i < tok.size() && (tok[i] == 'C' || tok[i] == 'c')) ++i;
  if (i < tok.size() && tok[i] == 'N') ++i;
  if (i < tok.size() && tok[i] == '4') *other_dimension = true, ++i;
  if (i < tok.size() && tok[i] == 'n') *other_dimension = true, ++i;
  return equalsNoCase(tok.substr(i), "off");
}

// Line-based: "OFF" (counts may follow on the same line), the counts "#V #F [#E]", #V vertex
// lines "x y z [anything]", #F face lines "n i_1 .. i_n [colour]"; '#' comments and blank
// lines are skipped.
void readOff(string_view text, MeshBuilder& b) {
  Lines lines(text);
  string_view line;
  const auto nextData = [&]() {
    while (lines.next(&line)) {
      line = stripComment(line);
      string_view tok;
      if (Tokens(line).next(&tok)) return true;
    }
    return false;
  };
  string_view magic;
  bool other_dimension = false;
  if (!nextData() || !Tokens(line).next(&magic) || !parseOffMagic(magic, &other_dimension))
    invalid("OFF file does not start with 'OFF' (or COFF, NOFF, STOFF...)");
  Tokens header(line);
  header.next(&magic);
  string_view count_tok[2];
  int have = 0;
  if (header.next(&count_tok[0])) {
    if (equalsNoCase(count_tok[0], "binary"))
      invalid("binary OFF ('OFF BINARY') is not supported; convert it to ASCII OFF, PLY or STL");
    have = header.next(&count_tok[1]) ? 2 : 1;
  }
  if (other_dimension)
    invalid("OFF variants with other than 3 coordinates per vertex (4OFF, nOFF) are not supported");
  if (have == 0 && nextData()) {
    Tokens counts(line);
    have = counts.next(&count_tok[0]) ? (counts.next(&count_tok[1]) ? 2 : 1) : 0;
  }
  if (have < 2) invalid("OFF header is truncated (no vertex and face counts)");
  int64_t nv = 0, nf = 0;
  if (!parseInteger(count_tok[0], &nv) || !parseInteger(count_tok[1], &nf))
    invalid("OFF header: the vertex and face counts " + shown(count_tok[0]) + " and " +
            shown(count_tok[1]) + " are not integers");
  if (nv < 0 || nf < 0)
    invalid("OFF header has negative counts (" + countText(nv) + " vertices, " + countText(nf) +
            " faces)");
  // A vertex line takes at least 6 bytes ("x y z\n"), a face line 8 ("3 a b c\n"); the last
  // line may lack its '\n'. Compared by division, so no count can overflow.
  const auto truncated = [&]() {
    invalid("OFF file is truncated: it announces " + countText(nv) + " vertices and " +
            countText(nf) + " faces but has fewer lines");
  };
  const int64_t room = static_cast<int64_t>(lines.remaining()) + 1;
  if ((nv > 0 || nf > 0) && (nv > room / 6 || nf > (room - nv * 6) / 8)) truncated();
  b.checkAnnouncedVertices(nv);
  b.checkAnnouncedFaces(nf);
  b.reserveVertices(nv);
  for (int64_t v = 0; v < nv; ++v) {
    if (!nextData()) truncated();
    Tokens t(line);
    double p[3];
    for (double& x : p) {
      string_view tok;
      if (!t.next(&tok))
        invalid("OFF vertex " + std::to_string(v) + " (line " + std::to_string(lines.number()) +
                ") has fewer than 3 coordinates");
      if (!parseDouble(tok, &x))
        invalid("OFF line " + std::to_string(lines.number()) + ": " + shown(tok) +
                " is not a number");
    }
    b.addVertex(p[0], p[1], p[2]);
  }
  for (int64_t f = 0; f < nf; ++f) {
    if (!nextData()) truncated();
    Tokens t(line);
    string_view tok;
    int64_t corners = 0;
    t.next(&tok);
    if (!parseInteger(tok, &corners))
      invalid("OFF face " + std::to_string(f) + " (line " + std::to_string(lines.number()) +
              "): the corner count " + shown(tok) + " is not an integer");
    if (corners < 3) invalid("OFF face " + std::to_string(f) + " has fewer than 3 corners");
    for (int64_t c = 0; c < corners; ++c) {  // ends with the line's tokens
      int64_t idx = 0;
      if (!t.next(&tok))
        invalid("OFF face " + std::to_string(f) + " is truncated (line " +
                std::to_string(lines.number()) + " has fewer than " + countText(corners) +
                " corners)");
      if (!parseInteger(tok, &idx))
        invalid("OFF face " + std::to_string(f) + " (line " + std::to_string(lines.number()) +
                "): " + shown(tok) + " is not a vertex index");
      if (idx < 0 || idx >= nv)
        invalid("OFF face " + std::to_string(f) + " has vertex index " + countText(idx) +
                ", out of range 0.." + std::to_string(nv - 1));
      b.polygon().push_back(static_cast<int>(idx));
    }
    b.addPolygon(Repeats::kDropFace);
  }
}

// ---------------------------------------------------------------------------------------- OBJ

// `v x y z [w | r g b]` and `f` with corners i, i/t, i//n or i/t/n (negative: relative to
// the vertices so far). Every other statement is ignored; in particular `mtllib` never
// opens a file. A face may only use vertices defined before it (as the old reader checked).
void readObj(string_view text, MeshBuilder& b) {
  Lines lines(text);
  string_view line;
  while (lines.next(&line)) {
    Tokens t(stripComment(line));
    string_view key, tok;
    if (!t.next(&key)) continue;
    if (key == "v") {
      double p[3];
      for (double& x : p) {
        if (!t.next(&tok))
          invalid("OBJ line " + std::to_string(lines.number()) + ": a vertex needs 3 coordinates");
        if (!parseDouble(tok, &x))
          invalid("OBJ line " + std::to_string(lines.number()) + ": " + shown(tok) +
                  " is not a number");
      }
      b.addVertex(p[0], p[1], p[2]);
    } else if (key == "f") {
      const int64_t nv = b.numVertices();
      while (t.next(&tok)) {
        int64_t idx = 0;
        if (!parseInteger(tok.substr(0, tok.find('/')), &idx))
          invalid("OBJ line " + std::to_string(lines.number()) + ": the face corner " + shown(tok) +
                  " does not start with a vertex index");
        const int64_t resolved = idx < 0 ? nv + idx + 1 : idx;
        if (idx == 0 || resolved < 1 || resolved > nv)
          invalid("face index " + countText(idx) + " is out of range (the file has " +
                  std::to_string(nv) + " vertices before that face, line " +
                  std::to_string(lines.number()) + ")");
        b.polygon().push_back(static_cast<int>(resolved - 1));
      }
      b.addPolygon(Repeats::kRemoveRepeats);
    }
  }
}

// ---------------------------------------------------------------------------------------- PLY

enum class PlyType { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

bool plyType(string_view name, PlyType* type) {
  static const std::pair<const char*, PlyType> kNames[] = {
      {"char", PlyType::kInt8},      {"int8", PlyType::kInt8},       {"uchar", PlyType::kUint8},
      {"uint8", PlyType::kUint8},    {"short", PlyType::kInt16},     {"int16", PlyType::kInt16},
      {"ushort", PlyType::kUint16},  {"uint16", PlyType::kUint16},   {"int", PlyType::kInt32},
      {"int32", PlyType::kInt32},    {"uint", PlyType::kUint32},     {"uint32", PlyType::kUint32},
      {"float", PlyType::kFloat32},  {"float32", PlyType::kFloat32}, {"double", PlyType::kFloat64},
      {"float64", PlyType::kFloat64}};
  for (const auto& [n, t] : kNames)
    if (name == n) {
      *type = t;
      return true;
    }
  return false;
}

size_t plySize(PlyType t) {
  switch (t) {
    case PlyType::kInt8:
    case PlyType::kUint8:
      return 1;
    case PlyType::kInt16:
    case PlyType::kUint16:
      return 2;
    case PlyType::kInt32:
    case PlyType::kUint32:
    case PlyType::kFloat32:
      return 4;
    case PlyType::kFloat64:
      return 8;
  }
  return 8;
}

bool plyInteger(PlyType t) { return t != PlyType::kFloat32 && t != PlyType::kFloat64; }

struct PlyProperty {
  std::string name;
  bool list = false;
  PlyType count_type = PlyType::kUint8;  // lists only
  PlyType type = PlyType::kFloat32;      // the scalar, or a list's items
};

struct PlyElement {
  std::string name;
  int64_t count = 0;
  std::vector<PlyProperty> properties;
};

enum class PlyEncoding { kAscii, kLittleEndian, kBigEndian };

// The body of a PLY file, ASCII or binary, read value by value with bounds checks; at()
// names the element and item that the messages report.
class PlyBody {
 public:
  PlyBody(string_view text, size_t start, int64_t line, PlyEncoding encoding)
      : text_(text), pos_(start), encoding_(encoding), tokens_(text, start, line) {}

  void at(const std::string* element, int64_t item) {
    element_ = element;
    item_ = item;
  }

  // A scalar as a double: integers exactly, float32 rounded to float.
  double real(PlyType type) {
    if (encoding_ != PlyEncoding::kAscii) return binary(type);
    const string_view tok = token();
    double v = 0;
    if (!parseDouble(tok, &v)) fail(shown(tok) + " is not a number");
    if (type != PlyType::kFloat32) return v;
    // Beyond the float range the cast is undefined; such a value is inf as a float.
    if (std::fabs(v) > std::numeric_limits<float>::max())
      return std::copysign(std::numeric_limits<double>::infinity(), v);
    return static_cast<float>(v);
  }

  // A list count or index of an integer type.
  int64_t integer(PlyType type) {
    if (encoding_ != PlyEncoding::kAscii) return static_cast<int64_t>(binary(type));
    const string_view tok = token();
    int64_t v = 0;
    if (!parseInteger(tok, &v)) fail(shown(tok) + " is not an integer");
    return v;
  }

  void skip(PlyType type) {
    if (encoding_ == PlyEncoding::kAscii)
      token();
    else
      bytes(plySize(type));
  }

  // Fails unless n items of `type` can still follow (before anything is sized by n).
  void expectItems(int64_t n, PlyType type) {
    const int64_t room = encoding_ == PlyEncoding::kAscii
                             ? static_cast<int64_t>(tokens_.remaining()) / 2 + 1
                             : static_cast<int64_t>((text_.size() - pos_) / plySize(type));
    if (n > room) fail("a list announces " + countText(n) + " items, more than the bytes left");
  }

  void skipList(int64_t n, PlyType type) {
    expectItems(n, type);
    if (encoding_ != PlyEncoding::kAscii) {
      bytes(static_cast<size_t>(n) * plySize(type));
      return;
    }
    for (int64_t i = 0; i < n; ++i) token();
  }

  // Skips n items of a fixed-size element (binary only); n was checked against the bytes.
  void skipBytes(int64_t n, size_t size) {
    if (n > static_cast<int64_t>((text_.size() - pos_) / size)) fail("the file ends early");
    pos_ += static_cast<size_t>(n) * size;
  }

  [[noreturn]] void fail(const std::string& what) const {
    const std::string where = encoding_ == PlyEncoding::kAscii
                                  ? "line " + std::to_string(tokens_.line())
                                  : "byte offset " + std::to_string(pos_);
    invalid("PLY element " + (element_ ? shown(*element_) : "?") + " item " +
            std::to_string(item_) + " (" + where + "): " + what);
  }

 private:
  string_view token() {
    string_view tok;
    if (!tokens_.next(&tok)) fail("the file is truncated");
    return tok;
  }

  const unsigned char* bytes(size_t n) {
    if (text_.size() - pos_ < n) fail("the file is truncated");
    const auto* p = reinterpret_cast<const unsigned char*>(text_.data() + pos_);
    pos_ += n;
    return p;
  }

  double binary(PlyType type) {
    const size_t n = plySize(type);
    const unsigned char* p = bytes(n);
    uint64_t u = 0;  // assembled byte by byte: independent of the host's byte order
    for (size_t i = 0; i < n; ++i)
      u |= static_cast<uint64_t>(p[encoding_ == PlyEncoding::kLittleEndian ? i : n - 1 - i])
           << (8 * i);
    switch (type) {
      case PlyType::kInt8:
        return static_cast<int8_t>(static_cast<uint8_t>(u));
      case PlyType::kUint8:
        return static_cast<uint8_t>(u);
      case PlyType::kInt16:
        return static_cast<int16_t>(static_cast<uint16_t>(u));
      case PlyType::kUint16:
        return static_cast<uint16_t>(u);
      case PlyType::kInt32:
        return static_cast<int32_t>(static_cast<uint32_t>(u));
      case PlyType::kUint32:
        return static_cast<uint32_t>(u);
      case PlyType::kFloat32: {
        const uint32_t bits = static_cast<uint32_t>(u);
        float f;
        std::memcpy(&f, &bits, 4);
        return f;
      }
      case PlyType::kFloat64: {
        double d;
        std::memcpy(&d, &u, 8);
        return d;
      }
    }
    return 0;
  }

  string_view text_;
  size_t pos_;
  PlyEncoding encoding_;
  TextTokens tokens_;
  const std::string* element_ = nullptr;
  int64_t item_ = 0;
};

// ascii 1.0, binary_little_endian 1.0, binary_big_endian 1.0; element `vertex` with scalar
// x, y, z among any properties, element `face` with a list `vertex_indices` (or
// `vertex_index`) of an integer type; every other element and property is skipped.
void readPly(string_view text, MeshBuilder& b) {
  Lines lines(text);
  string_view line, tok;
  const auto header_error = [&](const std::string& what) {
    invalid("cannot parse the PLY header: line " + std::to_string(lines.number()) + ": " + what);
  };
  if (!lines.next(&line) || !Tokens(line).next(&tok) || !equalsNoCase(tok, "ply"))
    invalid("cannot parse the PLY header: the file does not start with 'ply'");
  bool have_format = false, ended = false;
  PlyEncoding encoding = PlyEncoding::kAscii;
  std::vector<PlyElement> elements;
  while (!ended && lines.next(&line)) {
    Tokens t(line);
    string_view key;
    if (!t.next(&key) || key == "comment" || key == "obj_info") continue;
    if (key == "end_header") {
      ended = true;
    } else if (key == "format") {
      string_view name, version;
      t.next(&name);
      if (!t.next(&version) || (version != "1.0" && version != "1"))
        header_error("the format version is not 1.0");
      if (name == "ascii")
        encoding = PlyEncoding::kAscii;
      else if (name == "binary_little_endian")
        encoding = PlyEncoding::kLittleEndian;
      else if (name == "binary_big_endian")
        encoding = PlyEncoding::kBigEndian;
      else
        header_error("unknown format " + shown(name) +
                     " (ascii, binary_little_endian or binary_big_endian)");
      have_format = true;
    } else if (key == "element") {
      PlyElement e;
      string_view name;
      if (!t.next(&name) || !t.next(&tok) || !parseInteger(tok, &e.count))
        header_error("an element needs a name and a count");
      if (e.count < 0) header_error("element " + shown(name) + " has a negative count");
      e.name = std::string(name);
      elements.push_back(std::move(e));
    } else if (key == "property") {
      if (elements.empty()) header_error("a property before any element");
      PlyProperty p;
      string_view type, name;
      if (!t.next(&type)) header_error("a property needs a type and a name");
      if (type == "list") {
        string_view count_type;
        if (!t.next(&count_type) || !t.next(&type) || !t.next(&name))
          header_error("a list property needs a count type, an item type and a name");
        if (!plyType(count_type, &p.count_type) || !plyInteger(p.count_type))
          header_error("the list count type " + shown(count_type) + " is not an integer type");
        p.list = true;
      } else if (!t.next(&name)) {
        header_error("a property needs a type and a name");
      }
      if (!plyType(type, &p.type)) header_error("unknown property type " + shown(type));
      p.name = std::string(name);
      elements.back().properties.push_back(std::move(p));
    } else {
      header_error("unknown keyword " + shown(key));
    }
  }
  if (!ended) invalid("cannot parse the PLY header: it has no end_header line");
  if (!have_format) invalid("cannot parse the PLY header: it has no format line");

  const PlyElement* vertex = nullptr;
  const PlyElement* face = nullptr;
  size_t xyz[3] = {0, 0, 0}, indices = 0;
  for (const PlyElement& e : elements) {
    if (e.name == "vertex") {
      if (vertex) invalid("the PLY file has two vertex elements");
      vertex = &e;
      const char* names[3] = {"x", "y", "z"};
      for (int d = 0; d < 3; ++d) {
        const auto it = std::find_if(e.properties.begin(), e.properties.end(),
                                     [&](const PlyProperty& p) { return p.name == names[d]; });
        if (it == e.properties.end())
          invalid("the PLY vertex element has no x, y and z properties");
        if (it->list) invalid(std::string("the PLY vertex property ") + names[d] + " is a list");
        xyz[d] = static_cast<size_t>(it - e.properties.begin());
      }
    } else if (e.name == "face") {
      if (face) invalid("the PLY file has two face elements");
      face = &e;
      const auto it = std::find_if(e.properties.begin(), e.properties.end(), [](const auto& p) {
        return p.list && (p.name == "vertex_indices" || p.name == "vertex_index");
      });
      if (it == e.properties.end()) invalid("the PLY face element has no vertex_indices list");
      if (!plyInteger(it->type)) invalid("the PLY face indices are not of an integer type");
      indices = static_cast<size_t>(it - e.properties.begin());
    }
  }
  if (!vertex) invalid("the PLY file has no vertex element");
  const int64_t nv = vertex->count;

  // Every element's items need a least number of bytes (binary: its scalars and list
  // counts; ASCII: a character and a separator per property): check them all against the
  // body before reading, in a form that cannot overflow.
  const bool ascii = encoding == PlyEncoding::kAscii;
  int64_t room = static_cast<int64_t>(lines.remaining()) + (ascii ? 1 : 0);
  for (const PlyElement& e : elements) {
    int64_t least = 0;
    for (const PlyProperty& p : e.properties)
      least += ascii ? 2 : static_cast<int64_t>(plySize(p.list ? p.count_type : p.type));
    if (least == 0 || e.count == 0) continue;
    if (e.count > room / least)
      invalid("PLY file is truncated: element " + shown(e.name) + " announces " +
              countText(e.count) + " items of at least " + std::to_string(least) +
              " bytes, more than the " + std::to_string(lines.remaining()) +
              " bytes after the header");
    room -= e.count * least;
  }
  b.checkAnnouncedVertices(nv);
  if (face) b.checkAnnouncedFaces(face->count);

  b.reserveVertices(nv);
  PlyBody body(text, lines.pos(), lines.number() + 1, encoding);
  for (const PlyElement& e : elements) {
    if (e.count == 0 || e.properties.empty()) continue;
    const bool is_vertex = &e == vertex, is_face = &e == face;
    bool fixed = !ascii && !is_vertex && !is_face;
    size_t size = 0;
    for (const PlyProperty& p : e.properties) {
      fixed = fixed && !p.list;
      size += plySize(p.type);
    }
    if (fixed) {
      body.at(&e.name, 0);
      body.skipBytes(e.count, size);
      continue;
    }
    for (int64_t i = 0; i < e.count; ++i) {  // each item consumes input, checked above
      body.at(&e.name, i);
      double p[3] = {0, 0, 0};
      for (size_t k = 0; k < e.properties.size(); ++k) {
        const PlyProperty& prop = e.properties[k];
        if (!prop.list) {
          if (is_vertex && (k == xyz[0] || k == xyz[1] || k == xyz[2]))
            p[k == xyz[0] ? 0 : k == xyz[1] ? 1 : 2] = body.real(prop.type);
          else
            body.skip(prop.type);
          continue;
        }
        const int64_t n = body.integer(prop.count_type);
        if (n < 0) body.fail("the list count " + countText(n) + " is negative");
        if (!is_face || k != indices) {
          body.skipList(n, prop.type);
          continue;
        }
        body.expectItems(n, prop.type);
        for (int64_t c = 0; c < n; ++c) {
          const int64_t idx = body.integer(prop.type);
          if (idx < 0 || idx >= nv)
            body.fail("vertex index " + countText(idx) + " is out of range 0.." +
                      std::to_string(nv - 1));
          b.polygon().push_back(static_cast<int>(idx));
        }
        b.addPolygon(Repeats::kDropFace);
      }
      if (is_vertex) b.addVertex(p[0], p[1], p[2]);
    }
  }
}

// ---------------------------------------------------------------------------------------- STL

uint32_t littleEndian32(const char* p) {
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i)
    v |= static_cast<uint32_t>(static_cast<unsigned char>(p[i])) << (8 * i);
  return v;
}

float littleEndianFloat(const char* p) {
  const uint32_t bits = littleEndian32(p);
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}

bool binaryStlSizeMatches(string_view bytes) {
  return bytes.size() >= 84 && bytes.size() == 84 + 50ull * littleEndian32(bytes.data() + 80);
}

bool startsWithSolid(string_view bytes) {
  const size_t first = bytes.find_first_not_of(" \t\r\n");
  if (first == string_view::npos) return false;
  const string_view s = bytes.substr(first);
  return startsWithNoCase(s, "solid") && (s.size() == 5 || isSpace(s[5]));
}

// Corner points to vertex indices, welding identical positions (-0 and +0 alike) in
// first-seen order as OpenMesh's STL reader did. Open addressing over the builder's vertices.
class Welder {
 public:
  explicit Welder(MeshBuilder& b) : b_(b) {}

  int index(double x, double y, double z) {
    if ((count_ + 1) * 2 > table_.size()) grow();
    size_t h = hash(x, y, z) & (table_.size() - 1);
    for (; table_[h] >= 0; h = (h + 1) & (table_.size() - 1)) {
      const double* p = b_.vertex(table_[h]);
      if (p[0] == x && p[1] == y && p[2] == z) return table_[h];
    }
    const int v = static_cast<int>(b_.numVertices());
    b_.addVertex(x, y, z);  // checks the vertex limit
    table_[h] = v;
    ++count_;
    return v;
  }

 private:
  static size_t hash(double x, double y, double z) {
    uint64_t h = 0;
    for (double c : {x, y, z}) {
      c += 0.0;  // -0 -> +0
      uint64_t bits;
      std::memcpy(&bits, &c, 8);
      h = (h ^ bits) * 0x9E3779B97F4A7C15ull;
      h ^= h >> 29;
    }
    return static_cast<size_t>(h);
  }

  void grow() {
    std::vector<int> old(std::max<size_t>(64, table_.size() * 2), -1);
    old.swap(table_);
    for (const int v : old) {
      if (v < 0) continue;
      const double* p = b_.vertex(v);
      size_t h = hash(p[0], p[1], p[2]) & (table_.size() - 1);
      while (table_[h] >= 0) h = (h + 1) & (table_.size() - 1);
      table_[h] = v;
    }
  }

  MeshBuilder& b_;
  std::vector<int> table_;
  size_t count_ = 0;
};

void addStlTriangle(MeshBuilder& b, Welder& w, const double (&p)[3][3], int64_t facet) {
  for (int c = 0; c < 3; ++c)
    if (!std::isfinite(p[c][0]) || !std::isfinite(p[c][1]) || !std::isfinite(p[c][2]))
      invalid("STL facet " + std::to_string(facet) + " has a non-finite coordinate (NaN or inf)");
  for (int c = 0; c < 3; ++c) b.polygon().push_back(w.index(p[c][0], p[c][1], p[c][2]));
  b.addPolygon(Repeats::kDropFace);
}

// 80-byte header, uint32 triangle count, 50 bytes per triangle (normal, 3 corners, all
// float32 little-endian, and a 2-byte attribute). Bytes after the last triangle are ignored.
void readStlBinary(string_view bytes, MeshBuilder& b) {
  if (bytes.size() < 84)
    invalid("binary STL is truncated: " + std::to_string(bytes.size()) +
            " bytes, shorter than its 84-byte header");
  const int64_t n = littleEndian32(bytes.data() + 80);
  if (static_cast<uint64_t>(bytes.size()) < 84 + 50ull * static_cast<uint64_t>(n))
    invalid("binary STL is truncated: it announces " + std::to_string(n) + " triangles (" +
            std::to_string(84 + 50 * n) + " bytes) but has " + std::to_string(bytes.size()) +
            " bytes");
  b.checkAnnouncedFaces(n);
  Welder w(b);
  for (int64_t t = 0; t < n; ++t) {
    const char* q = bytes.data() + 84 + 50 * t + 12;
    double p[3][3];
    for (int c = 0; c < 3; ++c)
      for (int d = 0; d < 3; ++d) p[c][d] = littleEndianFloat(q + 12 * c + 4 * d);
    addStlTriangle(b, w, p, t);
  }
}

// solid [name] / facet normal nx ny nz / outer loop / vertex x y z (3 times) / endloop /
// endfacet / ... / endsolid [name]. Only `outer`, `vertex` and `endloop` carry meaning here,
// keywords in any case; names after solid and endsolid are skipped.
void readStlAscii(string_view text, MeshBuilder& b) {
  TextTokens t(text, 0, 1);
  string_view tok;
  Welder w(b);
  bool in_loop = false;
  int corners = 0;
  int64_t facet = 0;
  double p[3][3];
  const auto fail = [&](const std::string& what) {
    invalid("ASCII STL line " + std::to_string(t.line()) + ": " + what);
  };
  while (t.next(&tok)) {
    if (equalsNoCase(tok, "vertex")) {
      if (!in_loop) fail("'vertex' outside 'outer loop'");
      if (corners == 3) fail("facet " + std::to_string(facet) + " has more than 3 vertices");
      for (double& x : p[corners]) {
        if (!t.next(&tok)) fail("a vertex needs 3 coordinates");
        if (!parseDouble(tok, &x)) fail(shown(tok) + " is not a number");
      }
      ++corners;
    } else if (equalsNoCase(tok, "outer")) {
      if (in_loop) fail("'outer loop' inside another");
      in_loop = true;
      corners = 0;
    } else if (equalsNoCase(tok, "endloop")) {
      if (!in_loop) fail("'endloop' without 'outer loop'");
      if (corners != 3)
        fail("facet " + std::to_string(facet) + " has " + std::to_string(corners) +
             " vertices, not 3");
      addStlTriangle(b, w, p, facet++);
      in_loop = false;
    } else if (equalsNoCase(tok, "solid") || equalsNoCase(tok, "endsolid")) {
      t.skipLine();
    }
  }
  if (in_loop) fail("the file ends inside facet " + std::to_string(facet));
}

// Binary when the size is 84 + 50 x the count (whatever the header says), else ASCII when it
// starts with "solid", else binary (truncated, or with bytes after the last triangle).
void readStl(string_view bytes, MeshBuilder& b) {
  if (binaryStlSizeMatches(bytes) || !startsWithSolid(bytes)) return readStlBinary(bytes, b);
  if (std::memchr(bytes.data(), '\0', bytes.size()) != nullptr)
    invalid(
        "the STL starts with 'solid' but is neither ASCII (it holds NUL bytes) nor a binary "
        "STL of 84 + 50 x its triangle count bytes");
  readStlAscii(bytes, b);
}

bool knownFormat(const std::string& f) {
  return f == "off" || f == "obj" || f == "ply" || f == "stl";
}

}  // namespace

std::string formatFromPath(const std::string& path) {
  std::string ext = lower(std::filesystem::path(path).extension().string());
  if (!ext.empty() && ext[0] == '.') ext.erase(0, 1);
  return knownFormat(ext) ? ext : "";
}

std::string detectFormat(const std::string& content) {
  const string_view bytes(content);
  const size_t first = bytes.find_first_not_of(" \t\r\n");
  if (first == string_view::npos) return "";
  const string_view rest = bytes.substr(first);
  if (startsWithNoCase(rest, "ply")) return "ply";
  // OFF: the first token after any '#' comment lines.
  Lines lines(rest);
  string_view line, tok;
  bool data = false;
  while (!data && lines.next(&line)) data = Tokens(stripComment(line)).next(&tok);
  bool other_dimension = false;
  if (data && parseOffMagic(tok, &other_dimension)) return "off";
  if (binaryStlSizeMatches(bytes)) return "stl";
  const bool text = std::memchr(bytes.data(), '\0', std::min<size_t>(bytes.size(), 512)) == nullptr;
  if (text && startsWithSolid(rest)) return "stl";
  const string_view head = rest.substr(0, 256);
  const auto starts = [&](string_view p) { return head.substr(0, p.size()) == p; };
  if (text && (starts("v ") || starts("v\t") || head.find("\nv ") != string_view::npos ||
               head[0] == '#' || starts("mtllib") || starts("o ") || starts("g ")))
    return "obj";
  return "";
}

Mesh readMeshFromBytes(const std::string& bytes, const std::string& format_in, ReadReport* report,
                       const ReadLimits& limits) {
  if (bytes.find_first_not_of(" \t\r\n") == std::string::npos) invalid("the mesh file is empty");
  const std::string declared = lower(format_in);
  const std::string detected = detectFormat(bytes);
  const std::string format = declared.empty() ? detected : declared;
  if (!knownFormat(format))
    invalid(declared.empty()
                ? "cannot tell the mesh format from its content; name it (off, obj, ply, stl)"
                : "unknown mesh format " + shown(format_in) + " (use off, obj, ply or stl)");
  // PLY, OFF and STL have signatures; OBJ has none, so it is named only as a hint.
  if (!declared.empty() && detected != declared && detected != "obj" && !detected.empty() &&
      !(declared == "stl" && binaryStlSizeMatches(bytes)))
    invalid("the content does not match the declared format '" + declared + "': it looks like " +
            detected);
  MeshBuilder builder(format, limits);
  try {
    if (format == "off")
      readOff(bytes, builder);
    else if (format == "obj")
      readObj(bytes, builder);
    else if (format == "ply")
      readPly(bytes, builder);
    else
      readStl(bytes, builder);
  } catch (const Error& e) {
    if (e.code() == ErrorCode::kInvalidMesh && !declared.empty() && detected == "obj" &&
        declared != "obj")
      invalid(std::string(e.what()) + " (the content looks like obj, not " + format + ")");
    throw;
  }
  return builder.finish(report);
}

Mesh readMesh(const std::string& path, ReadReport* report, const ReadLimits& limits) {
  const std::string content = readFileBytes(path, "mesh file");
  try {
    return readMeshFromBytes(content, formatFromPath(path), report, limits);
  } catch (const Error& e) {
    throw Error(e.code(), path + ": " + e.what());
  }
}

}  // namespace shape
