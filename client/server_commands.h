// The commands that talk to shape-server: ingest, query, get, list, delete, train, stats and
// evaluate --server. Every call sets a deadline and a failed call prints its gRPC code and
// message. Exit codes: 0 success, 1 a failed call or input, 2 bad usage.
#pragma once

#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include "evaluate_command.h"

namespace shape {

struct ConnectionArgs {
  std::string server = "127.0.0.1:50051";
  std::string token;    // sent as "authorization: Bearer <token>" on writes
  std::string tls_ca;   // PEM file: connect with TLS, trusting these roots
  double timeout = 60;  // seconds, per call (long calls get a multiple, see each command)
};

struct IngestArgs {
  std::vector<std::string> paths;  // files or folders (searched recursively)
  std::string labels;              // labels.tsv or .cla; else a folder's own label file
  int jobs = 2;                    // parallel streams
  bool progress = true;
  bool json = false;
};

struct QueryArgs {
  std::string mesh;   // a mesh file, or
  int64_t id = 0;     // a stored id
  int top_k = 10;
  bool exact = false;
  bool json = false;
};

struct TrainArgs {
  int vocabulary_size = 0, restarts = 0;
  std::optional<int> levels;  // ISPM levels, 0 = no partitions; unset = the server's default
  std::string coding, combine, distance;
  unsigned seed = 0;
  int64_t activate_id = 0;
  bool json = false;
};

int runIngest(const ConnectionArgs& c, const IngestArgs& a, std::ostream& out, std::ostream& err);
int runQuery(const ConnectionArgs& c, const QueryArgs& a, std::ostream& out, std::ostream& err);
int runGet(const ConnectionArgs& c, int64_t id, const std::string& mesh_out, bool json,
           std::ostream& out, std::ostream& err);
int runList(const ConnectionArgs& c, int64_t after_id, int limit, const std::string& label,
            bool json, std::ostream& out, std::ostream& err);
int runDelete(const ConnectionArgs& c, const std::vector<int64_t>& ids, std::ostream& out,
              std::ostream& err);
int runTrain(const ConnectionArgs& c, const TrainArgs& a, std::ostream& out, std::ostream& err);
int runStats(const ConnectionArgs& c, bool json, std::ostream& out, std::ostream& err);
// Ingests the data set (its labels attached; already stored meshes are recognised), trains
// a vocabulary with the options' vocabulary, coding and pyramid settings, queries every shape
// by id against the whole collection and prints the same table as evaluate --local.
int runEvaluateServer(const ConnectionArgs& c, const EvaluateArgs& a, std::ostream& out,
                      std::ostream& err);

// The FSG calls on stored shapes (register --id, correspond --ids, segment --id); JSON and
// text as the local commands print them.
int runRegisterRemote(const ConnectionArgs& c, int64_t id, int vertex, int top,
                      const std::vector<double>& scales, int samples, int eigenpairs, bool json,
                      std::ostream& out, std::ostream& err);
int runCorrespondRemote(const ConnectionArgs& c, int64_t id_a, int64_t id_b, int points,
                        const std::vector<double>& scales, int samples, int eigenpairs,
                        bool json, std::ostream& out, std::ostream& err);
int runSegmentRemote(const ConnectionArgs& c, int64_t id, int k, unsigned seed,
                     double coordinate_weight, const std::vector<double>& scales, int samples,
                     int eigenpairs, bool json, std::ostream& out, std::ostream& err);

}  // namespace shape
