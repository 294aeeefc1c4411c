#include "server_commands.h"

#include <grpcpp/grpcpp.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <ostream>
#include <sstream>
#include <thread>

#include "mesh/read_mesh.h"
#include "retrieval/dataset.h"
#include "shape_retrieval.grpc.pb.h"
#include "command_util.h"
#include "util/error.h"
#include "util/file.h"
#include "util/timer.h"

namespace shape {
namespace {

namespace fs = std::filesystem;
using v1::ShapeRetrieval;
constexpr size_t kChunk = 1 << 20;

const char* codeName(grpc::StatusCode c) {
  switch (c) {
    case grpc::OK: return "OK";
    case grpc::CANCELLED: return "CANCELLED";
    case grpc::UNKNOWN: return "UNKNOWN";
    case grpc::INVALID_ARGUMENT: return "INVALID_ARGUMENT";
    case grpc::DEADLINE_EXCEEDED: return "DEADLINE_EXCEEDED";
    case grpc::NOT_FOUND: return "NOT_FOUND";
    case grpc::ALREADY_EXISTS: return "ALREADY_EXISTS";
    case grpc::PERMISSION_DENIED: return "PERMISSION_DENIED";
    case grpc::RESOURCE_EXHAUSTED: return "RESOURCE_EXHAUSTED";
    case grpc::FAILED_PRECONDITION: return "FAILED_PRECONDITION";
    case grpc::ABORTED: return "ABORTED";
    case grpc::OUT_OF_RANGE: return "OUT_OF_RANGE";
    case grpc::UNIMPLEMENTED: return "UNIMPLEMENTED";
    case grpc::INTERNAL: return "INTERNAL";
    case grpc::UNAVAILABLE: return "UNAVAILABLE";
    case grpc::DATA_LOSS: return "DATA_LOSS";
    case grpc::UNAUTHENTICATED: return "UNAUTHENTICATED";
    default: return "UNKNOWN";
  }
}

// A failed call: "error: NOT_FOUND (5): no shape with id 7".
int fail(std::ostream& err, const grpc::Status& s, const std::string& what = "") {
  err << "error: " << codeName(s.error_code()) << " (" << static_cast<int>(s.error_code())
      << "): " << (what.empty() ? "" : what + ": ") << s.error_message() << "\n";
  return 1;
}

std::string readFile(const std::string& path) {
  return readFileBytes(path, "file", ErrorCode::kNotFound);
}

class Client {
 public:
  explicit Client(const ConnectionArgs& c) : args_(c) {
    std::shared_ptr<grpc::ChannelCredentials> creds = grpc::InsecureChannelCredentials();
    if (!c.tls_ca.empty()) {
      grpc::SslCredentialsOptions ssl;
      ssl.pem_root_certs = readFile(c.tls_ca);
      creds = grpc::SslCredentials(ssl);
    }
    grpc::ChannelArguments ch;
    ch.SetMaxReceiveMessageSize(256 << 20);
    ch.SetMaxSendMessageSize(256 << 20);
    stub_ = ShapeRetrieval::NewStub(grpc::CreateCustomChannel(c.server, creds, ch));
  }
  // A context with the deadline (timeout x factor) and the token, when there is one (a server
  // with --auth all wants it on every call).
  std::unique_ptr<grpc::ClientContext> context(double factor = 1) const {
    auto ctx = std::make_unique<grpc::ClientContext>();
    ctx->set_deadline(std::chrono::system_clock::now() +
                      std::chrono::milliseconds(static_cast<int64_t>(args_.timeout * factor * 1000)));
    if (!args_.token.empty()) ctx->AddMetadata("authorization", "Bearer " + args_.token);
    return ctx;
  }
  ShapeRetrieval::Stub& stub() { return *stub_; }

