// seed_fuzz_mesh_reader FOLDER: writes small valid meshes of every format and variant the
// reader knows into FOLDER, as fuzz_mesh_reader inputs (first byte: the declared format, 0
// for "detect"; each seed is written both ways). scripts/fuzz.sh runs it before fuzzing.
#include <algorithm>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

namespace {

// A unit square as two triangles (and as one quad where a format has polygons).
const double kV[4][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0.5}};
const int kF[2][3] = {{0, 1, 2}, {0, 2, 3}};

enum Format { kDetect = 0, kOff = 1, kObj = 2, kPly = 3, kStl = 4 };

int written = 0;

void seed(const std::filesystem::path& dir, const std::string& name, Format format,
          const std::string& content) {
  for (const Format f : {format, kDetect}) {
    std::ofstream o(dir / (name + (f == kDetect ? "-detect" : "")), std::ios::binary);
    o.put(static_cast<char>(f));
    o << content;
    ++written;
  }
}

std::string off(const std::string& magic, const std::string& vertex_extra,
                const std::string& face_extra, bool counts_on_header, bool quad) {
  std::string s = "# seed\n" + magic + (counts_on_header ? " " : "\n");
  s += quad ? "4 1 0\n" : "4 2 0\n";
  for (const auto& p : kV)
    s += std::to_string(p[0]) + " " + std::to_string(p[1]) + " " + std::to_string(p[2]) +
         vertex_extra + "\n";
  if (quad) return s + "4 0 1 2 3" + face_extra + "\n";
  for (const auto& f : kF)
    s += "3 " + std::to_string(f[0]) + " " + std::to_string(f[1]) + " " + std::to_string(f[2]) +
         face_extra + " # face\n";
  return s;
}

std::string obj(const std::string& corner_form, bool negative, bool quad,
                const std::string& extras) {
  std::string s = extras;
  for (const auto& p : kV)
    s += "v " + std::to_string(p[0]) + " " + std::to_string(p[1]) + " " + std::to_string(p[2]) +
         "\n";
  s += "vt 0 0\nvt 1 0\nvt 1 1\nvn 0 0 1\n";
  const auto corner = [&](int v) {
    const int i = negative ? v - 4 : v + 1;
    if (corner_form == "v/t") return std::to_string(i) + "/1";
    if (corner_form == "v//n") return std::to_string(i) + "//1";
    if (corner_form == "v/t/n") return std::to_string(i) + "/2/1";
    return std::to_string(i);
  };
  if (quad)
    return s + "f " + corner(0) + " " + corner(1) + " " + corner(2) + " " + corner(3) + "\n";
  for (const auto& f : kF)
    s += "f " + corner(f[0]) + " " + corner(f[1]) + " " + corner(f[2]) + "\n";
  return s;
}

struct Type {
  const char* name;
  int size;
  bool integer;
};

void put(std::string& s, const Type& t, double v, bool ascii, bool big_endian) {
  if (ascii) {
    s += (t.integer ? std::to_string(static_cast<int64_t>(v)) : std::to_string(v)) + " ";
    return;
  }
  unsigned char b[8] = {0};
  if (t.integer) {
    const int64_t i = static_cast<int64_t>(v);
    for (int k = 0; k < t.size; ++k) b[k] = static_cast<unsigned char>(i >> (8 * k));
  } else if (t.size == 4) {
    const float f = static_cast<float>(v);
    std::memcpy(b, &f, 4);
  } else {
    std::memcpy(b, &v, 8);
  }
  std::string bytes(reinterpret_cast<char*>(b), static_cast<size_t>(t.size));
  if (big_endian) std::reverse(bytes.begin(), bytes.end());
  s += bytes;
}

std::string ply(const std::string& encoding, const Type& coord, const Type& count,
                const Type& index, bool extras) {
  const bool ascii = encoding == "ascii", be = encoding == "binary_big_endian";
  const Type uchar{"uchar", 1, true}, flt{"float", 4, false}, i32{"int", 4, true};
  std::string s = "ply\nformat " + encoding + " 1.0\ncomment seed\n";
  if (extras) s += "obj_info extras\nelement material 1\nproperty list uchar float w\n";
  s += "element vertex 4\n";
  if (extras) s += "property uchar red\n";
  s += std::string("property ") + coord.name + " x\nproperty " + coord.name + " y\nproperty " +
       coord.name + " z\n";
  if (extras) s += "property list uchar int junk\n";
  s += std::string("element face 2\nproperty list ") + count.name + " " + index.name +
       " vertex_indices\n";
  if (extras) s += "property float quality\nelement edge 1\nproperty int a\nproperty int b\n";
  s += "end_header\n";
  if (extras) {
    put(s, uchar, 1, ascii, be);
    put(s, flt, 0.5, ascii, be);
    if (ascii) s += "\n";
  }
  for (const auto& p : kV) {
    if (extras) put(s, uchar, 255, ascii, be);
    for (const double x : p) put(s, coord, x, ascii, be);
    if (extras) {
      put(s, uchar, 1, ascii, be);
      put(s, i32, -1, ascii, be);
    }
    if (ascii) s += "\n";
  }
  for (const auto& f : kF) {
    put(s, count, 3, ascii, be);
    for (const int c : f) put(s, index, c, ascii, be);
    if (extras) put(s, flt, 1, ascii, be);
    if (ascii) s += "\n";
  }
  if (extras) {
    put(s, i32, 0, ascii, be);
    put(s, i32, 1, ascii, be);
  }
  return s;
}

