// Extraction workers on loopback: the real shape-server binary as a primary (--workers) and
// as workers (--role worker), driven through the stubs and the shape-client binary. A worker
// killed or stopped during a bulk ingest loses nothing; features, histograms and the SHREC'11
// table through workers equal those of a primary that extracts in process, bit for bit.
#include <fcntl.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <future>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "extraction_codec.h"
#include "mesh/read_mesh.h"
#include "retrieval/features.h"
#include "server_util.h"
#include "shape_retrieval.grpc.pb.h"
#include "store/store.h"
#include "test_util.h"

extern char** environ;

namespace shape {
namespace {

using namespace shape::test;
namespace fs = std::filesystem;

// shape-server --role worker on a free loopback port, killed with the test.
class WorkerProcess {
 public:
  WorkerProcess(const std::string& prefix, std::vector<std::string> extra = {}) : prefix_(prefix) {
    const std::string port_file = prefix + ".port";
    std::remove(port_file.c_str());
    std::vector<std::string> args = {SHAPE_SERVER_BINARY, "--role",      "worker",
                                     "--listen",          "127.0.0.1:0", "--port-file",
                                     port_file,           "--grace",     "5"};
    args.insert(args.end(), extra.begin(), extra.end());
    pid_ = spawnLogged(args, prefix + ".log");
    if (pid_ <= 0) return;
    for (int i = 0; i < 600 && port_ == 0; ++i) {
      std::ifstream f(port_file);
      if (f >> port_ && port_ > 0) break;
      port_ = 0;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    channel_ = grpc::CreateChannel(address(), grpc::InsecureChannelCredentials());
    stub_ = v1::ShapeExtraction::NewStub(channel_);
  }
  ~WorkerProcess() { kill9(); }
  void kill9() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
    pid_ = -1;
  }
  void stop() { ::kill(pid_, SIGSTOP); }
  // SIGTERM and wait; the exit code (-1 when killed by a signal).
  int terminate() {
    ::kill(pid_, SIGTERM);
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  // The extractions a terminated worker logged it answered; -1 when the log does not say.
  int64_t servedExtractions() const {
    const std::string text = log(), mark = "stopped after ";
    const size_t at = text.rfind(mark);
    return at == std::string::npos ? -1 : std::stoll(text.substr(at + mark.size()));
  }
  void resume() { ::kill(pid_, SIGCONT); }
  bool started() const { return port_ > 0; }
  std::string address() const { return "127.0.0.1:" + std::to_string(port_); }
  std::string log() const { return readAll(prefix_ + ".log"); }
  std::shared_ptr<grpc::Channel> channel() { return channel_; }
  v1::ShapeExtraction::Stub& stub() { return *stub_; }

 private:
  std::string prefix_;
  pid_t pid_ = -1;
  int port_ = 0;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::ShapeExtraction::Stub> stub_;
};

std::string ipv4Target(const std::vector<const WorkerProcess*>& workers) {
  std::string t = "ipv4:";
  for (size_t i = 0; i < workers.size(); ++i) t += (i ? "," : "") + workers[i]->address();
  return t;
}

// Every stored shape's features by name, from a stopped server's database.
std::map<std::string, ShapeFeatures> featuresByName(const std::string& db) {
  Store store(db);
  std::map<int64_t, std::string> names;
  for (const ShapeRecord& r : store.catalog()) names[r.id] = r.name;
  std::map<std::string, ShapeFeatures> out;
  for (auto& [id, f] : store.loadFeatures()) out[names.at(id)] = std::move(f);
  return out;
}

// Every stored histogram under the active vocabulary, by name.
std::map<std::string, Eigen::VectorXd> histogramsByName(const std::string& db) {
  Store store(db);
  std::map<int64_t, std::string> names;
  for (const ShapeRecord& r : store.catalog()) names[r.id] = r.name;
  std::map<std::string, Eigen::VectorXd> out;
  const auto active = store.activeVocabulary();
  if (!active) return out;
  for (auto& [id, h] : store.histograms(active->id)) out[names.at(id)] = std::move(h);
  return out;
}

template <class M>
bool sameBytes(const M& a, const M& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         (a.size() == 0 ||
          std::memcmp(a.data(), b.data(), sizeof(double) * static_cast<size_t>(a.size())) == 0);
}

void expectSameFeatures(const ShapeFeatures& a, const ShapeFeatures& b, const std::string& name) {
  EXPECT_TRUE(sameBytes(a.eigenvalues, b.eigenvalues)) << name;
  EXPECT_TRUE(sameBytes(a.phi2, b.phi2)) << name;
  EXPECT_TRUE(sameBytes(a.mass, b.mass)) << name;
  EXPECT_TRUE(sameBytes(a.descriptor, b.descriptor)) << name;
  EXPECT_TRUE(sameBytes(a.vectors, b.vectors)) << name;
  EXPECT_EQ(std::memcmp(&a.max_residual, &b.max_residual, sizeof(double)), 0) << name;
}

TEST(WorkerCodec, RoundTripIsBitExactAndChecked) {
  RetrievalOptions options;
  const std::string bytes = torusOff(20, 30);
  const ShapeExtraction x = extractShape(bytes, "off", "t.off", options, {}, true);
  const v1::ExtractSummary s = extractionSummary(x);
  const std::string data = extractionData(x);
  EXPECT_EQ(static_cast<int64_t>(data.size()), s.data_bytes());
  const ShapeExtraction y = decodeExtraction(s, data, 250000);
  expectSameFeatures(x.features, y.features, "torus");
  EXPECT_EQ(y.vertices, x.vertices);
  EXPECT_EQ(y.faces, x.faces);
  EXPECT_EQ(y.format, "off");
  EXPECT_EQ(y.repairs.components, 1);
  // A reply that disagrees with its summary, or breaks the primary's bounds, is refused.
  EXPECT_THROW(decodeExtraction(s, data.substr(8), 250000), Error);
  EXPECT_THROW(decodeExtraction(s, data, x.vertices - 1), Error);
  v1::ExtractSummary lying = s;
  lying.set_data_bytes(s.data_bytes() + 8);
  EXPECT_THROW(decodeExtraction(lying, data + std::string(8, '\0'), 250000), Error);
}

// One Extract call on worker `w`: the mesh as one chunk, the default channels, `features`.
grpc::Status extractOn(WorkerProcess& w, const std::string& token, const std::string& features,
                       const std::string& mesh, v1::ExtractSummary* summary) {
  auto c = ctx(token);
  auto stream = w.stub().Extract(c.get());
  v1::ExtractChunk chunk;
  chunk.mutable_header()->set_name("t.off");
  chunk.mutable_options()->set_channels(descriptorChannelsName(RetrievalOptions()));
  chunk.mutable_options()->set_features(features);
  chunk.set_data(mesh);
  stream->Write(chunk);
  stream->WritesDone();
  v1::ExtractReply reply;
  int64_t bytes = 0;
  while (stream->Read(&reply)) {
    if (reply.has_summary()) *summary = reply.summary();
    bytes += static_cast<int64_t>(reply.data().size());
  }
  grpc::Status s = stream->Finish();
  if (s.ok()) {
    EXPECT_EQ(bytes, summary->data_bytes());
  }
  return s;
}

TEST(Workers, WorkerChecksTokenOptionsAndServesHealth) {
  TempDir dir("worker-checks");
  writeText(dir.file("token"), "s3cret-token\n");
  WorkerProcess w(dir.file("w"), {"--token-file", dir.file("token"), "--max-vertices", "500"});
  ASSERT_TRUE(w.started()) << w.log();
  EXPECT_EQ(healthStatus(w.channel()), std::string("\x08\x01", 2));
  const std::string features = describeFeatureOptions(RetrievalOptions());
  const std::string small = torusOff(12, 16), large = torusOff(30, 40);
  v1::ExtractSummary summary;
  EXPECT_EQ(extractOn(w, "", features, small, &summary).error_code(), grpc::UNAUTHENTICATED);
  EXPECT_EQ(extractOn(w, "wrong", features, small, &summary).error_code(), grpc::UNAUTHENTICATED);
  EXPECT_EQ(extractOn(w, "s3cret-token", "faces=0 k=1", small, &summary).error_code(),
            grpc::FAILED_PRECONDITION);
  EXPECT_EQ(extractOn(w, "s3cret-token", features, "OFF\n1 0 0\n", &summary).error_code(),
            grpc::INVALID_ARGUMENT);
  EXPECT_EQ(extractOn(w, "s3cret-token", features, large, &summary).error_code(),
            grpc::RESOURCE_EXHAUSTED);
  const grpc::Status ok = extractOn(w, "s3cret-token", features, small, &summary);
  ASSERT_TRUE(ok.ok()) << ok.error_message();
  EXPECT_EQ(summary.vertices(), 12 * 16);
  EXPECT_EQ(summary.format(), "off");
}

// A worker started without feature flags computes the features each primary asks for (a
// database made with other options, --faces on the primary); one given a feature flag keeps
// to its own.
TEST(Workers, AWorkerWithoutFeatureFlagsComputesThePrimarysFeatures) {
  TempDir dir("worker-follows");
  RetrievalOptions decimated;
  decimated.prepare.target_faces = 120;
  const std::string features = describeFeatureOptions(decimated);
  const std::string mesh = torusOff(12, 16);  // 384 faces
  WorkerProcess follows(dir.file("f"));
  ASSERT_TRUE(follows.started()) << follows.log();
  v1::ExtractSummary summary;
  const grpc::Status ok = extractOn(follows, "", features, mesh, &summary);
  ASSERT_TRUE(ok.ok()) << ok.error_message();
  EXPECT_LE(summary.faces(), 120);
  EXPECT_EQ(summary.vertices() * 2, summary.faces());  // still a torus
  // Out of the command lines' bounds, or not a description: refused, computing nothing.
  for (const std::string& bad :
       {std::string("faces=0 k=1"), describeFeatureOptions(RetrievalOptions()) + " colour=red"})
    EXPECT_EQ(extractOn(follows, "", bad, mesh, &summary).error_code(), grpc::FAILED_PRECONDITION)
        << bad;
  WorkerProcess own(dir.file("o"), {"--k-fraction", "0.12"});
  ASSERT_TRUE(own.started()) << own.log();
  EXPECT_EQ(extractOn(own, "", features, mesh, &summary).error_code(), grpc::FAILED_PRECONDITION);
  EXPECT_TRUE(extractOn(own, "", describeFeatureOptions(RetrievalOptions()), mesh, &summary).ok());
}

// A primary without workers and one with two give the same features, histograms and SHREC'11
// table (every shape a query against all others), bit for bit.
TEST(Workers, FeaturesAndShrec11TableEqualInProcess) {
  const fs::path data = unpackedDataset("shrec11-simplified");
  if (data.empty()) GTEST_SKIP() << "../shared/data/shrec11-simplified is absent";
  TempDir dir("worker-shrec11");
  // Ten of the 30 classes (200 meshes of 250 vertices) keep the test near a minute on two
  // busy cores; every mesh of those classes is used.
  std::map<std::string, std::string> labels;
  {
    std::ifstream in(data / "labels.tsv");
    std::string file, label;
    std::set<std::string> classes;
    while (in >> file >> label) {
      if (!classes.count(label) && classes.size() >= 10) continue;
      classes.insert(label);
      labels[file] = label;
    }
  }
  fs::create_directories(dir.path() / "set");
  {
    std::ofstream tsv(dir.file("set/labels.tsv"));
    for (const auto& [file, label] : labels) {
      fs::copy_file(data / "meshes" / file, dir.path() / "set" / file);
      tsv << file << "\t" << label << "\n";
    }
  }
  ASSERT_EQ(labels.size(), 200u);
  WorkerProcess w1(dir.file("w1")), w2(dir.file("w2"));
  ASSERT_TRUE(w1.started() && w2.started()) << w1.log() << w2.log();
  const std::string db_local = dir.file("local.db"), db_remote = dir.file("remote.db");
  v1::EvaluateReply local, remote;
  {
    ServerProcess a(db_local);
    ServerProcess b(db_remote, {"--workers", ipv4Target({&w1, &w2})});
    // One shape at a time: ids in the same order on both, so the trainings sample alike.
    std::string out;
    for (ServerProcess* s : {&a, &b}) {
      ASSERT_EQ(runClient("--server " + s->address() + " ingest --jobs 1 " + dir.file("set"), &out),
                0)
          << out;
      EXPECT_NE(out.find("stored 200,"), std::string::npos) << out;
      v1::TrainReply tr;
      ASSERT_TRUE(train(s->stub(), 32, &tr).ok());
    }
    for (auto [s, reply] : {std::pair{&a, &local}, std::pair{&b, &remote}}) {
      auto c = ctx("", 300);
      ASSERT_TRUE(s->stub().Evaluate(c.get(), v1::EvaluateRequest(), reply).ok());
    }
    // Queries by mesh (five meshes of classes not stored, and one of them split into four
    // times the faces, which is simplified to the collection's 500 first) rank alike, the
    // remote one with features a worker made.
    std::vector<fs::path> queries;
    for (const auto& e : fs::directory_iterator(data / "meshes"))
      if (!labels.count(e.path().filename().string()) && queries.size() < 5)
        queries.push_back(e.path());
    ASSERT_EQ(queries.size(), 5u);
    queries.push_back(dir.file("finer.off"));
    writeText(queries.back().string(), offBytes(subdivided(readMesh(queries[0].string()))));
    for (const fs::path& q : queries) {
      v1::QueryRequest mq;
      mq.set_mesh(readAll(q.string()));
      mq.set_top_k(10);
      v1::QueryReply ra, rb;
      auto ca = ctx(), cb = ctx();
      const grpc::Status sa = a.stub().Query(ca.get(), mq, &ra),
                         sb = b.stub().Query(cb.get(), mq, &rb);
      ASSERT_TRUE(sa.ok()) << sa.error_message();
      ASSERT_TRUE(sb.ok()) << sb.error_message() << b.log();
      ra.clear_seconds();
      rb.clear_seconds();
      ASSERT_EQ(ra.matches_size(), 10);
      EXPECT_EQ(ra.SerializeAsString(), rb.SerializeAsString()) << q;
      const bool finer = q == queries.back();
      EXPECT_EQ(ra.query_simplified_from(), finer ? 2000 : 0) << q;
      EXPECT_LE(ra.query_faces(), 500) << q;
    }
    // A broken mesh is refused alike, with the worker's code.
    v1::QueryRequest broken;
    broken.set_mesh("OFF\n3 1 0\n0 0 0\n1 0 0\n");
    v1::QueryReply none;
    auto ca = ctx(), cb = ctx();
    EXPECT_EQ(a.stub().Query(ca.get(), broken, &none).error_code(), grpc::INVALID_ARGUMENT);
    EXPECT_EQ(b.stub().Query(cb.get(), broken, &none).error_code(), grpc::INVALID_ARGUMENT);
    EXPECT_NE(b.log().find("extraction (ingest, query by mesh) goes to the workers"),
              std::string::npos);
    EXPECT_EQ(a.stop(), 0);
    EXPECT_EQ(b.stop(), 0);
  }
  // The workers made every stored shape's features and the six queries' (the broken mesh
  // is no answered extraction).
  EXPECT_EQ(w1.terminate(), 0);
  EXPECT_EQ(w2.terminate(), 0);
  EXPECT_EQ(w1.servedExtractions() + w2.servedExtractions(), 206) << w1.log() << w2.log();
  EXPECT_EQ(remote.shapes(), 200);
  local.clear_seconds();
  remote.clear_seconds();
  EXPECT_EQ(local.SerializeAsString(), remote.SerializeAsString())
      << "local " << local.overall().ShortDebugString() << "\nremote "
      << remote.overall().ShortDebugString();
  EXPECT_GT(local.overall().nn(), 0.5);  // a working retrieval, not two equal failures
  const auto fa = featuresByName(db_local), fb = featuresByName(db_remote);
  ASSERT_EQ(fa.size(), 200u);
  ASSERT_EQ(fb.size(), 200u);
  for (const auto& [name, f] : fa) expectSameFeatures(f, fb.at(name), name);
  const auto ha = histogramsByName(db_local), hb = histogramsByName(db_remote);
  ASSERT_EQ(ha.size(), 200u);
  for (const auto& [name, h] : ha) EXPECT_TRUE(sameBytes(h, hb.at(name))) << name;
}

// One worker killed -9 while a bulk ingest runs on two: every shape is stored, once.
TEST(Workers, KillingAWorkerDuringBulkIngestLosesNothing) {
  TempDir dir("worker-kill");
  writeText(dir.file("token"), "kill-test-token\n");
  const int count = 30;
  fs::create_directories(dir.path() / "set");
  for (int i = 0; i < count; ++i)
    writeText(dir.file("set/torus" + std::to_string(100 + i) + ".off"), torusOff(30 + i, 40));
  const std::vector<std::string> token = {"--token-file", dir.file("token")};
  WorkerProcess w1(dir.file("w1"), token), w2(dir.file("w2"), token);
  ASSERT_TRUE(w1.started() && w2.started()) << w1.log() << w2.log();
  std::vector<std::string> flags = {"--workers", ipv4Target({&w1, &w2}), "--worker-timeout", "60"};
  flags.insert(flags.end(), token.begin(), token.end());
  ServerProcess primary(dir.file("p.db"), flags);
  auto ingest = std::async(std::launch::async, [&] {
    std::string out;
    const int rc =
        runClient("--server " + primary.address() +
                      " --token kill-test-token ingest --jobs 4 --json " + dir.file("set"),
                  &out);
    return std::make_pair(rc, out);
  });
  // Kill a worker once the ingest is well under way (some shapes stored, more in flight).
  const auto start = std::chrono::steady_clock::now();
  while (stats(primary.stub()).shapes() < 4 &&
         std::chrono::steady_clock::now() - start < std::chrono::seconds(120))
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  const int64_t before_kill = stats(primary.stub()).shapes();
  w1.kill9();
  const auto [rc, out] = ingest.get();
  std::cerr << "shapes stored when worker 1 was killed: " << before_kill << " of " << count << "\n";
  ASSERT_EQ(rc, 0) << out << primary.log();
  const auto j = nlohmann::json::parse(out);
  EXPECT_EQ(j["stored"], count);
  EXPECT_EQ(j["failed"].size(), 0u);
  EXPECT_LT(before_kill, count) << "the kill came after the ingest: the test proves nothing";
  EXPECT_EQ(stats(primary.stub()).shapes(), count);
  // Each stored once: 30 records with 30 distinct names.
  v1::ListRequest req;
  req.set_page_size(1000);
  v1::ListReply list;
  auto c = ctx();
  ASSERT_TRUE(primary.stub().List(c.get(), req, &list).ok());
  std::set<std::string> names;
  for (const auto& s : list.shapes()) names.insert(s.name());
  EXPECT_EQ(list.shapes_size(), count);
  EXPECT_EQ(names.size(), static_cast<size_t>(count));
  // The calls cut off by the kill were retried on the other worker.
  std::cerr << "primary log:\n" << primary.log();
}

// A worker that is down (its port closed) or hung (SIGSTOP) is skipped: the ingest ends with
// every shape stored, the hung one costing at most one --worker-timeout per shape it held.
TEST(Workers, DownOrSlowWorkerIsSkipped) {
  TempDir dir("worker-skip");
  const int count = 12;
  fs::create_directories(dir.path() / "set");
  for (int i = 0; i < count; ++i)
    writeText(dir.file("set/torus" + std::to_string(100 + i) + ".off"), torusOff(20 + i, 24));
  WorkerProcess good(dir.file("good")), hung(dir.file("hung")), dead(dir.file("dead"));
  ASSERT_TRUE(good.started() && hung.started() && dead.started());
  const std::string target = ipv4Target({&good, &hung, &dead});
  dead.kill9();
  ServerProcess primary(dir.file("p.db"), {"--workers", target, "--worker-timeout", "3"});
  // Let the primary connect to the hung one first, so that calls are routed to it.
  v1::IngestReply r;
  ASSERT_TRUE(ingest(primary.stub(), "warm.off", torusOff(10, 14), "", &r).ok());
  hung.stop();
  const auto start = std::chrono::steady_clock::now();
  std::string out;
  const int rc =
      runClient("--server " + primary.address() + " ingest --jobs 3 " + dir.file("set"), &out);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  hung.resume();
  ASSERT_EQ(rc, 0) << out << primary.log();
  EXPECT_NE(out.find("stored " + std::to_string(count) + ","), std::string::npos) << out;
  EXPECT_EQ(stats(primary.stub()).shapes(), count + 1);
  // Each shape waits on the hung worker at most once per try (3 s), never forever.
  EXPECT_LT(seconds, 90) << primary.log();
  // Shapes did go to the hung worker (and were retried elsewhere): the skip was exercised.
  EXPECT_NE(primary.log().find("failed on a worker"), std::string::npos) << primary.log();
  std::cerr << "ingest with one worker hung and one down: " << seconds << " s\n";
  // The good worker answered every shape of the set (and perhaps the warm-up one).
  ASSERT_EQ(good.terminate(), 0) << good.log();
  EXPECT_GE(good.servedExtractions(), count) << good.log();
  EXPECT_LE(good.servedExtractions(), count + 1) << good.log();
}

// One IngestBatch stream through two workers: several shapes in flight, replies in order,
// a bad mesh answered in its place without stopping the batch.
TEST(Workers, BatchStreamKeepsOrderWithShapesInFlight) {
  TempDir dir("worker-batch");
  WorkerProcess w1(dir.file("w1")), w2(dir.file("w2"));
  ASSERT_TRUE(w1.started() && w2.started());
  ServerProcess primary(dir.file("p.db"),
                        {"--workers", ipv4Target({&w1, &w2}), "--worker-calls", "4"});
  auto c = ctx("", 300);
  auto stream = primary.stub().IngestBatch(c.get());
  std::vector<std::string> names;
  for (int i = 0; i < 8; ++i) {
    v1::IngestChunk chunk;
    names.push_back("b" + std::to_string(i) + ".off");
    chunk.mutable_header()->set_name(names.back());
    chunk.set_data(i == 3 ? std::string("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")
                          : torusOff(16 + i, 20));
    ASSERT_TRUE(stream->Write(chunk));
  }
  stream->WritesDone();
  v1::IngestReply reply;
  std::vector<v1::IngestReply> replies;
  while (stream->Read(&reply)) replies.push_back(reply);
  const grpc::Status s = stream->Finish();
  ASSERT_TRUE(s.ok()) << s.error_message();
  ASSERT_EQ(replies.size(), names.size());
  for (size_t i = 0; i < names.size(); ++i) {
    EXPECT_EQ(replies[i].name(), names[i]);
    if (i == 3) {
      EXPECT_EQ(replies[i].code(), grpc::INVALID_ARGUMENT) << replies[i].error();
    } else {
      EXPECT_EQ(replies[i].code(), 0) << replies[i].error();
      EXPECT_EQ(replies[i].vertices(), (16 + static_cast<int>(i)) * 20);
    }
  }
  EXPECT_EQ(stats(primary.stub()).shapes(), 7);
}

}  // namespace
}  // namespace shape