 private:
  ConnectionArgs args_;
  std::unique_ptr<ShapeRetrieval::Stub> stub_;
};

nlohmann::json infoJson(const v1::ShapeInfo& s) {
  nlohmann::json j = {{"id", s.id()},
                      {"name", s.name()},
                      {"label", s.label()},
                      {"format", s.format()},
                      {"content_hash", s.content_hash()},
                      {"vertices", s.vertices()},
                      {"faces", s.faces()},
                      {"components", s.repairs().components()},
                      {"mesh_bytes", s.mesh_bytes()},
                      {"created_at", s.created_at()},
                      {"eigenpairs", s.eigenpairs()},
                      {"max_residual", s.max_residual()},
                      {"has_histogram", s.has_histogram()}};
  j["metadata"] = nlohmann::json::object();
  for (const auto& [k, v] : s.metadata()) j["metadata"][k] = v;
  return j;
}

nlohmann::json vocabularyJson(const v1::VocabularyInfo& v) {
  return {{"id", v.id()},           {"size", v.size()},       {"dimension", v.dimension()},
          {"s", v.s()},             {"samples", v.samples()}, {"inertia", v.inertia()},
          {"options", v.options()}, {"active", v.active()},   {"histograms", v.histograms()},
          {"created_at", v.created_at()}};
}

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

template <class Writer>
void writeShape(Writer* w, const std::string& name,
                const std::string& label, const std::string& bytes, bool* ok) {
  v1::IngestChunk first;
  first.mutable_header()->set_name(name);
  first.mutable_header()->set_label(label);
  first.set_data(bytes.substr(0, kChunk));
  *ok = w->Write(first);
  for (size_t off = kChunk; *ok && off < bytes.size(); off += kChunk) {
    v1::IngestChunk c;
    c.set_data(bytes.substr(off, kChunk));
    *ok = w->Write(c);
  }
}

}  // namespace

// The server refused a heavy call because every slot and queue place was taken.
static bool isBusy(const grpc::Status& s) {
  return s.error_code() == grpc::RESOURCE_EXHAUSTED &&
         s.error_message().rfind("the server is busy", 0) == 0;
}

int runIngest(const ConnectionArgs& c, const IngestArgs& a, std::ostream& out, std::ostream& err) {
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
    Client client(c);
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
            std::this_thread::sleep_for(std::chrono::milliseconds(std::min(2000, 25 << std::min(attempt, 7))));
          }
          o.reply.Clear();
          auto ctx = client.context(1);
          auto writer = client.stub().Ingest(ctx.get(), &o.reply);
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
          << " of " << files.size() << " files in " << std::fixed << std::setprecision(2)
          << seconds << " s (" << std::setprecision(1) << files.size() / std::max(seconds, 1e-9)
          << " shapes/s)\n";
      for (const Outcome& o : outcomes)
        if (!o.status.ok())
          out << "  failed " << o.file << ": " << codeName(o.status.error_code()) << ": "
              << o.status.error_message() << "\n";
    }
    return failed ? 1 : 0;
  });
}

int runQuery(const ConnectionArgs& c, const QueryArgs& a, std::ostream& out, std::ostream& err) {
  return guardCommand(err, [&]() -> int {
    Client client(c);
    v1::QueryRequest req;
    if (!a.mesh.empty()) {
      req.set_mesh(readFile(a.mesh));
      req.set_format(formatFromPath(a.mesh));
    } else {
      req.set_id(a.id);
    }
    req.set_top_k(a.top_k);
    req.set_exact(a.exact);
    v1::QueryReply reply;
    auto ctx = client.context();
    const grpc::Status s = client.stub().Query(ctx.get(), req, &reply);
    if (!s.ok()) return fail(err, s, "query");
    if (a.json) {
      nlohmann::json j = {{"matches", nlohmann::json::array()},
                          {"vocabulary_id", reply.vocabulary_id()},
                          {"candidates", reply.candidates()},
                          {"seconds", reply.seconds()}};
      for (const auto& m : reply.matches())
        j["matches"].push_back({{"id", m.id()},
                                {"name", m.name()},
                                {"label", m.label()},
                                {"distance", m.distance()},
                                {"level_distances", std::vector<double>(m.level_distances().begin(),
                                                                        m.level_distances().end())}});
      out << j.dump(2) << "\n";
      return 0;
    }
    out << std::left << std::setw(6) << "rank" << std::setw(8) << "id" << std::setw(24) << "name"
        << std::setw(16) << "label" << std::right << std::setw(12) << "distance"
        << "  levels\n";
    int rank = 1;
    for (const auto& m : reply.matches()) {
      out << std::left << std::setw(6) << rank++ << std::setw(8) << m.id() << std::setw(24)
          << m.name() << std::setw(16) << m.label() << std::right << std::fixed
          << std::setprecision(6) << std::setw(12) << m.distance() << " ";
      for (double d : m.level_distances()) out << " " << std::setprecision(4) << d;
      out << "\n";
    }
    out << reply.matches_size() << " matches, " << reply.candidates() << " scored exactly, "
        << std::setprecision(1) << reply.seconds() * 1000 << " ms (vocabulary "
        << reply.vocabulary_id() << ")\n";
    return 0;
  });
}

