#include "ingest_command.h"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "connection.h"
#include "mesh/read_mesh.h"
#include "retrieval/dataset.h"
#include "util/error.h"
#include "util/timer.h"

namespace shape {
namespace {

namespace fs = std::filesystem;

// Mesh files under the paths (folders recursively), sorted within each folder.
std::vector<std::string> meshFiles(const std::vector<std::string>& paths) {
  std::vector<std::string> out;
  for (const std::string& p : paths) {
    if (fs::is_directory(p)) {
      std::vector<std::string> found;
      for (const auto& e : fs::recursive_directory_iterator(p))
        if (e.is_regular_file() && !formatFromPath(e.path().string()).empty())
          found.push_back(e.path().string());
      std::sort(found.begin(), found.end());
      out.insert(out.end(), found.begin(), found.end());
    } else if (fs::exists(p)) {
      out.push_back(p);
    } else {
      throw Error(ErrorCode::kNotFound, "'" + p + "' does not exist");
    }
  }
  return out;
}

}  // namespace

int runIngest(Connection& server, const IngestArgs& a, std::ostream& out, std::ostream& err) {
  return guardCommand(err, [&]() -> int {
    const std::vector<std::string> files = meshFiles(a.paths);
    if (files.empty()) {
      err << "error: no mesh files (.off .obj .ply .stl) in the given paths\n";
      return 1;
    }
    std::map<std::string, std::string> labels;
    if (!a.labels.empty()) {
      labels = readLabelMap(a.labels);
    } else {
      for (const std::string& p : a.paths)
        if (fs::is_directory(p)) {
          const std::string lf = folderLabelFile(p);
          if (lf.empty()) continue;
          for (auto& [k, v] : readLabelMap(lf)) labels.emplace(k, v);
          err << "labels from " << lf << "\n";
        }
    }
    Connection::Stub& stub = server.stub();
    std::atomic<size_t> next{0};
    std::atomic<int> done{0};
    std::mutex mutex;
    ProgressBar bar(a.progress && !a.json, "ingest", static_cast<int>(files.size()));
    struct Outcome {
      std::string file;
      grpc::Status status;
      v1::IngestReply reply;
    };
    std::vector<Outcome> outcomes(files.size());
    const Stopwatch watch;
    auto worker = [&] {
      for (size_t i; (i = next++) < files.size();) {
        Outcome& o = outcomes[i];
        o.file = files[i];
        std::string bytes;
        try {
          bytes = readFile(files[i]);
        } catch (const Error& e) {
          o.status = grpc::Status(grpc::NOT_FOUND, e.what());
        }
        // A busy server (every heavy slot and queue place taken) is retried with backoff.
        for (int attempt = 0; o.status.ok() || isBusy(o.status); ++attempt) {
          if (attempt > 0) {
            if (attempt > 40) break;
            std::this_thread::sleep_for(
                std::chrono::milliseconds(std::min(2000, 25 << std::min(attempt, 7))));
          }
          o.reply.Clear();
          auto ctx = server.context(1);
          auto writer = stub.Ingest(ctx.get(), &o.reply);
          bool ok = true;
          writeShape(writer.get(), fs::path(files[i]).filename().string(),
                     labelOfFile(labels, files[i]), bytes, &ok);
          writer->WritesDone();
          o.status = writer->Finish();
          if (!isBusy(o.status)) break;
        }
        std::lock_guard<std::mutex> lock(mutex);
        bar.step(++done);
      }
    };
    std::vector<std::thread> threads;
    for (int t = 0; t < std::max(1, a.jobs); ++t) threads.emplace_back(worker);
    for (auto& t : threads) t.join();
    const double seconds = watch.seconds();

    int stored = 0, duplicates = 0, failed = 0;
    nlohmann::json j = {{"shapes", nlohmann::json::array()}, {"failed", nlohmann::json::array()}};
    for (const Outcome& o : outcomes) {
      if (!o.status.ok()) {
        ++failed;
        j["failed"].push_back({{"file", o.file},
                               {"code", codeName(o.status.error_code())},
                               {"error", o.status.error_message()}});
        continue;
      }
      (o.reply.duplicate() ? duplicates : stored)++;
      j["shapes"].push_back({{"file", o.file},
                             {"id", o.reply.id()},
                             {"duplicate", o.reply.duplicate()},
                             {"vertices", o.reply.vertices()}});
    }
    j["stored"] = stored;
    j["duplicates"] = duplicates;
    j["seconds"] = seconds;
    j["shapes_per_second"] = files.size() / std::max(seconds, 1e-9);
    if (a.json) {
      out << j.dump(2) << "\n";
    } else {
      out << "stored " << stored << ", already stored " << duplicates << ", failed " << failed
          << " of " << files.size() << " files in " << std::fixed << std::setprecision(2) << seconds
          << " s (" << std::setprecision(1) << files.size() / std::max(seconds, 1e-9)
          << " shapes/s)\n";
      for (const Outcome& o : outcomes)
        if (!o.status.ok())
          out << "  failed " << o.file << ": " << codeName(o.status.error_code()) << ": "
              << o.status.error_message() << "\n";
    }
    return failed ? 1 : 0;
  });
}

ClientCommand addIngestCommand(CLI::App& app) {
  auto a = std::make_shared<IngestArgs>();
  CLI::App* c = app.add_subcommand("ingest", "Store meshes (files or folders) in the server");
  c->add_option("PATH", a->paths, "Mesh files or folders (searched recursively)")->required();
  c->add_option("--labels", a->labels,
                "labels.tsv or .cla giving class labels (default: a folder's own)");
  c->add_option("--jobs", a->jobs, "Parallel uploads")
      ->default_val(a->jobs)
      ->check(CLI::Range(1, 64));
  c->add_flag("--json", a->json, "Print one JSON object");
  return {c, [a](Connection& server) { return runIngest(server, *a, std::cout, std::cerr); }};
}

}  // namespace shape
