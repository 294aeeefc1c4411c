// The service end to end on loopback: the real shape-server binary started by the test,
// driven through the generated stub and through the shape-client binary.
#include <fcntl.h>
#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Core>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <future>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <thread>

#include "mesh/primitives.h"
#include "mesh/write_mesh.h"
#include "retrieval/options.h"
#include "server_util.h"
#include "shape_retrieval.grpc.pb.h"
#include "store/store.h"
#include "test_util.h"

extern char** environ;

namespace shape {
namespace {

using namespace shape::test;

using v1::ShapeRetrieval;

TEST(Service, IngestTrainQueryDeleteAndRestart) {
  test::TempDir dir("service");
  std::string labels, cla;
  test::writeArticulatedSet(dir, &labels, &cla);
  const std::string db = dir.file("shapes.db");
  std::vector<int64_t> ids;
  v1::QueryReply before_restart;
  {
    ServerProcess server(db);
    auto& stub = server.stub();
    // The standard health service says SERVING (response field 1 = 1), and the collection
    // starts empty.
    EXPECT_EQ(healthStatus(server.channel()), std::string("\x08\x01", 2));
    EXPECT_EQ(stats(stub).shapes(), 0);
    for (int i = 0; i < 12; ++i) {
      v1::IngestReply r;
      const std::string name = "T" + std::to_string(i) + ".off";
      const grpc::Status s =
          ingest(stub, name, readAll(dir.file(name)), "class" + std::to_string(i / 4), &r);
      ASSERT_TRUE(s.ok()) << s.error_message();
      EXPECT_FALSE(r.duplicate());
      EXPECT_GT(r.vertices(), 100);
      ids.push_back(r.id());
    }
    // The same bytes again are recognised, not stored twice.
    v1::IngestReply dup;
    ASSERT_TRUE(ingest(stub, "again.off", readAll(dir.file("T3.off")), "", &dup).ok());
    EXPECT_TRUE(dup.duplicate());
    EXPECT_EQ(dup.id(), ids[3]);
    EXPECT_EQ(stats(stub).shapes(), 12);

    v1::TrainReply tr;
    ASSERT_TRUE(train(stub, 16, &tr).ok());
    EXPECT_EQ(tr.vocabulary().size(), 16);
    EXPECT_EQ(tr.vocabulary().histograms(), 12);
    EXPECT_EQ(tr.vocabulary().spectrum(), RetrievalOptions().pyramid.spectrum);
    EXPECT_GT(tr.vocabulary().spectrum_weight(), 0);

    // Query by id: another pose of the same capsule comes first.
    ASSERT_TRUE(queryId(stub, ids[5], 11, &before_restart).ok());
    ASSERT_EQ(before_restart.matches_size(), 11);
    EXPECT_EQ(before_restart.matches(0).label(), "class1");
    for (const auto& m : before_restart.matches()) EXPECT_NE(m.id(), ids[5]);
    for (int i = 1; i < 11; ++i)
      EXPECT_LE(before_restart.matches(i - 1).distance(), before_restart.matches(i).distance());
    EXPECT_EQ(before_restart.matches(0).level_distances_size(), 2);
    EXPECT_GT(before_restart.matches(0).spectrum_distance(), 0);  // the spectrum channel's part

    // Query by mesh: a new pose of class 2, not stored, finds class 2.
    v1::QueryRequest mq;
    test::TempDir tmp("pose");
    writeMesh(tmp.file("p.off"), bendMesh(capsule(0.7, 0.2, 26, 42), 0.1, 0.9, 0.6));
    mq.set_mesh(readAll(tmp.file("p.off")));
    mq.set_top_k(4);
    v1::QueryReply mr;
    auto c = ctx();
    ASSERT_TRUE(stub.Query(c.get(), mq, &mr).ok());
    EXPECT_EQ(mr.matches(0).label(), "class2");
    EXPECT_EQ(stats(stub).shapes(), 12);  // a query stores nothing

    // Get and List.
    v1::GetRequest g;
    g.set_id(ids[0]);
    g.set_include_mesh(true);
    v1::ShapeInfo info;
    auto gc = ctx();
    ASSERT_TRUE(stub.Get(gc.get(), g, &info).ok());
    EXPECT_EQ(info.name(), "T0.off");
    EXPECT_EQ(info.mesh(), readAll(dir.file("T0.off")));
    EXPECT_EQ(info.metadata().at("origin"), "test");
    EXPECT_TRUE(info.has_histogram());
    v1::ListRequest lr;
    lr.set_page_size(5);
    v1::ListReply page;
    auto lc = ctx();
    ASSERT_TRUE(stub.List(lc.get(), lr, &page).ok());
    EXPECT_EQ(page.shapes_size(), 5);
    EXPECT_EQ(page.total(), 12);
    EXPECT_EQ(page.next_after_id(), page.shapes(4).id());

    // Delete one; it leaves queries and the collection.
    v1::DeleteRequest dr;
    dr.set_id(ids[11]);
    v1::DeleteReply dreply;
    auto dc = ctx();
    ASSERT_TRUE(stub.Delete(dc.get(), dr, &dreply).ok());
    v1::QueryReply after_delete;
    ASSERT_TRUE(queryId(stub, ids[5], 20, &after_delete).ok());
    EXPECT_EQ(after_delete.matches_size(), 10);
    for (const auto& m : after_delete.matches()) EXPECT_NE(m.id(), ids[11]);
    ASSERT_TRUE(queryId(stub, ids[5], 10, &before_restart).ok());
    EXPECT_EQ(server.stop(), 0);  // SIGTERM: a clean exit
  }
  {
    ServerProcess server(db);
    const v1::StatsReply s = stats(server.stub());
    EXPECT_EQ(s.shapes(), 11);
    EXPECT_EQ(s.labelled(), 11);
    ASSERT_TRUE(s.has_active());
    v1::QueryReply after;
    ASSERT_TRUE(queryId(server.stub(), ids[5], 10, &after).ok());
    ASSERT_EQ(after.matches_size(), before_restart.matches_size());
    for (int i = 0; i < after.matches_size(); ++i) {
      EXPECT_EQ(after.matches(i).id(), before_restart.matches(i).id());
      EXPECT_DOUBLE_EQ(after.matches(i).distance(), before_restart.matches(i).distance());
    }
    // A retrain without a size keeps the active vocabulary's 16 words, not the default 256.
    v1::TrainReply again;
    ASSERT_TRUE(train(server.stub(), 0, &again).ok());
    EXPECT_NE(again.vocabulary().id(), s.active().id());
    EXPECT_EQ(again.vocabulary().size(), 16);
    EXPECT_EQ(again.vocabulary().histograms(), 11);
  }
}

TEST(Service, BadInputGetsTheRightCodeAndChangesNothing) {
  test::TempDir dir("bad");
  const std::string db = dir.file("bad.db");
  test::writeText(dir.file("token"), "s3cret\n");
  ServerProcess server(
      db, {"--token-file", dir.file("token"), "--max-mesh-mb", "1", "--max-vertices", "2000"});
  auto& stub = server.stub();
  const std::string token = "s3cret";
  v1::IngestReply r;
  // Before anything is stored or trained.
  v1::QueryReply qr;
  EXPECT_EQ(queryId(stub, 1, 5, &qr).error_code(), grpc::NOT_FOUND);
  v1::QueryRequest mq;
  mq.set_mesh(torusOff(16, 8));
  mq.set_top_k(3);
  auto c0 = ctx(token);
  EXPECT_EQ(stub.Query(c0.get(), mq, &qr).error_code(), grpc::FAILED_PRECONDITION);
  // A query by mesh makes the server compute on the client's input: it needs the token.
  auto c0b = ctx();
  EXPECT_EQ(stub.Query(c0b.get(), mq, &qr).error_code(), grpc::UNAUTHENTICATED);
  v1::TrainReply tr;
  EXPECT_EQ(train(stub, 8, &tr, token).error_code(), grpc::FAILED_PRECONDITION);

  // Tokens.
  EXPECT_EQ(ingest(stub, "a.off", torusOff(16, 8), "", &r).error_code(), grpc::UNAUTHENTICATED);
  EXPECT_EQ(ingest(stub, "a.off", torusOff(16, 8), "", &r, "wrong").error_code(),
            grpc::UNAUTHENTICATED);
  ASSERT_TRUE(ingest(stub, "a.off", torusOff(16, 8), "ring", &r, token).ok());
  const int64_t good = r.id();
  ASSERT_TRUE(ingest(stub, "b.off", torusOff(18, 9), "ring", &r, token).ok());
  ASSERT_TRUE(ingest(stub, "c.off", torusOff(20, 10, 0.2), "thin", &r, token).ok());
  EXPECT_EQ(train(stub, 8, &tr).error_code(), grpc::UNAUTHENTICATED);
  v1::DeleteRequest del;
  del.set_id(good);
  v1::DeleteReply dr;
  auto c1 = ctx();
  EXPECT_EQ(stub.Delete(c1.get(), del, &dr).error_code(), grpc::UNAUTHENTICATED);
  // Queries need a vocabulary even when shapes exist.
  EXPECT_EQ(queryId(stub, good, 5, &qr).error_code(), grpc::FAILED_PRECONDITION);
  ASSERT_TRUE(train(stub, 8, &tr, token).ok());

  const v1::StatsReply before = stats(stub);
  // Broken meshes: each a clear INVALID_ARGUMENT naming the problem.
  const std::vector<std::pair<std::string, std::string>> broken = {
      {"empty.off", ""},
      {"nofaces.off", "OFF\n3 0 0\n0 0 0\n1 0 0\n0 1 0\n"},
      {"nan.off", "OFF\n3 1 0\n0 0 0\nnan 0 0\n0 1 0\n3 0 1 2\n"},
      {"range.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n"},
      {"truncated.off", "OFF\n4 2 0\n0 0 0\n1 0 0\n"},
      {"zeroarea.off", "OFF\n3 1 0\n0 0 0\n0 0 0\n0 0 0\n3 0 1 2\n"},
      {"garbage.bin", std::string("\x01\x02\x03 not a mesh", 14)},
  };
  for (const auto& [name, bytes] : broken) {
    const grpc::Status s = ingest(stub, name, bytes, "", &r, token);
    EXPECT_EQ(s.error_code(), grpc::INVALID_ARGUMENT) << name << ": " << s.error_message();
    EXPECT_FALSE(s.error_message().empty());
  }
  mq.set_mesh("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 9\n");
  auto c2 = ctx(token);
  EXPECT_EQ(stub.Query(c2.get(), mq, &qr).error_code(), grpc::INVALID_ARGUMENT);
  // Unknown ids.
  EXPECT_EQ(queryId(stub, 424242, 5, &qr).error_code(), grpc::NOT_FOUND);
  v1::GetRequest g;
  g.set_id(424242);
  v1::ShapeInfo info;
  auto c3 = ctx();
  EXPECT_EQ(stub.Get(c3.get(), g, &info).error_code(), grpc::NOT_FOUND);
  del.set_id(424242);
  auto c4 = ctx(token);
  EXPECT_EQ(stub.Delete(c4.get(), del, &dr).error_code(), grpc::NOT_FOUND);
  // Too large: bytes over --max-mesh-mb, vertices over --max-vertices, top_k over the limit.
  std::string huge = torusOff(16, 8);
  huge += std::string((1 << 20) + 10, ' ');
  EXPECT_EQ(ingest(stub, "huge.off", huge, "", &r, token).error_code(), grpc::RESOURCE_EXHAUSTED);
  EXPECT_EQ(ingest(stub, "dense.off", torusOff(80, 40), "", &r, token).error_code(),
            grpc::RESOURCE_EXHAUSTED);
  EXPECT_EQ(queryId(stub, good, 10001, &qr).error_code(), grpc::INVALID_ARGUMENT);
  v1::QueryRequest empty_query;
  auto c5 = ctx();
  EXPECT_EQ(stub.Query(c5.get(), empty_query, &qr).error_code(), grpc::INVALID_ARGUMENT);
  v1::TrainRequest bad_train;
  bad_train.set_coding("fuzzy");
  auto c6 = ctx(token);
  EXPECT_EQ(stub.TrainVocabulary(c6.get(), bad_train, &tr).error_code(), grpc::INVALID_ARGUMENT);
  // A message over gRPC's own limit is refused by the transport, not by a crash.
  v1::QueryRequest big;
  big.set_mesh(std::string(70 << 20, 'x'));
  auto c7 = ctx();
  EXPECT_EQ(stub.Query(c7.get(), big, &qr).error_code(), grpc::RESOURCE_EXHAUSTED);

  // A deadline that passes during training: DEADLINE_EXCEEDED, and no vocabulary stored.
  v1::TrainRequest slow;
  slow.set_vocabulary_size(64);
  slow.set_restarts(100);
  auto c8 = ctx(token, 0.001);
  const grpc::Status late = stub.TrainVocabulary(c8.get(), slow, &tr);
  EXPECT_EQ(late.error_code(), grpc::DEADLINE_EXCEEDED) << late.error_message();
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // let the handler finish

  // Nothing changed and the server still serves.
  const v1::StatsReply after = stats(stub);
  EXPECT_EQ(after.shapes(), before.shapes());
  EXPECT_EQ(after.vocabularies(), before.vocabularies());
  EXPECT_EQ(after.active().id(), before.active().id());
  ASSERT_TRUE(queryId(stub, good, 2, &qr).ok());
  EXPECT_EQ(qr.matches_size(), 2);
  EXPECT_EQ(server.stop(), 0);
  Store store(db);
  EXPECT_EQ(store.integrityCheck(), "ok");
  EXPECT_EQ(store.countShapes(), 3);
}

TEST(Service, KillDuringBulkIngestKeepsEveryAcknowledgedShape) {
  test::TempDir dir("kill");
  const std::string db = dir.file("kill.db");
  std::vector<std::string> meshes;
  for (int i = 0; i < 400; ++i) meshes.push_back(torusOff(10 + i % 20, 6 + i / 20));
  std::set<int64_t> acknowledged;
  {
    ServerProcess server(db);
    std::mutex mutex;
    std::atomic<bool> stop{false};
    std::vector<std::thread> clients;
    for (int t = 0; t < 2; ++t)
      clients.emplace_back([&, t] {
        for (int i = t; i < 400 && !stop; i += 2) {
          v1::IngestReply r;
          if (ingest(server.stub(), "t" + std::to_string(i) + ".off", meshes[i], "", &r).ok()) {
            std::lock_guard<std::mutex> lock(mutex);
            acknowledged.insert(r.id());
          }
        }
      });
    for (int wait = 0; wait < 3000; ++wait) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      std::lock_guard<std::mutex> lock(mutex);
      if (acknowledged.size() >= 40) break;
    }
    server.kill9();
    stop = true;
    for (auto& c : clients) c.join();
  }
  ASSERT_GE(acknowledged.size(), 40u);
  ASSERT_LT(acknowledged.size(), 400u) << "the kill came too late to test anything";
  {
    Store store(db);
    EXPECT_EQ(store.integrityCheck(), "ok");
  }
  ServerProcess server(db);
  const v1::StatsReply s = stats(server.stub());
  EXPECT_GE(s.shapes(), static_cast<int64_t>(acknowledged.size()));
  for (int64_t id : acknowledged) {
    v1::GetRequest g;
    g.set_id(id);
    v1::ShapeInfo info;
    auto c = ctx();
    EXPECT_TRUE(server.stub().Get(c.get(), g, &info).ok()) << "acknowledged id " << id << " lost";
    EXPECT_GT(info.eigenpairs(), 0);
  }
}

TEST(Service, EightConcurrentClientsOfAHundredQueries) {
  test::TempDir dir("concurrent");
  ServerProcess server(dir.file("c.db"));
  std::vector<int64_t> ids;
  for (int i = 0; i < 30; ++i) {
    v1::IngestReply r;
    ASSERT_TRUE(ingest(server.stub(), "t" + std::to_string(i),
                       torusOff(12 + i, 8 + i % 5, 0.2 + 0.01 * i), i % 2 ? "odd" : "even", &r)
                    .ok());
    ids.push_back(r.id());
  }
  v1::TrainReply tr;
  ASSERT_TRUE(train(server.stub(), 8, &tr).ok());
  std::atomic<int> errors{0}, done{0};
  std::vector<std::thread> clients;
  const std::string mesh = torusOff(15, 9);
  for (int t = 0; t < 8; ++t)
    clients.emplace_back([&, t] {
      auto stub = ShapeRetrieval::NewStub(
          grpc::CreateChannel(server.address(), grpc::InsecureChannelCredentials()));
      for (int q = 0; q < 100; ++q) {
        v1::QueryReply r;
        grpc::Status s;
        if (q % 10 == 9) {  // every tenth query by mesh
          v1::QueryRequest req;
          req.set_mesh(mesh);
          req.set_top_k(5);
          auto c = ctx();
          s = stub->Query(c.get(), req, &r);
        } else {
          s = queryId(*stub, ids[(t * 7 + q) % ids.size()], 5, &r);
        }
        if (!s.ok() || r.matches_size() != 5) ++errors;
        ++done;
      }
    });
  for (auto& c : clients) c.join();
  EXPECT_EQ(done, 800);
  EXPECT_EQ(errors, 0);

  // Vocabularies are versioned: a second one becomes active, and activating the first
  // again brings back its ranking exactly.
  v1::QueryReply first, second, again;
  ASSERT_TRUE(queryId(server.stub(), ids[3], 5, &first).ok());
  v1::TrainReply tr2;
  ASSERT_TRUE(train(server.stub(), 12, &tr2).ok());
  EXPECT_NE(tr2.vocabulary().id(), tr.vocabulary().id());
  ASSERT_TRUE(queryId(server.stub(), ids[3], 5, &second).ok());
  EXPECT_EQ(second.vocabulary_id(), tr2.vocabulary().id());
  v1::TrainRequest activate;
  activate.set_activate_id(tr.vocabulary().id());
  v1::TrainReply back;
  auto c = ctx();
  ASSERT_TRUE(server.stub().TrainVocabulary(c.get(), activate, &back).ok());
  EXPECT_TRUE(back.vocabulary().active());
  EXPECT_EQ(back.vocabulary().histograms(), 30);
  ASSERT_TRUE(queryId(server.stub(), ids[3], 5, &again).ok());
  EXPECT_EQ(again.vocabulary_id(), tr.vocabulary().id());
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(again.matches(i).id(), first.matches(i).id());
    EXPECT_DOUBLE_EQ(again.matches(i).distance(), first.matches(i).distance());
  }
  EXPECT_EQ(stats(server.stub()).vocabularies(), 2);