int runGet(const ConnectionArgs& c, int64_t id, const std::string& mesh_out, bool json,
           std::ostream& out, std::ostream& err) {
  return guardCommand(err, [&]() -> int {
    Client client(c);
    v1::GetRequest req;
    req.set_id(id);
    req.set_include_mesh(!mesh_out.empty());
    v1::ShapeInfo info;
    auto ctx = client.context();
    const grpc::Status s = client.stub().Get(ctx.get(), req, &info);
    if (!s.ok()) return fail(err, s, "get");
    if (!mesh_out.empty()) {
      std::ofstream f(mesh_out, std::ios::binary);
      f << info.mesh();
      if (!f) throw Error(ErrorCode::kIo, "cannot write '" + mesh_out + "'");
    }
    if (json) {
      out << infoJson(info).dump(2) << "\n";
    } else {
      out << "id " << info.id() << "  " << info.name() << "  label '" << info.label() << "'\n"
          << info.vertices() << " vertices, " << info.faces() << " faces, "
          << info.repairs().components() << " component(s), " << info.format() << ", "
          << info.mesh_bytes() << " bytes, hash " << info.content_hash() << "\n"
          << info.eigenpairs() << " eigenpairs (max residual " << info.max_residual() << "), "
          << (info.has_histogram() ? "histogram under the active vocabulary" : "no histogram")
          << ", stored " << info.created_at() << "\n";
      for (const auto& [k, v] : info.metadata()) out << "  " << k << " = " << v << "\n";
    }
    return 0;
  });
}

int runList(const ConnectionArgs& c, int64_t after_id, int limit, const std::string& label,
            bool json, std::ostream& out, std::ostream& err) {
  return guardCommand(err, [&]() -> int {
    Client client(c);
    nlohmann::json j = nlohmann::json::array();
    int64_t total = 0;
    int shown = 0;
    for (int64_t after = after_id;;) {
      v1::ListRequest req;
      req.set_after_id(after);
      req.set_page_size(std::min(1000, limit - shown));
      req.set_label(label);
      v1::ListReply reply;
      auto ctx = client.context();
      const grpc::Status s = client.stub().List(ctx.get(), req, &reply);
      if (!s.ok()) return fail(err, s, "list");
      total = reply.total();
      for (const auto& info : reply.shapes()) {
        if (json) j.push_back(infoJson(info));
        else
          out << std::left << std::setw(8) << info.id() << std::setw(28) << info.name()
              << std::setw(16) << info.label() << std::right << std::setw(8) << info.vertices()
              << " vertices\n";
        ++shown;
      }
      after = reply.next_after_id();
      if (after == 0 || shown >= limit) break;
    }
    if (json) out << nlohmann::json{{"shapes", j}, {"total", total}}.dump(2) << "\n";
    else out << shown << " of " << total << " shapes\n";
    return 0;
  });
}

int runDelete(const ConnectionArgs& c, const std::vector<int64_t>& ids, std::ostream& out,
              std::ostream& err) {
  return guardCommand(err, [&]() -> int {
    Client client(c);
    int failed = 0;
    for (int64_t id : ids) {
      v1::DeleteRequest req;
      req.set_id(id);
      v1::DeleteReply reply;
      auto ctx = client.context(1);
      const grpc::Status s = client.stub().Delete(ctx.get(), req, &reply);
      if (!s.ok()) {
        fail(err, s, "delete " + std::to_string(id));
        ++failed;
      } else {
        out << "deleted " << id << "\n";
      }
    }
    return failed ? 1 : 0;
  });
}

