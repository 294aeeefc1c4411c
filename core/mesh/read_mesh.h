// Reading meshes from files or bytes: OFF, OBJ, PLY and STL, ASCII and binary (SPEC §1).
// Polygons are fan-triangulated. The result is NOT validated or repaired: call repairMesh()
// (repair_mesh.h) or prepareMesh() (prepare_mesh.h) next.
//
// The parsers are the project's own and are safe on untrusted bytes: for any input they
// return a mesh or throw shape::Error, never touch the file system (an OBJ `mtllib` is
// ignored), take no lock, run in time linear in the input, and allocate at most a bound
// proportional to the input size: every count a header announces is checked against the
// limits and against the bytes present before anything is allocated for it.
#pragma once

#include <cstdint>
#include <string>

#include "mesh/mesh.h"

namespace shape {

struct ReadReport {
  std::string format;                // "off", "obj", "ply" or "stl"
  int polygons_triangulated = 0;     // faces with more than 3 corners split into triangles
  int degenerate_faces_dropped = 0;  // faces dropped for fewer than 3 distinct corners
};

// What a reader accepts; more is Error(kResourceExhausted), raised from a header's counts
// before the body is parsed, or from running counts in formats without a header (OBJ, STL).
// Values above 2^31 - 1 act as 2^31 - 1: Mesh holds int indices.
struct ReadLimits {
  int64_t max_vertices = 100'000'000;  // vertices as stored in the file (before any repair)
  int64_t max_faces = 200'000'000;     // triangles, after splitting polygons
};

// Format from a file name's extension ("off", "obj", "ply", "stl"), or "" when unknown.
std::string formatFromPath(const std::string& path);

// Format from the content, or "" when it cannot be told: "ply" and "off" by their magic word
// (OFF after any '#' comment lines), "stl" for a binary STL whose size is 84 + 50 x its
// triangle count (even when its header starts with "solid") or a text starting with "solid",
// "obj" for a text that looks like OBJ statements.
std::string detectFormat(const std::string& bytes);

// Reads a mesh from its file content; format "" means detect it. Throws Error(kInvalidMesh)
// when the bytes are empty, of an unknown format or of another format than the one declared,
// malformed or truncated (the message names the count, line, byte offset, face or index),
// or hold a non-finite coordinate; Error(kResourceExhausted) above `limits`.
//
// Vertices keep the file's order (STL: corners at identical positions are welded, in
// first-seen order). Faces with fewer than 3 distinct corners are dropped (OBJ first drops
// the repeated corners, as OpenMesh did); a triangle whose directed edge a->b is already
// used by an earlier kept triangle is dropped (OpenMesh's "complex edge" rule: a halfedge
// carries one face). Coordinates are exact: text is parsed as double, except that PLY
// properties declared float and binary STL hold float values.
Mesh readMeshFromBytes(const std::string& bytes, const std::string& format,
                       ReadReport* report = nullptr, const ReadLimits& limits = {});

// Reads a mesh file (format from the extension, else from the content). Throws Error(kIo)
// when the file cannot be opened; otherwise as readMeshFromBytes, the message prefixed with
// the path.
Mesh readMesh(const std::string& path, ReadReport* report = nullptr, const ReadLimits& limits = {});

}  // namespace shape