std::string stlAscii() {
  std::string s = "solid seed\n";
  for (const auto& f : kF) {
    s += " facet normal 0 0 1\n  outer loop\n";
    for (const int c : f)
      s += "   vertex " + std::to_string(kV[c][0]) + " " + std::to_string(kV[c][1]) + " " +
           std::to_string(kV[c][2]) + "\n";
    s += "  endloop\n endfacet\n";
  }
  return s + "endsolid seed\n";
}

std::string stlBinary(const std::string& header) {
  std::string s = header;
  s.resize(80, '\0');
  const Type u32{"uint", 4, true}, flt{"float", 4, false}, u16{"ushort", 2, true};
  put(s, u32, 2, false, false);
  for (const auto& f : kF) {
    for (int k = 0; k < 3; ++k) put(s, flt, k == 2 ? 1 : 0, false, false);
    for (const int c : f)
      for (const double x : kV[c]) put(s, flt, x, false, false);
    put(s, u16, 0, false, false);
  }
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: seed_fuzz_mesh_reader FOLDER\n";
    return 2;
  }
  const std::filesystem::path dir(argv[1]);
  std::filesystem::create_directories(dir);

  seed(dir, "off", kOff, off("OFF", "", "", false, false));
  seed(dir, "off-header-counts", kOff, off("OFF", "", "", true, false));
  seed(dir, "off-quad", kOff, off("OFF", "", "", false, true));
  seed(dir, "coff", kOff, off("COFF", " 255 0 0 255", " 0 0 255", false, false));
  seed(dir, "noff", kOff, off("NOFF", " 0 0 1", "", false, false));
  seed(dir, "cnoff", kOff, off("CNOFF", " 0 0 1 0.5 0.5 0.5 1", " 1 0 0 1", true, false));
  seed(dir, "stoff", kOff, off("STOFF", " 0.5 0.5", "", false, true));
  seed(dir, "off-binary", kOff, "OFF BINARY\n" + std::string(12, '\0'));

  seed(dir, "obj", kObj, obj("v", false, false, ""));
  seed(dir, "obj-vt", kObj, obj("v/t", false, false, "# seed\no square\n"));
  seed(dir, "obj-vn", kObj, obj("v//n", true, false, "g group\ns off\n"));
  seed(dir, "obj-vtn", kObj, obj("v/t/n", false, true, "mtllib square.mtl\nusemtl skin\n"));
  seed(dir, "obj-negative-quad", kObj, obj("v", true, true, "l 1 2\np 1\n"));

  const Type types[] = {{"char", 1, true},   {"uchar", 1, true},  {"short", 2, true},
                        {"ushort", 2, true}, {"int", 4, true},    {"uint", 4, true},
                        {"float", 4, false}, {"double", 8, false}};
  const Type alias[] = {{"int8", 1, true},     {"uint8", 1, true},   {"int16", 2, true},
                        {"uint16", 2, true},   {"int32", 4, true},   {"uint32", 4, true},
                        {"float32", 4, false}, {"float64", 8, false}};
  const Type uchar{"uchar", 1, true}, i32{"int", 4, true};
  for (const char* encoding : {"ascii", "binary_little_endian", "binary_big_endian"}) {
    const std::string e = encoding;
    for (size_t t = 0; t < 8; ++t) {
      const Type& list = types[t].integer ? types[t] : i32;
      seed(dir, "ply-" + e + "-" + types[t].name, kPly, ply(e, types[t], uchar, list, t % 2 == 0));
      seed(dir, "ply-" + e + "-" + alias[t].name, kPly,
           ply(e, alias[t], alias[t].integer ? alias[t] : uchar, i32, t % 2 == 1));
    }
  }

  seed(dir, "stl-ascii", kStl, stlAscii());
  seed(dir, "stl-binary", kStl, stlBinary(""));
  seed(dir, "stl-binary-solid-header", kStl, stlBinary("solid seed made by a CAD program"));

  std::cout << "seed_fuzz_mesh_reader: " << written << " seeds in " << dir.string() << "\n";
  return 0;
}
