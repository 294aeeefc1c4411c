// `shape-client ingest PATH...`: store mesh files (folders searched recursively) in the
// server, a folder's own label file labelling its meshes. A busy server is retried with
// backoff. Exit code 0 when every file was stored (or already was), 1 otherwise.
#pragma once

#include <iosfwd>
#include <string>
#include <vector>

#include "command_util.h"

namespace shape {

struct IngestArgs {
  std::vector<std::string> paths;  // files or folders (searched recursively)
  std::string labels;              // labels.tsv or .cla; else a folder's own label file
  int jobs = 2;                    // parallel streams
  bool progress = true;
  bool json = false;
};

int runIngest(Connection& server, const IngestArgs& a, std::ostream& out, std::ostream& err);

ClientCommand addIngestCommand(CLI::App& app);

}  // namespace shape