namespace {
grpc::Status train(Client& client, const TrainArgs& a, v1::TrainReply* reply) {
  v1::TrainRequest req;
  req.set_vocabulary_size(a.vocabulary_size);
  req.set_coding(a.coding);
  if (a.levels) req.set_levels(*a.levels);
  req.set_combine(a.combine);
  req.set_distance(a.distance);
  req.set_seed(a.seed);
  req.set_restarts(a.restarts);
  req.set_activate_id(a.activate_id);
  auto ctx = client.context(20);  // training takes longer than other calls
  return client.stub().TrainVocabulary(ctx.get(), req, reply);
}
}  // namespace

int runTrain(const ConnectionArgs& c, const TrainArgs& a, std::ostream& out, std::ostream& err) {
  return guardCommand(err, [&]() -> int {
    Client client(c);
    v1::TrainReply reply;
    const grpc::Status s = train(client, a, &reply);
    if (!s.ok()) return fail(err, s, "train");
    if (a.json) {
      nlohmann::json j = vocabularyJson(reply.vocabulary());
      for (const auto& [k, v] : reply.seconds()) j["seconds"][k] = v;
      out << j.dump(2) << "\n";
    } else {
      const auto& v = reply.vocabulary();
      out << "vocabulary " << v.id() << " active: " << v.size() << " words of dimension "
          << v.dimension() << ", s = " << v.s() << ", " << v.samples() << " samples, "
          << v.histograms() << " histograms\n"
          << v.options() << "\nseconds:";
      for (const auto& [k, sec] : reply.seconds()) out << " " << k << " " << std::setprecision(3) << sec;
      out << "\n";
    }
    return 0;
  });
}

int runStats(const ConnectionArgs& c, bool json, std::ostream& out, std::ostream& err) {
  return guardCommand(err, [&]() -> int {
    Client client(c);
    v1::StatsReply r;
    auto ctx = client.context();
    const grpc::Status s = client.stub().Stats(ctx.get(), v1::StatsRequest(), &r);
    if (!s.ok()) return fail(err, s, "stats");
    if (json) {
      nlohmann::json j = {{"shapes", r.shapes()},
                          {"labelled", r.labelled()},
                          {"vocabularies", r.vocabularies()},
                          {"index", r.index()},
                          {"indexed", r.indexed()},
                          {"database_bytes", r.database_bytes()},
                          {"defaults", r.defaults()},
                          {"version", r.version()},
                          {"schema_version", r.schema_version()}};
      j["active"] = r.has_active() ? vocabularyJson(r.active()) : nlohmann::json();
      out << j.dump(2) << "\n";
    } else {
      out << r.shapes() << " shapes (" << r.labelled() << " labelled), " << r.vocabularies()
          << " vocabularies, " << r.database_bytes() << " bytes on disk\n"
          << "active vocabulary: "
          << (r.has_active() ? std::to_string(r.active().id()) + " (" + r.active().options() + ")"
                             : "none (run train)")
          << "\nindex: " << r.index() << " over " << r.indexed() << " shapes\n"
          << "defaults: " << r.defaults() << "\nserver " << r.version() << ", schema "
          << r.schema_version() << "\n";
    }
    return 0;
  });
}

