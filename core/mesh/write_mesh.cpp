#include "mesh/write_mesh.h"

#include <fstream>

#include "mesh/read_mesh.h"
#include "util/error.h"

namespace shape {

void writeMesh(const std::string& path, const Mesh& mesh,
               const Eigen::Matrix<unsigned char, Eigen::Dynamic, 3>* colors) {
  const std::string format = formatFromPath(path);
  if (format != "obj" && format != "off" && format != "ply")
    throw Error(ErrorCode::kInvalidArgument,
                "cannot write '" + path + "': use a .obj, .off or .ply file name");
  std::ofstream o(path);
  if (!o) throw Error(ErrorCode::kIo, "cannot write '" + path + "'");
  o.precision(17);
  const int nv = mesh.numVertices(), nf = mesh.numFaces();
  if (format == "obj") {
    for (int v = 0; v < nv; ++v)
      o << "v " << mesh.V(v, 0) << ' ' << mesh.V(v, 1) << ' ' << mesh.V(v, 2) << '\n';
    for (int f = 0; f < nf; ++f)
      o << "f " << mesh.F(f, 0) + 1 << ' ' << mesh.F(f, 1) + 1 << ' ' << mesh.F(f, 2) + 1 << '\n';
  } else if (format == "off") {
    o << "OFF\n" << nv << ' ' << nf << " 0\n";
    for (int v = 0; v < nv; ++v)
      o << mesh.V(v, 0) << ' ' << mesh.V(v, 1) << ' ' << mesh.V(v, 2) << '\n';
    for (int f = 0; f < nf; ++f)
      o << "3 " << mesh.F(f, 0) << ' ' << mesh.F(f, 1) << ' ' << mesh.F(f, 2) << '\n';
  } else {
    const bool rgb = colors && colors->rows() == nv;
    o << "ply\nformat ascii 1.0\nelement vertex " << nv
      << "\nproperty double x\nproperty double y\nproperty double z\n";
    if (rgb) o << "property uchar red\nproperty uchar green\nproperty uchar blue\n";
    o << "element face " << nf << "\nproperty list uchar int vertex_indices\nend_header\n";
    for (int v = 0; v < nv; ++v) {
      o << mesh.V(v, 0) << ' ' << mesh.V(v, 1) << ' ' << mesh.V(v, 2);
      if (rgb)
        o << ' ' << int((*colors)(v, 0)) << ' ' << int((*colors)(v, 1)) << ' '
          << int((*colors)(v, 2));
      o << '\n';
    }
    for (int f = 0; f < nf; ++f)
      o << "3 " << mesh.F(f, 0) << ' ' << mesh.F(f, 1) << ' ' << mesh.F(f, 2) << '\n';
  }
  if (!o) throw Error(ErrorCode::kIo, "writing '" + path + "' failed");
}

}  // namespace shape
