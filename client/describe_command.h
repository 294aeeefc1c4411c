// `shape-client describe MESH`: read a mesh, report what was repaired, its Laplace–Beltrami
// spectrum and a point signature per vertex. The logic lives here, not in main.cpp, so the
// tests run it in-process.
#pragma once

#include <iosfwd>
#include <string>

#include "command_util.h"
#include "descriptors/descriptor.h"
#include "mesh/prepare_mesh.h"
#include "spectral/eigenbasis.h"

namespace shape {

struct DescribeArgs {
  std::string mesh_path;
  EigenOptions eigen;
  DescriptorOptions descriptor;
  PrepareOptions prepare;
  std::string out_csv;   // write the #V by d descriptor matrix here when non-empty
  std::string mesh_out;  // write the prepared (repaired, decimated, unit-area) mesh here
  bool json = false;     // one JSON object on `out` instead of the text report
};

// Returns the process exit code: 0 on success, 1 when the mesh or a solver failed (the
// error, with its code name, goes to `err`).
int runDescribe(const DescribeArgs& args, std::ostream& out, std::ostream& err);

ClientCommand addDescribeCommand(CLI::App& app);

}  // namespace shape