  // levels = 0 means no partitions (one level distance); unset takes the default (one
  // partition level: two level distances).
  v1::TrainRequest flat;
  flat.set_vocabulary_size(12);
  flat.set_levels(0);
  v1::TrainReply flat_reply;
  auto c2 = ctx();
  ASSERT_TRUE(server.stub().TrainVocabulary(c2.get(), flat, &flat_reply).ok());
  EXPECT_NE(flat_reply.vocabulary().options().find(" levels=0 "), std::string::npos);
  v1::QueryReply flat_query;
  ASSERT_TRUE(queryId(server.stub(), ids[3], 5, &flat_query).ok());
  EXPECT_EQ(flat_query.matches(0).level_distances_size(), 1);
  EXPECT_EQ(again.matches(0).level_distances_size(), 2);
}

TEST(Service, EvaluateThroughTheServerEqualsEvaluateLocal) {
  test::TempDir dir("evaluate");
  std::string labels, cla;
  test::writeArticulatedSet(dir, &labels, &cla);
  test::writeText(dir.file("labels.tsv"), labels);
  // The server's --diffuse-alpha reaches its rankings: the local evaluation below uses the
  // same non-default value, and the query's distances must equal its matrix.
  ServerProcess server(dir.file("e.db"), {"--diffuse-alpha", "0.6"});
  // Ingest in parallel through the client first (ids in no particular order), then let
  // evaluate --server find them already stored.
  std::string out;
  ASSERT_EQ(runClient("--server " + server.address() + " ingest " + dir.path().string() +
                          " --jobs 3 --json",
                      &out),
            0)
      << out;
  const auto ingested = nlohmann::json::parse(out);
  EXPECT_EQ(ingested["stored"], 12);
  ASSERT_EQ(runClient("--server " + server.address() + " evaluate " + dir.path().string() +
                          " --vocab 16 --json",
                      &out),
            0)
      << out;
  const auto remote = nlohmann::json::parse(out);
  ASSERT_EQ(runClient("evaluate " + dir.path().string() +
                          " --local --no-cache --vocab 16 --diffuse-alpha 0.6 --json --matrix " +
                          dir.file("D.txt"),
                      &out),
            0)
      << out;
  const auto local = nlohmann::json::parse(out);
  for (const char* k : {"NN", "FT", "ST", "E", "DCG"})
    EXPECT_NEAR(remote[k].get<double>(), local[k].get<double>(), 1e-12) << k;
  // --matrix: the 12 x 12 scored matrix and its names; a query by id through the server
  // (diffusion re-ranking over its candidates) ranks the other 11 as that matrix row does.
  std::vector<std::string> names;
  {
    std::ifstream in(dir.file("D.txt.names"));
    for (std::string n; std::getline(in, n);) names.push_back(n);
  }
  ASSERT_EQ(names.size(), 12u);
  Eigen::MatrixXd D(12, 12);
  {
    std::ifstream in(dir.file("D.txt"));
    for (int i = 0; i < 12; ++i)
      for (int j = 0; j < 12; ++j) ASSERT_TRUE(in >> D(i, j));
    double extra;
    EXPECT_FALSE(in >> extra);
  }
  ASSERT_EQ(runClient("--server " + server.address() + " query --id 1 -k 11 --json", &out), 0)
      << out;
  const auto served = nlohmann::json::parse(out)["matches"];
  ASSERT_EQ(served.size(), 11u);
  v1::GetRequest get_first;
  get_first.set_id(1);
  v1::ShapeInfo first;
  auto gc = ctx();
  ASSERT_TRUE(server.stub().Get(gc.get(), get_first, &first).ok());
  const int q =
      static_cast<int>(std::find(names.begin(), names.end(), first.name()) - names.begin());
  ASSERT_LT(q, 12);
  for (const auto& m : served) {
    const int x =
        static_cast<int>(std::find(names.begin(), names.end(), m["name"]) - names.begin());
    ASSERT_LT(x, 12);
    EXPECT_NEAR(m["distance"].get<double>(), D(q, x), 1e-9) << m["name"];
  }
  EXPECT_EQ(remote["per_class"], local["per_class"]);
  EXPECT_DOUBLE_EQ(remote["NN"].get<double>(), 1.0);
  // The server-side Evaluate call gives the same measures.
  v1::EvaluateReply ev;
  auto ec = ctx();
  ASSERT_TRUE(server.stub().Evaluate(ec.get(), v1::EvaluateRequest(), &ev).ok());
  EXPECT_EQ(ev.shapes(), 12);
  EXPECT_NEAR(ev.overall().dcg(), local["DCG"].get<double>(), 1e-12);
  EXPECT_NEAR(ev.overall().ft(), local["FT"].get<double>(), 1e-12);
  EXPECT_EQ(ev.per_class_size(), 3);

  // The CLI's other commands, with their JSON.
  ASSERT_EQ(runClient("--server " + server.address() + " stats --json", &out), 0) << out;
  EXPECT_EQ(nlohmann::json::parse(out)["shapes"], 12);
  ASSERT_EQ(runClient("--server " + server.address() + " query --id 1 -k 3 --json", &out), 0)
      << out;
  EXPECT_EQ(nlohmann::json::parse(out)["matches"].size(), 3u);
  EXPECT_EQ(runClient("--server " + server.address() + " get 999", &out), 1);
  EXPECT_NE(out.find("NOT_FOUND"), std::string::npos) << out;
  // A bad file among good ones: stored what it could, named the failure, exit 1.
  test::writeText(dir.file("broken.off"), "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 9\n");
  EXPECT_EQ(runClient("--server " + server.address() + " ingest " + dir.file("broken.off") + " " +
                          dir.file("T0.off"),
                      &out),
            1);
  EXPECT_NE(out.find("broken.off"), std::string::npos) << out;
  EXPECT_NE(out.find("INVALID_ARGUMENT"), std::string::npos) << out;
}

