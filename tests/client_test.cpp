// The client's server commands against a gmock stub of the generated StubInterface: the
// requests they send, what they print, their exit codes, the busy retry of ingest and the
// flags that reach the requests. No server runs.
#include <gmock/gmock.h>
#include <grpcpp/test/client_context_test_peer.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "connection.h"
#include "ingest_command.h"
#include "records_commands.h"
#include "shape_retrieval_mock.grpc.pb.h"
#include "train_commands.h"

namespace shape {
namespace {

namespace fs = std::filesystem;
using ::testing::_;
using ::testing::DoAll;
using ::testing::Invoke;
using ::testing::Return;
using ::testing::SaveArg;
using ::testing::SetArgPointee;

// An ingest stream that keeps what the command writes and ends with `status` (filling the
// reply with `reply` when it is OK).
class FakeIngestWriter : public grpc::ClientWriterInterface<v1::IngestChunk> {
 public:
  FakeIngestWriter(std::vector<v1::IngestChunk>* written, v1::IngestReply* response,
                   grpc::Status status, v1::IngestReply reply)
      : written_(written), response_(response), status_(std::move(status)), reply_(reply) {}
  using grpc::ClientWriterInterface<v1::IngestChunk>::Write;
  bool Write(const v1::IngestChunk& chunk, grpc::WriteOptions) override {
    written_->push_back(chunk);
    return true;
  }
  bool WritesDone() override { return true; }
  grpc::Status Finish() override {
    if (status_.ok()) *response_ = reply_;
    return status_;
  }

 private:
  std::vector<v1::IngestChunk>* written_;
  v1::IngestReply* response_;
  grpc::Status status_;
  v1::IngestReply reply_;
};

ConnectionArgs fakeServer() {
  ConnectionArgs args;
  args.server = "fake:1";
  args.timeout = 2;
  args.token = "s3cret";
  return args;
}

class ClientTest : public ::testing::Test {
 protected:
  ClientTest() : dir_(fs::temp_directory_path() / ("client_test_" + std::to_string(getpid()))) {
    fs::create_directories(dir_);
  }
  ~ClientTest() override { fs::remove_all(dir_); }

  std::string write(const std::string& name, const std::string& text) {
    const std::string path = (dir_ / name).string();
    std::ofstream(path, std::ios::binary) << text;
    return path;
  }

  // A registered command parsed from `argv` (after the program name) and run on the fake.
  int runCli(ClientCommand (*add)(CLI::App&), std::vector<std::string> argv, std::string* out,
             std::string* err) {
    CLI::App app;
    const ClientCommand command = add(app);
    std::reverse(argv.begin(), argv.end());  // CLI11 takes them last first
    app.parse(argv);
    EXPECT_TRUE(command.app->parsed());
    ::testing::internal::CaptureStdout();
    ::testing::internal::CaptureStderr();
    const int code = command.run(server_);
    *out = ::testing::internal::GetCapturedStdout();
    *err = ::testing::internal::GetCapturedStderr();
    return code;
  }

