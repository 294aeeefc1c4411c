// The commands on stored shapes: query (rank them against a mesh or a stored id), get, list
// and delete. Exit codes: 0 success, 1 a failed call or input, 2 bad usage.
#pragma once

#include <cstdint>
#include <iosfwd>
#include <string>
#include <vector>

#include "command_util.h"

namespace shape {

struct QueryArgs {
  std::string mesh;  // a mesh file, or
  int64_t id = 0;    // a stored id
  int top_k = 10;
  bool exact = false;
  bool as_sent = false;  // a mesh: never simplified to the collection's size
  bool json = false;
};

int runQuery(Connection& server, const QueryArgs& a, std::ostream& out, std::ostream& err);
int runGet(Connection& server, int64_t id, const std::string& mesh_out, bool json,
           std::ostream& out, std::ostream& err);
int runList(Connection& server, int64_t after_id, int limit, const std::string& label, bool json,
            std::ostream& out, std::ostream& err);
int runDelete(Connection& server, const std::vector<int64_t>& ids, std::ostream& out,
              std::ostream& err);

ClientCommand addQueryCommand(CLI::App& app);
ClientCommand addGetCommand(CLI::App& app);
ClientCommand addListCommand(CLI::App& app);
ClientCommand addDeleteCommand(CLI::App& app);

}  // namespace shape