int runEvaluateServer(const ConnectionArgs& c, const EvaluateArgs& a, std::ostream& out,
                      std::ostream& err) {
  return guardCommand(err, [&]() -> int {
    const Dataset ds = readDataset(a.dataset, a.labels);
    const int N = static_cast<int>(ds.items.size());
    Client client(c);
    std::map<std::string, double> seconds;
    Stopwatch watch;
    auto lap = [&](const char* stage) { seconds[stage] = watch.lap(); };

    // 1. Ingest in data set order on one stream (so ids follow that order), reading the
    //    replies as they come.
    std::vector<int64_t> ids(N, 0);
    std::vector<std::string> errors;
    {
      // The server's features are fixed per database; only histogram options travel.
      v1::StatsReply before;
      auto sctx = client.context();
      if (grpc::Status s = client.stub().Stats(sctx.get(), v1::StatsRequest(), &before); !s.ok())
        return fail(err, s, "stats");
      if (before.features() != describeFeatureOptions(a.options)) {
        err << "error: the server computes features as '" << before.features()
            << "' but this evaluation asks for '" << describeFeatureOptions(a.options)
            << "'; with --server only --vocab, --coding, --levels, --combine, --distance and "
               "--seed can change\n";
        return 2;
      }
    }
    {
      auto ctx = client.context(std::max(10.0, N / 10.0));
      auto stream = client.stub().IngestBatch(ctx.get());
      ProgressBar bar(a.progress && !a.json, "ingest", N);
      std::thread reader([&] {
        v1::IngestReply r;
        for (int i = 0; i < N && stream->Read(&r); ++i) {
          if (r.code() != 0) errors.push_back(ds.items[i].name + ": " + r.error());
          else ids[i] = r.id();
          bar.step(i + 1);
        }
      });
      bool ok = true;
      for (int i = 0; i < N && ok; ++i)
        writeShape(stream.get(), ds.items[i].name, ds.classes[ds.items[i].label],
                   readFile(ds.items[i].path), &ok);
      stream->WritesDone();
      reader.join();
      const grpc::Status s = stream->Finish();
      if (!s.ok()) return fail(err, s, "ingest");
    }
    if (!errors.empty()) {
      for (const auto& e : errors) err << "error: " << e << "\n";
      return 1;
    }
    lap("ingest");

    // 2. A vocabulary with the requested options.
    TrainArgs t;
    t.vocabulary_size = a.options.vocabulary.size;
    t.coding = codingName(a.options.coding);
    t.levels = a.options.pyramid.levels;
    t.combine = combineName(a.options.pyramid.combine);
    t.distance = histogramDistanceName(a.options.pyramid.distance);
    t.seed = a.options.vocabulary.seed;
    v1::TrainReply trained;
    if (grpc::Status s = train(client, t, &trained); !s.ok()) return fail(err, s, "train");
    lap("train");

    // 3. Every shape a query (by id) against the whole collection; distances to the data
    //    set's other shapes fill the matrix the measures need.
    v1::StatsReply stats;
    {
      auto ctx = client.context();
      if (grpc::Status s = client.stub().Stats(ctx.get(), v1::StatsRequest(), &stats); !s.ok())
        return fail(err, s, "stats");
    }
    std::map<int64_t, int> row_of;
    for (int i = 0; i < N; ++i) row_of[ids[i]] = i;
    Eigen::MatrixXd D = Eigen::MatrixXd::Constant(N, N, std::numeric_limits<double>::infinity());
    ProgressBar bar(a.progress && !a.json, "query", N);
    for (int i = 0; i < N; ++i) {
      D(i, i) = 0;
      v1::QueryRequest req;
      req.set_id(ids[i]);
      req.set_top_k(static_cast<int>(std::min<int64_t>(10000, std::max<int64_t>(1, stats.shapes() - 1))));
      req.set_exact(true);
      v1::QueryReply reply;
      auto ctx = client.context();
      if (grpc::Status s = client.stub().Query(ctx.get(), req, &reply); !s.ok())
        return fail(err, s, "query " + ds.items[i].name);
      for (const auto& m : reply.matches()) {
        auto it = row_of.find(m.id());
        if (it != row_of.end()) D(i, it->second) = m.distance();
      }
      bar.step(i + 1);
    }
    lap("queries");
    std::vector<int> labels(N);
    for (int i = 0; i < N; ++i) labels[i] = ds.items[i].label;
    EvaluationView view;
    view.report = evaluateRetrieval(D, labels, ds.classes);
    lap("measures");
    double total = 0;
    for (const auto& [k, v] : seconds) total += v;
    seconds["total"] = total;
    view.title = ds.root + ": " + std::to_string(N) + " shapes, " +
                 std::to_string(ds.classes.size()) + " classes (" + ds.label_source +
                 ") through " + c.server;
    view.options = trained.vocabulary().options();
    view.shapes = N;
    view.classes = static_cast<int>(ds.classes.size());
    view.seconds = seconds;
    view.numbers = {{"vocabulary_id", trained.vocabulary().id()},
                    {"vocabulary_size", trained.vocabulary().size()},
                    {"vocabulary_s", trained.vocabulary().s()},
                    {"collection_shapes", stats.shapes()}};
    view.footer = " (vocabulary " + std::to_string(trained.vocabulary().id()) + ")";
    printEvaluation(view, a.json, a.plot_svg, out);
    return 0;
  });
}

namespace {
v1::FsgParams fsgParams(const std::vector<double>& scales, int samples, int eigenpairs) {
  v1::FsgParams p;
  for (double x : scales) p.add_scales(x);
  p.set_samples(samples);
  p.set_eigenpairs(eigenpairs);
  return p;
}
}  // namespace