  fs::path dir_;
  v1::MockShapeRetrievalStub stub_;
  Connection server_{fakeServer(), stub_};
  std::ostringstream out_, err_;
};

v1::IngestReply ingested(int64_t id, int vertices, bool duplicate = false) {
  v1::IngestReply r;
  r.set_id(id);
  r.set_vertices(vertices);
  r.set_duplicate(duplicate);
  return r;
}

TEST_F(ClientTest, IngestRetriesABusyServerAndSendsNamesLabelsAndBytes) {
  const std::string a = write("a.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  const std::string b = write("b.off", "OFF\nsecond file\n");
  write("labels.tsv", "a.off\tcat\nb\tdog\n");
  std::vector<v1::IngestChunk> written;
  const grpc::Status busy(grpc::RESOURCE_EXHAUSTED,
                          "the server is busy: 2 heavy calls are running and 8 are waiting");
  // Files go in sorted order on one job: a (busy, then stored as 11), then b (a duplicate
  // of 5).
  EXPECT_CALL(stub_, IngestRaw(_, _))
      .WillOnce(Invoke([&](grpc::ClientContext*, v1::IngestReply* r) {
        return new FakeIngestWriter(&written, r, busy, {});
      }))
      .WillOnce(Invoke([&](grpc::ClientContext*, v1::IngestReply* r) {
        return new FakeIngestWriter(&written, r, grpc::Status::OK, ingested(11, 3));
      }))
      .WillOnce(Invoke([&](grpc::ClientContext*, v1::IngestReply* r) {
        return new FakeIngestWriter(&written, r, grpc::Status::OK, ingested(5, 40, true));
      }));
  IngestArgs args;
  args.paths = {dir_.string()};
  args.jobs = 1;
  args.json = true;
  ASSERT_EQ(runIngest(server_, args, out_, err_), 0) << err_.str();

  ASSERT_EQ(written.size(), 3u);  // one chunk per small file, a twice
  for (int i : {0, 1}) {
    EXPECT_EQ(written[i].header().name(), "a.off");
    EXPECT_EQ(written[i].header().label(), "cat");
    EXPECT_EQ(written[i].data(), "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  }
  EXPECT_EQ(written[2].header().name(), "b.off");
  EXPECT_EQ(written[2].header().label(), "dog");  // by stem
  EXPECT_EQ(written[2].data(), "OFF\nsecond file\n");
  EXPECT_NE(err_.str().find("labels from " + (dir_ / "labels.tsv").string()), std::string::npos);

  const nlohmann::json j = nlohmann::json::parse(out_.str());
  EXPECT_EQ(j["stored"], 1);
  EXPECT_EQ(j["duplicates"], 1);
  EXPECT_TRUE(j["failed"].empty());
  ASSERT_EQ(j["shapes"].size(), 2u);
  EXPECT_EQ(j["shapes"][0]["file"], a);
  EXPECT_EQ(j["shapes"][0]["id"], 11);
  EXPECT_EQ(j["shapes"][0]["duplicate"], false);
  EXPECT_EQ(j["shapes"][1]["file"], b);
  EXPECT_EQ(j["shapes"][1]["id"], 5);
  EXPECT_EQ(j["shapes"][1]["vertices"], 40);
}

TEST_F(ClientTest, IngestReportsAFailedFileAndExitsOne) {
  const std::string a = write("a.off", "OFF\nbad\n");
  std::vector<v1::IngestChunk> written;
  EXPECT_CALL(stub_, IngestRaw(_, _))
      .WillOnce(Invoke([&](grpc::ClientContext*, v1::IngestReply* r) {
        return new FakeIngestWriter(&written, r, {grpc::INVALID_ARGUMENT, "a.off: not an OFF file"},
                                    {});
      }));
  IngestArgs args;
  args.paths = {a};
  EXPECT_EQ(runIngest(server_, args, out_, err_), 1);
  EXPECT_EQ(out_.str().rfind("stored 0, already stored 0, failed 1 of 1 files in ", 0), 0u)
      << out_.str();
  EXPECT_NE(out_.str().find("\n  failed " + a + ": INVALID_ARGUMENT: a.off: not an OFF file\n"),
            std::string::npos)
      << out_.str();
}

v1::QueryReply twoMatches() {
  v1::QueryReply r;
  v1::Match* m = r.add_matches();
  m->set_id(3);
  m->set_name("T3.off");
  m->set_label("cat");
  m->set_distance(0.125);
  m->add_level_distances(0.5);
  m->add_level_distances(0.25);
  m->set_spectrum_distance(0.0625);
  m = r.add_matches();
  m->set_id(12);
  m->set_name("T12.off");
  m->set_label("dog");
  m->set_distance(1.5);
  r.set_candidates(5);
  r.set_seconds(0.0123);
  r.set_vocabulary_id(4);
  return r;
}

TEST_F(ClientTest, QueryByIdPrintsTheTable) {
  v1::QueryRequest sent;
  EXPECT_CALL(stub_, Query(_, _, _))
      .WillOnce(DoAll(SaveArg<1>(&sent), SetArgPointee<2>(twoMatches()), Return(grpc::Status::OK)));
  QueryArgs args;
  args.id = 7;
  args.top_k = 2;
  args.exact = true;
  ASSERT_EQ(runQuery(server_, args, out_, err_), 0) << err_.str();
  EXPECT_EQ(sent.target_case(), v1::QueryRequest::kId);
  EXPECT_EQ(sent.id(), 7);
  EXPECT_EQ(sent.top_k(), 2);
  EXPECT_TRUE(sent.exact());
  EXPECT_EQ(
      out_.str(),
      "rank  id      name                    label               distance  levels | spectrum\n"
      "1     3       T3.off                  cat                 0.125000  0.5000 0.2500 | 0.0625\n"
      "2     12      T12.off                 dog                 1.500000 \n"
      "2 matches, 5 scored exactly, 12.3 ms (vocabulary 4)\n");
  EXPECT_EQ(err_.str(), "");
}

TEST_F(ClientTest, QueryByMeshSendsItsBytesAndPrintsJson) {
  const std::string mesh = write("q.off", "OFF\nquery bytes\n");
  v1::QueryRequest sent;
  EXPECT_CALL(stub_, Query(_, _, _))
      .WillOnce(DoAll(SaveArg<1>(&sent), SetArgPointee<2>(twoMatches()), Return(grpc::Status::OK)));
  QueryArgs args;
  args.mesh = mesh;
  args.json = true;
  ASSERT_EQ(runQuery(server_, args, out_, err_), 0) << err_.str();
  EXPECT_EQ(sent.target_case(), v1::QueryRequest::kMesh);
  EXPECT_EQ(sent.mesh(), "OFF\nquery bytes\n");
  EXPECT_EQ(sent.format(), "off");
  EXPECT_EQ(sent.top_k(), 10);
  EXPECT_FALSE(sent.exact());
  const nlohmann::json j = nlohmann::json::parse(out_.str());
  EXPECT_EQ(j["vocabulary_id"], 4);
  EXPECT_EQ(j["candidates"], 5);
  EXPECT_DOUBLE_EQ(j["seconds"].get<double>(), 0.0123);
  ASSERT_EQ(j["matches"].size(), 2u);
  EXPECT_EQ(j["matches"][0]["id"], 3);
  EXPECT_EQ(j["matches"][0]["name"], "T3.off");
  EXPECT_EQ(j["matches"][0]["label"], "cat");
  EXPECT_DOUBLE_EQ(j["matches"][0]["distance"].get<double>(), 0.125);
  EXPECT_EQ(j["matches"][0]["level_distances"], nlohmann::json({0.5, 0.25}));
  EXPECT_EQ(j["matches"][1]["level_distances"], nlohmann::json::array());
  EXPECT_DOUBLE_EQ(j["matches"][0]["spectrum_distance"].get<double>(), 0.0625);
  EXPECT_DOUBLE_EQ(j["matches"][1]["spectrum_distance"].get<double>(), 0);
}

TEST_F(ClientTest, QueryFlagsTakeAMeshOrAnIdNotBoth) {
  std::string out, err;
  EXPECT_CALL(stub_, Query(_, _, _)).Times(0);
  EXPECT_EQ(runCli(addQueryCommand, {"query"}, &out, &err), 2);
  EXPECT_EQ(err, "error: query takes a MESH file or --id ID (one of them)\n");
  EXPECT_EQ(runCli(addQueryCommand, {"query", "m.off", "--id", "3"}, &out, &err), 2);
}

v1::TrainReply trained() {
  v1::TrainReply r;
  v1::VocabularyInfo* v = r.mutable_vocabulary();
  v->set_id(9);
  v->set_size(64);
  v->set_dimension(26);
  v->set_s(0.5);
  v->set_samples(1000);
  v->set_histograms(20);
  v->set_active(true);
  v->set_options("vocab 64, hard, levels 0");
  (*r.mutable_seconds())["kmeans"] = 1.25;
  return r;
}

TEST_F(ClientTest, TrainSendsLevelsOnlyWhenGiven) {
  std::vector<v1::TrainRequest> sent;
  EXPECT_CALL(stub_, TrainVocabulary(_, _, _))
      .Times(3)
      .WillRepeatedly(
          Invoke([&](grpc::ClientContext*, const v1::TrainRequest& req, v1::TrainReply* reply) {
            sent.push_back(req);
            *reply = trained();
            return grpc::Status::OK;
          }));
  std::string out, err;
  ASSERT_EQ(runCli(addTrainCommand, {"train", "--vocab", "64", "--coding", "soft"}, &out, &err), 0)
      << err;
  ASSERT_EQ(runCli(addTrainCommand, {"train", "--levels", "0"}, &out, &err), 0) << err;
  ASSERT_EQ(runCli(addTrainCommand, {"train", "--levels", "3", "--seed", "17"}, &out, &err), 0)
      << err;
  ASSERT_EQ(sent.size(), 3u);
  EXPECT_FALSE(sent[0].has_levels());
  EXPECT_EQ(sent[0].vocabulary_size(), 64);
  EXPECT_EQ(sent[0].coding(), "soft");
  EXPECT_TRUE(sent[1].has_levels());
  EXPECT_EQ(sent[1].levels(), 0);
  EXPECT_EQ(sent[1].vocabulary_size(), 0);  // the server's default
  EXPECT_EQ(sent[1].coding(), "");
  EXPECT_TRUE(sent[2].has_levels());
  EXPECT_EQ(sent[2].levels(), 3);
  EXPECT_EQ(sent[2].seed(), 17u);
  EXPECT_EQ(out,
            "vocabulary 9 active: 64 words of dimension 26, s = 0.5, 1000 samples, 20 histograms\n"
            "vocab 64, hard, levels 0\nseconds: kmeans 1.25\n");
}

TEST_F(ClientTest, TrainHasTwentyTimesTheDeadlineAndTheToken) {
  std::chrono::system_clock::time_point deadline;
  std::multimap<std::string, std::string> metadata;
  EXPECT_CALL(stub_, TrainVocabulary(_, _, _))
      .WillOnce(Invoke([&](grpc::ClientContext* ctx, const v1::TrainRequest&, v1::TrainReply* r) {
        deadline = ctx->deadline();
        metadata = grpc::testing::ClientContextTestPeer(ctx).GetSendInitialMetadata();
        *r = trained();
        return grpc::Status::OK;
      }));
  TrainArgs args;
  args.json = true;
  const auto before = std::chrono::system_clock::now();
  ASSERT_EQ(runTrain(server_, args, out_, err_), 0) << err_.str();
  const double seconds = std::chrono::duration<double>(deadline - before).count();
  EXPECT_GT(seconds, 39.0);  // 20 x --timeout 2
  EXPECT_LT(seconds, 41.0);
  ASSERT_EQ(metadata.count("authorization"), 1u);
  EXPECT_EQ(metadata.find("authorization")->second, "Bearer s3cret");
  const nlohmann::json j = nlohmann::json::parse(out_.str());
  EXPECT_EQ(j["id"], 9);
  EXPECT_EQ(j["size"], 64);
  EXPECT_EQ(j["active"], true);
  EXPECT_DOUBLE_EQ(j["seconds"]["kmeans"].get<double>(), 1.25);
}

v1::StatsReply someStats(bool active) {
  v1::StatsReply r;
  r.set_shapes(20);
  r.set_labelled(18);
  r.set_vocabularies(2);
  r.set_index("exact");
  r.set_indexed(20);
  r.set_database_bytes(4096);
  r.set_defaults("vocab 32");
  r.set_version("0.1.0");
  r.set_schema_version(3);
  r.set_heavy_running(1);
  r.set_heavy_waiting(2);
  r.set_heavy_refused(5);
  r.set_heap_releases(4);
  if (active) {
    r.set_median_vertices(252);
    r.set_median_faces(500);
    r.set_faces_90th(504);
    r.mutable_active()->set_id(2);
    r.mutable_active()->set_options("vocab 32, soft");
  }
  return r;
}

TEST_F(ClientTest, StatsPrintsTextAndJson) {
  EXPECT_CALL(stub_, Stats(_, _, _))
      .WillOnce(DoAll(SetArgPointee<2>(someStats(true)), Return(grpc::Status::OK)))
      .WillOnce(DoAll(SetArgPointee<2>(someStats(false)), Return(grpc::Status::OK)));
  ASSERT_EQ(runStats(server_, false, out_, err_), 0) << err_.str();
  EXPECT_EQ(out_.str(),
            "20 shapes (18 labelled), 2 vocabularies, 4096 bytes on disk\n"
            "active vocabulary: 2 (vocab 32, soft)\n"
            "index: exact over 20 shapes\n"
            "indexed shapes: median 252 vertices and 500 faces, 90 % at most 504 faces\n"
            "defaults: vocab 32\n"
            "server 0.1.0, schema 3\n"
            "heavy calls: 1 running, 2 waiting, 5 refused as busy; freed memory given back 4 "
            "times\n");
  std::ostringstream json;
  ASSERT_EQ(runStats(server_, true, json, err_), 0) << err_.str();
  const nlohmann::json j = nlohmann::json::parse(json.str());
  EXPECT_EQ(j["shapes"], 20);
  EXPECT_EQ(j["labelled"], 18);
  EXPECT_EQ(j["index"], "exact");
  EXPECT_EQ(j["schema_version"], 3);
  EXPECT_EQ(j["heavy_refused"], 5);
  EXPECT_EQ(j["heap_releases"], 4);
  EXPECT_EQ(j["median_faces"], 0);  // nothing indexed without a vocabulary
  EXPECT_TRUE(j["active"].is_null());
}

TEST_F(ClientTest, AFailedCallPrintsItsCodeAndExitsOne) {
  EXPECT_CALL(stub_, Get(_, _, _))
      .WillOnce(Return(grpc::Status(grpc::NOT_FOUND, "no shape with id 7")));
  EXPECT_EQ(runGet(server_, 7, "", false, out_, err_), 1);
  EXPECT_EQ(out_.str(), "");
  EXPECT_EQ(err_.str(), "error: NOT_FOUND (5): get: no shape with id 7\n");

  std::ostringstream out, err;
  EXPECT_CALL(stub_, Stats(_, _, _))
      .WillOnce(Return(grpc::Status(grpc::UNAUTHENTICATED, "wrong token")));
  EXPECT_EQ(runStats(server_, true, out, err), 1);
  EXPECT_EQ(out.str(), "");
  EXPECT_EQ(err.str(), "error: UNAUTHENTICATED (16): stats: wrong token\n");
}

TEST_F(ClientTest, DeleteGoesOnAfterAFailureAndExitsOne) {
  std::vector<int64_t> sent;
  EXPECT_CALL(stub_, Delete(_, _, _))
      .Times(3)
      .WillRepeatedly(
          Invoke([&](grpc::ClientContext*, const v1::DeleteRequest& req, v1::DeleteReply*) {
            sent.push_back(req.id());
            return req.id() == 2 ? grpc::Status(grpc::NOT_FOUND, "no shape with id 2")
                                 : grpc::Status::OK;
          }));
  EXPECT_EQ(runDelete(server_, {1, 2, 3}, out_, err_), 1);
  EXPECT_EQ(sent, (std::vector<int64_t>{1, 2, 3}));
  EXPECT_EQ(out_.str(), "deleted 1\ndeleted 3\n");
  EXPECT_EQ(err_.str(), "error: NOT_FOUND (5): delete 2: no shape with id 2\n");
}

TEST_F(ClientTest, ListFollowsPagesUpToTheLimit) {
  std::vector<v1::ListRequest> sent;
  EXPECT_CALL(stub_, List(_, _, _))
      .Times(2)
      .WillRepeatedly(
          Invoke([&](grpc::ClientContext*, const v1::ListRequest& req, v1::ListReply* reply) {
            sent.push_back(req);
            for (int i = 1; i <= 2; ++i) {
              v1::ShapeInfo* s = reply->add_shapes();
              s->set_id(req.after_id() + i);
              s->set_name("s" + std::to_string(req.after_id() + i));
            }
            reply->set_total(10);
            reply->set_next_after_id(req.after_id() + 2);
            return grpc::Status::OK;
          }));
  ASSERT_EQ(runList(server_, 4, 3, "cat", true, out_, err_), 0) << err_.str();
  ASSERT_EQ(sent.size(), 2u);
  EXPECT_EQ(sent[0].after_id(), 4);
  EXPECT_EQ(sent[0].page_size(), 3);
  EXPECT_EQ(sent[0].label(), "cat");
  EXPECT_EQ(sent[1].after_id(), 6);
  EXPECT_EQ(sent[1].page_size(), 1);
  const nlohmann::json j = nlohmann::json::parse(out_.str());
  EXPECT_EQ(j["total"], 10);
  ASSERT_EQ(j["shapes"].size(), 4u);  // a page holds what the server sends
  EXPECT_EQ(j["shapes"][0]["id"], 5);
  EXPECT_EQ(j["shapes"][3]["name"], "s8");
}

}  // namespace
}  // namespace shape