TEST(Service, TlsAndTokenThroughTheClient) {
  if (std::system("command -v openssl > /dev/null 2>&1") != 0)
    GTEST_SKIP() << "openssl is not installed (scripts/install-deps.sh installs it)";
  test::TempDir dir("tls");
  const std::string cert = dir.file("cert.pem"), key = dir.file("key.pem");
  const std::string gen =
      "openssl req -x509 -newkey rsa:2048 -nodes -days 1 -subj /CN=localhost "
      "-addext subjectAltName=IP:127.0.0.1,DNS:localhost -keyout " +
      key + " -out " + cert + " > /dev/null 2>&1";
  ASSERT_EQ(std::system(gen.c_str()), 0);
  test::writeText(dir.file("token"), "tok\n");
  writeMesh(dir.file("a.off"), torus(1.0, 0.3, 14, 8));
  ServerProcess server(dir.file("tls.db"),
                       {"--tls-cert", cert, "--tls-key", key, "--token-file", dir.file("token")});
  const std::string base = "--server " + server.address() + " --timeout 10 ";
  std::string out;
  ASSERT_EQ(runClient(base + "--tls-ca " + cert + " stats --json", &out), 0) << out;
  EXPECT_EQ(nlohmann::json::parse(out)["shapes"], 0);
  // Plaintext against a TLS server fails cleanly with a code.
  EXPECT_EQ(runClient(base + "stats", &out), 1);
  EXPECT_NE(out.find("UNAVAILABLE"), std::string::npos) << out;
  // Writes need the token.
  EXPECT_EQ(runClient(base + "--tls-ca " + cert + " ingest " + dir.file("a.off"), &out), 1);
  EXPECT_NE(out.find("UNAUTHENTICATED"), std::string::npos) << out;
  ASSERT_EQ(runClient(base + "--tls-ca " + cert + " --token tok ingest " + dir.file("a.off"), &out),
            0)
      << out;
  ASSERT_EQ(runClient(base + "--tls-ca " + cert + " stats --json", &out), 0) << out;
  EXPECT_EQ(nlohmann::json::parse(out)["shapes"], 1);
}