int runRegisterRemote(const ConnectionArgs& c, int64_t id, int vertex, int top,
                      const std::vector<double>& scales, int samples, int eigenpairs, bool json,
                      std::ostream& out, std::ostream& err) {
  return guardCommand(err, [&]() -> int {
    Client client(c);
    v1::RegisterRequest req;
    req.set_id(id);
    req.set_vertex(vertex);
    req.set_top(top);
    *req.mutable_fsg() = fsgParams(scales, samples, eigenpairs);
    v1::RegisterReply reply;
    auto ctx = client.context(5);
    if (grpc::Status s = client.stub().Register(ctx.get(), req, &reply); !s.ok())
      return fail(err, s, "register");
    nlohmann::json j = {{"id", id}, {"vertex", vertex}, {"seconds", reply.seconds()}};
    for (const auto& sc : reply.scales()) {
      nlohmann::json list = nlohmann::json::array();
      for (int v : sc.most_similar()) list.push_back({{"vertex", v}, {"distance", sc.distances(v)}});
      j["scales"].push_back({{"scale", sc.scale()}, {"most_similar", list}});
    }
    if (json) {
      out << j.dump(2) << "\n";
    } else {
      out << "shape " << id << ": descriptor distance to vertex " << vertex << "\n";
      for (const auto& sc : j["scales"]) {
        out << "scale " << sc["scale"].get<double>() << ", most similar:";
        for (const auto& m : sc["most_similar"]) out << " " << m["vertex"].get<int>();
        out << "\n";
      }
    }
    return 0;
  });
}

int runCorrespondRemote(const ConnectionArgs& c, int64_t id_a, int64_t id_b, int points,
                        const std::vector<double>& scales, int samples, int eigenpairs,
                        bool json, std::ostream& out, std::ostream& err) {
  return guardCommand(err, [&]() -> int {
    Client client(c);
    v1::CorrespondRequest req;
    req.set_id_a(id_a);
    req.set_id_b(id_b);
    req.set_points(points);
    *req.mutable_fsg() = fsgParams(scales, samples, eigenpairs);
    v1::CorrespondReply reply;
    auto ctx = client.context(5);
    if (grpc::Status s = client.stub().Correspond(ctx.get(), req, &reply); !s.ok())
      return fail(err, s, "correspond");
    nlohmann::json j = {{"a", id_a}, {"b", id_b}, {"matches", nlohmann::json::array()}};
    for (const auto& m : reply.matches())
      j["matches"].push_back({{"a", m.a()}, {"b", m.b()}, {"distance", m.distance()}});
    if (json) {
      out << j.dump(2) << "\n";
    } else {
      out << reply.matches_size() << " points of shape " << id_a << " matched on shape " << id_b << "\n";
      for (const auto& m : reply.matches())
        out << "  " << m.a() << " -> " << m.b() << "  (" << m.distance() << ")\n";
    }
    return 0;
  });
}

int runSegmentRemote(const ConnectionArgs& c, int64_t id, int k, unsigned seed,
                     double coordinate_weight, const std::vector<double>& scales, int samples,
                     int eigenpairs, bool json, std::ostream& out, std::ostream& err) {
  return guardCommand(err, [&]() -> int {
    Client client(c);
    v1::SegmentRequest req;
    req.set_id(id);
    req.set_k(k);
    req.set_seed(seed);
    req.set_coordinate_weight(coordinate_weight);
    *req.mutable_fsg() = fsgParams(scales, samples, eigenpairs);
    v1::SegmentReply reply;
    auto ctx = client.context(5);
    if (grpc::Status s = client.stub().Segment(ctx.get(), req, &reply); !s.ok())
      return fail(err, s, "segment");
    const std::vector<int> labels(reply.labels().begin(), reply.labels().end());
    const std::vector<int> sizes(reply.sizes().begin(), reply.sizes().end());
    if (json) {
      out << nlohmann::json{{"id", id}, {"k", k}, {"labels", labels}, {"sizes", sizes}}.dump() << "\n";
    } else {
      out << "shape " << id << ": " << k << " segments of sizes";
      for (int n : sizes) out << " " << n;
      out << "\n";
    }
    return 0;
  });
}

}  // namespace shape
