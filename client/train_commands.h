// `shape-client train` (a new vocabulary on the stored shapes, made active; or --activate a
// stored one) and `stats` (what the server stores). Exit codes: 0 success, 1 a failed call.
#pragma once

#include <grpcpp/support/status.h>

#include <cstdint>
#include <iosfwd>
#include <optional>
#include <string>

#include "command_util.h"
#include "shape_retrieval.pb.h"

namespace shape {

struct TrainArgs {
  int vocabulary_size = 0, restarts = 0;
  std::optional<int> levels;    // ISPM levels, 0 = no partitions; unset = the server's default
  std::optional<int> spectrum;  // spectrum channel terms, 0 = none; unset = the server's
  std::optional<int> geodesic;  // geodesic channel terms, 0 = none; unset = the server's
  std::string coding, combine, distance;
  unsigned seed = 0;
  int64_t activate_id = 0;
  bool json = false;
};

// The TrainVocabulary call (deadline: 20 x the timeout); unset and empty fields leave the
// server's defaults.
grpc::Status trainVocabulary(Connection& server, const TrainArgs& a, v1::TrainReply* reply);

int runTrain(Connection& server, const TrainArgs& a, std::ostream& out, std::ostream& err);
int runStats(Connection& server, bool json, std::ostream& out, std::ostream& err);

ClientCommand addTrainCommand(CLI::App& app);
ClientCommand addStatsCommand(CLI::App& app);

}  // namespace shape