TEST(Service, FsgCommandsLocallyAndOnStoredShapesAgree) {
  test::TempDir dir("fsg");
  std::string labels, cla;
  test::writeArticulatedSet(dir, &labels, &cla);
  ServerProcess server(dir.file("f.db"));
  const std::string a = dir.file("T0.off"), b = dir.file("T1.off");
  v1::IngestReply ra, rb;
  ASSERT_TRUE(ingest(server.stub(), "T0.off", readAll(a), "", &ra).ok());
  ASSERT_TRUE(ingest(server.stub(), "T1.off", readAll(b), "", &rb).ok());
  const std::string srv = "--server " + server.address() + " ";
  std::string local, remote;

  ASSERT_EQ(
      runClient("register " + a + " --vertex 7 --top 5 --json --out " + dir.file("r.ply"), &local),
      0)
      << local;
  ASSERT_EQ(
      runClient(srv + "register --id " + std::to_string(ra.id()) + " --vertex 7 --top 5 --json",
                &remote),
      0)
      << remote;
  const auto jl = nlohmann::json::parse(local), jr = nlohmann::json::parse(remote);
  ASSERT_EQ(jl["scales"].size(), 2u);
  for (int s = 0; s < 2; ++s)
    for (int r = 0; r < 5; ++r)
      EXPECT_EQ(jl["scales"][s]["most_similar"][r]["vertex"],
                jr["scales"][s]["most_similar"][r]["vertex"]);
  EXPECT_EQ(jl["scales"][0]["most_similar"][0]["vertex"], 7);  // itself first
  EXPECT_TRUE(std::filesystem::exists(dir.file("r.0.05.ply")));
  EXPECT_TRUE(std::filesystem::exists(dir.file("r.0.25.ply")));

  ASSERT_EQ(runClient("correspond " + a + " " + b + " --points 10 --json", &local), 0) << local;
  ASSERT_EQ(runClient(srv + "correspond --ids " + std::to_string(ra.id()) + " " +
                          std::to_string(rb.id()) + " --points 10 --json",
                      &remote),
            0)
      << remote;
  const auto cl = nlohmann::json::parse(local), cr = nlohmann::json::parse(remote);
  ASSERT_EQ(cl["matches"].size(), 10u);
  for (int m = 0; m < 10; ++m) {
    EXPECT_EQ(cl["matches"][m]["a"], cr["matches"][m]["a"]);
    EXPECT_EQ(cl["matches"][m]["b"], cr["matches"][m]["b"]);
    EXPECT_GE(cl["matches"][m]["distance"].get<double>(), 0);
  }

  // Dense: the same map locally and on the stored shapes, one image per vertex of A, and
  // sparse matches read off it.
  ASSERT_EQ(runClient("correspond " + a + " " + b + " --dense --json", &local), 0) << local;
  ASSERT_EQ(runClient(srv + "correspond --ids " + std::to_string(ra.id()) + " " +
                          std::to_string(rb.id()) + " --dense --json",
                      &remote),
            0)
      << remote;
  const auto dl = nlohmann::json::parse(local), dr = nlohmann::json::parse(remote);
  ASSERT_EQ(dl["map"].size(), dl["vertices_a"].get<size_t>());
  EXPECT_EQ(dl["map"], dr["map"]);
  for (int m = 0; m < 10; ++m)
    EXPECT_EQ(cl["matches"][m]["b"], dl["map"][cl["matches"][m]["a"].get<int>()]);

  ASSERT_EQ(runClient("segment " + a + " --k 5 --json", &local), 0) << local;
  ASSERT_EQ(runClient(srv + "segment --id " + std::to_string(ra.id()) + " --k 5 --json", &remote),
            0)
      << remote;
  const auto sl = nlohmann::json::parse(local), sr = nlohmann::json::parse(remote);
  EXPECT_EQ(sl["labels"], sr["labels"]);
  EXPECT_EQ(sl["sizes"].size(), 5u);

  // Bad requests: a vertex that is not there, an unknown shape.
  v1::RegisterRequest bad;
  bad.set_id(ra.id());
  bad.set_vertex(1 << 30);
  v1::RegisterReply rr;
  auto c1 = ctx();
  EXPECT_EQ(server.stub().Register(c1.get(), bad, &rr).error_code(), grpc::INVALID_ARGUMENT);
  bad.set_id(999);
  bad.set_vertex(0);
  auto c2 = ctx();
  EXPECT_EQ(server.stub().Register(c2.get(), bad, &rr).error_code(), grpc::NOT_FOUND);
  v1::SegmentRequest bad_seg;
  bad_seg.set_id(ra.id());
  bad_seg.mutable_fsg()->add_scales(3.0);
  v1::SegmentReply sg;
  auto c3 = ctx();
  EXPECT_EQ(server.stub().Segment(c3.get(), bad_seg, &sg).error_code(), grpc::INVALID_ARGUMENT);
}

TEST(Service, ADatabaseKeepsTheDescriptorsItWasMadeWith) {
  test::TempDir dir("features");
  const std::string db = dir.file("f.db");
  {
    ServerProcess server(db, {"--descriptor", "sgws+sihks"});
    v1::IngestReply r;
    ASSERT_TRUE(ingest(server.stub(), "t.off", torusOff(12, 8, 0.2), "", &r).ok());
    EXPECT_NE(stats(server.stub()).features().find("descriptor=sgws+sihks "), std::string::npos);
    EXPECT_EQ(server.stop(), 0);
  }
  // Given another descriptor (or any other feature flag), the server refuses it, naming both,
  // and leaves it as it was.
  for (const std::string flag : {"--descriptor sgws", "--k-fraction 0.2"}) {
    const std::string log = dir.file("refused.log");
    // (timeout: a server that opened it would serve until killed)
    const int rc = std::system((std::string("timeout 60 ") + SHAPE_SERVER_BINARY + " --db " + db +
                                " --listen 127.0.0.1:0 " + flag + " 2> " + log)
                                   .c_str());
    EXPECT_NE(WEXITSTATUS(rc), 0) << flag;
    const std::string err = readAll(log);
    EXPECT_NE(err.find("descriptor=sgws+sihks "), std::string::npos) << err;
    EXPECT_NE(err.find(flag == "--descriptor sgws" ? "descriptor=sgws " : "k_fraction=0.2"),
              std::string::npos)
        << err;
  }
  // Without feature flags the server opens it with its own (not the defaults, SGWS alone),
  // and a new shape gets the same features: its two-channel histogram ranks it against the
  // stored one.
  ServerProcess again(db, {});
  EXPECT_EQ(stats(again.stub()).shapes(), 1);
  EXPECT_NE(stats(again.stub()).features().find("descriptor=sgws+sihks "), std::string::npos);
  v1::IngestReply r;
  ASSERT_TRUE(ingest(again.stub(), "u.off", torusOff(14, 9, 0.25), "", &r).ok());
  EXPECT_EQ(stats(again.stub()).shapes(), 2);
  // A new database gets the defaults.
  ServerProcess fresh(dir.file("g.db"), {});
  EXPECT_NE(stats(fresh.stub()).features().find("descriptor=sgws "), std::string::npos);
}

// --faces decimates every mesh before its spectrum, in ingests and queries by mesh alike, and
// is a feature option of the database.
TEST(Service, FacesDecimatesIngestsAndIsPartOfTheFeatures) {
  test::TempDir dir("faces");
  ServerProcess server(dir.file("f.db"), {"--faces", "120"});
  v1::IngestReply r;
  ASSERT_TRUE(ingest(server.stub(), "t.off", torusOff(16, 10, 0.3), "", &r).ok());  // 320 faces
  EXPECT_LE(r.faces(), 120);
  EXPECT_GE(r.faces(), 100);
  EXPECT_EQ(r.vertices() * 2, r.faces());  // still a torus: V - E + F = 0
  EXPECT_NE(stats(server.stub()).features().find("faces=120 "), std::string::npos);
}

}  // namespace
}  // namespace shape
