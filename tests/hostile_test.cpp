// Hostile input through the running server, as a third-party client would send it: each case
// gets its exact status code, nothing is stored, and the server stays healthy and answers the
// next request within a second. Then admission control, cancellation, --grace and the auth
// modes, against the real shape-server binary on loopback.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <functional>
#include <thread>

#include "server_util.h"
#include "store/store.h"

namespace shape {
namespace {

using namespace shape::test;
using Clock = std::chrono::steady_clock;

const std::string kToken = "hostile-suite-token";

std::string objOf(const Mesh& m) {
  std::ostringstream o;
  for (int v = 0; v < m.numVertices(); ++v)
    o << "v " << m.V(v, 0) << " " << m.V(v, 1) << " " << m.V(v, 2) << "\n";
  for (int f = 0; f < m.numFaces(); ++f)
    o << "f " << m.F(f, 0) + 1 << " " << m.F(f, 1) + 1 << " " << m.F(f, 2) + 1 << "\n";
  return o.str();
}

template <class T>
void put(std::string& s, T v) {
  s.append(reinterpret_cast<const char*>(&v), sizeof v);
}

// A closed tetrahedron scaled by s.
Mesh tetrahedron(double s) {
  Mesh m;
  m.V.resize(4, 3);
  m.V << 0, 0, 0, s, 0, 0, 0, s, 0, 0, 0, s;
  m.F.resize(4, 3);
  m.F << 0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3;
  return m;
}

// A sphere with 14 identical small spheres beside it (debris): the eigenvalue 0 fifteen
// times and each eigenvalue of a small piece fourteen times, more copies of one eigenvalue
// than the eigen-solver is sure to separate.
Mesh sphereWithDebris() {
  std::vector<Mesh> pieces = {icosphere(3)};
  for (int c = 0; c < 14; ++c) {
    pieces.push_back(icosphere(0));
    pieces.back().V *= 0.2;
  }
  return disjointUnion(pieces);
}

struct MeshCase {
  std::string name;  // also the shape's file name
  std::string bytes;
  grpc::StatusCode code;
  std::string message_has;  // a fragment the message must contain ("" = any)
};

std::vector<MeshCase> hostileMeshes() {
  std::vector<MeshCase> c;
  const auto INVALID = grpc::INVALID_ARGUMENT;
  const auto SIZE = grpc::RESOURCE_EXHAUSTED;
  // Count overflow and lying counts, every format.
  c.push_back(
      {"off-2^63.off", "OFF\n9223372036854775807 9223372036854775807 0\n0 0 0\n", INVALID, ""});
  c.push_back(
      {"off-2^64.off", "OFF\n18446744073709551615 18446744073709551615 0\n0 0 0\n", INVALID, ""});
  c.push_back({"off-negative.off", "OFF\n-3 -1 0\n0 0 0\n", INVALID, ""});
  c.push_back(
      {"off-lying.off", "OFF\n100000 100000 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", INVALID, ""});
  c.push_back({"off-corners-2^63.off",
               "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n9223372036854775807 0 1 2\n", INVALID, ""});
  {
    std::string ply =
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
        "property float z\nelement face 1\nproperty list uint int vertex_indices\n"
        "end_header\n0 0 0\n1 0 0\n0 1 0\n4294967295 0 1 2\n";
    c.push_back({"ply-list-2^32.ply", ply, INVALID, ""});
    std::string bin =
        "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
        "property float y\nproperty float z\nelement face 1\n"
        "property list uint int vertex_indices\nend_header\n";
    for (int i = 0; i < 9; ++i) put<float>(bin, i % 4 == 0 ? 1.0f : 0.0f);
    put<uint32_t>(bin, 0xffffffffu);
    put<int32_t>(bin, 0);
    c.push_back({"ply-binary-list-2^32.ply", bin, INVALID, ""});
    std::string huge =
        "ply\nformat binary_little_endian 1.0\nelement vertex 4294967295\n"
        "property double x\nproperty double y\nproperty double z\n"
        "element face 18446744073709551615\nproperty list uchar int vertex_indices\n"
        "end_header\n";
    huge += std::string(48, '\0');
    c.push_back({"ply-binary-counts.ply", huge, INVALID, ""});
  }
  {
    std::string stl(80, ' ');
    put<uint32_t>(stl, 0xffffffffu);
    stl += std::string(50, '\0');
    c.push_back({"stl-count.stl", stl, INVALID, ""});
    std::string solid = "solid x\n" + std::string(72, ' ');
    put<uint32_t>(solid, 3u);
    solid += std::string(50, '\0');
    c.push_back({"stl-solid-lying.stl", solid, INVALID, ""});
  }
  // NUL bytes in text formats.
  c.push_back(
      {"nul.off", std::string("OFF\n3 1 0\n0 0 0\n1 0\0 0\n0 1 0\n3 0 1 2\n", 34), INVALID, ""});
  c.push_back(
      {"nul-first.obj", std::string("\0v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", 32), INVALID, ""});
  // A declared format that does not match, an unknown one.
  c.push_back({"mismatch.ply", offBytes(tetrahedron(1)), INVALID, ""});
  // Coordinates: 1e308 (the area overflows), denormals (the area is zero), inf.
  c.push_back({"huge-coordinates.off", offBytes(tetrahedron(1e308)), INVALID, ""});
  c.push_back({"denormal.off", offBytes(tetrahedron(1e-310)), INVALID, ""});
  c.push_back({"inf.off",
               "OFF\n4 4 0\n0 0 0\n1e999 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n",
               INVALID, ""});
  // Degenerate and tiny meshes.
  c.push_back({"one-triangle.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", INVALID, ""});
  c.push_back({"no-faces.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n", INVALID, ""});
  // Size: a polygon over more vertices than --max-vertices allows (checked on the header).
  {
    const int n = 300000;
    std::ostringstream o;
    o << "OFF\n" << n << " 1 0\n";
    for (int i = 0; i < n; ++i) o << std::cos(i * 1e-5) << " " << std::sin(i * 1e-5) << " 0\n";
    o << n;
    for (int i = 0; i < n; ++i) o << " " << i;
    o << "\n";
    c.push_back({"polygon-300k.off", o.str(), SIZE, "vertices"});
  }
  // Many components: more than the eigen-solver separates.
  c.push_back({"many-components.off", offBytes(sphereWithDebris()), INVALID, "numerical failure"});
  return c;
}

class Hostile : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir("hostile");
    writeText(dir_->file("token"), kToken + "\n");
    server_ = new ServerProcess(dir_->file("h.db"), {"--token-file", dir_->file("token")});
    v1::IngestReply r;
    ASSERT_TRUE(ingest(server_->stub(), "good.off", torusOff(20, 10), "ring", &r, kToken).ok());
    good_ = r.id();
    ASSERT_TRUE(
        ingest(server_->stub(), "good2.off", torusOff(22, 11, 0.25), "ring", &r, kToken).ok());
    v1::TrainReply tr;
    ASSERT_TRUE(train(server_->stub(), 8, &tr, kToken).ok());
  }
  static void TearDownTestSuite() {
    if (server_ && server_->alive()) {
      // The largest input is a few MiB: the server's memory must stay far below a GiB (it
      // peaks near 60 MiB, about 420 MiB under AddressSanitizer).
      const long mib = peakRssKib(server_->pid()) / 1024;
      std::cout << "[ peak RSS ] shape-server after the hostile suite: " << mib << " MiB\n";
      if (mib > 1024) ADD_FAILURE() << "the server's peak RSS reached " << mib << " MiB";
    }
    delete server_;
    delete dir_;
  }

  // The server still serves: Stats within one second, and nothing was stored.
  void expectUnchangedAndHealthy(const std::string& what) {
    ASSERT_TRUE(server_->alive()) << what << ": the server died\n" << server_->log();
    v1::StatsReply s;
    auto c = ctx(kToken, 1.0);
    const grpc::Status st = server_->stub().Stats(c.get(), v1::StatsRequest(), &s);
    ASSERT_TRUE(st.ok()) << what << ": Stats failed: " << st.error_message();
    EXPECT_EQ(s.shapes(), 2) << what << " stored something";
    EXPECT_EQ(s.vocabularies(), 1) << what << " stored a vocabulary";
  }

  static TempDir* dir_;
  static ServerProcess* server_;
  static int64_t good_;
};

TempDir* Hostile::dir_ = nullptr;
ServerProcess* Hostile::server_ = nullptr;
int64_t Hostile::good_ = 0;

TEST_F(Hostile, MeshesGetTheirCodeAndStoreNothing) {
  for (const MeshCase& m : hostileMeshes()) {
    v1::IngestReply r;
    const auto start = Clock::now();
    const grpc::Status s = ingest(server_->stub(), m.name, m.bytes, "", &r, kToken);
    const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
    EXPECT_EQ(s.error_code(), m.code) << m.name << ": " << s.error_message();
    EXPECT_FALSE(s.error_message().empty()) << m.name;
    if (!m.message_has.empty()) {
      EXPECT_NE(s.error_message().find(m.message_has), std::string::npos)
          << m.name << ": " << s.error_message();
    }
    EXPECT_EQ(s.error_message().find("/tmp"), std::string::npos)
        << m.name << ": " << s.error_message();
    EXPECT_LT(seconds, 30) << m.name;
    expectUnchangedAndHealthy(m.name);
    // The same bytes as a query by mesh, compared as sent (as an ingest reads them): the same
    // refusal (before any vocabulary work). By default a query much finer than the collection
    // is simplified first; many-components.off then solves, and is answered.
    if (m.code != grpc::OK && m.name.find("mismatch") == std::string::npos) {
      v1::QueryRequest q;
      q.set_mesh(m.bytes);
      q.set_as_sent(true);
      v1::QueryReply qr;
      auto c = ctx(kToken);
      const grpc::Status qs = server_->stub().Query(c.get(), q, &qr);
      EXPECT_EQ(qs.error_code(), m.code) << m.name << " as a query: " << qs.error_message();
      expectUnchangedAndHealthy(m.name + " (query)");
    }
  }
}

TEST_F(Hostile, ExternalReferencesAreNeverOpened) {
  // An OBJ naming material libraries (a device that never ends, a secret, a missing file) is
  // read as the mesh it holds; the server opens none of them.
  const Mesh t = torus(1.0, 0.3, 14, 7);
  std::string reply_a, reply_b;
  for (const std::string lib :
       {"/dev/zero", "/etc/shadow", "../../../../../dev/urandom", "/no/such/file.mtl"}) {
    const std::string obj = "mtllib " + lib + "\nusemtl skin\n" + objOf(t);
    v1::QueryRequest q;
    q.set_mesh(obj);
    q.set_format("obj");
    q.set_top_k(1);
    v1::QueryReply qr;
    auto c = ctx(kToken, 20);
    const auto start = Clock::now();
    const grpc::Status s = server_->stub().Query(c.get(), q, &qr);
    EXPECT_TRUE(s.ok()) << lib << ": " << s.error_message();
    EXPECT_LT(std::chrono::duration<double>(Clock::now() - start).count(), 15) << lib;
    ASSERT_EQ(qr.matches_size(), 1) << lib;
    expectUnchangedAndHealthy(lib);
  }
}

TEST_F(Hostile, AMillionCornerPolygonIsReadInBoundedTime) {
  // One face of 1,000,000 corners cycling over a square's 4 vertices: the fan gives about a
  // million triangles, all but two degenerate or repeated.
  std::ostringstream o;
  o << "OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n1000000";
  for (int i = 0; i < 1000000; ++i) o << " " << i % 4;
  o << "\n";
  v1::QueryRequest q;
  q.set_mesh(o.str());
  q.set_top_k(1);
  v1::QueryReply qr;
  auto c = ctx(kToken, 60);
  const auto start = Clock::now();
  const grpc::Status s = server_->stub().Query(c.get(), q, &qr);
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - start).count(), 20);
  // Two triangles over four boundary vertices are too few for the spectrum's eigenpairs.
  EXPECT_EQ(s.error_code(), grpc::INVALID_ARGUMENT) << s.error_message();
  expectUnchangedAndHealthy("million-corner polygon");
}

TEST_F(Hostile, HeadersAreBounded) {
  auto tryHeader = [&](const std::string& what, const std::function<void(v1::ShapeHeader*)>& edit) {
    auto c = ctx(kToken);
    v1::IngestReply r;
    auto w = server_->stub().Ingest(c.get(), &r);
    v1::IngestChunk chunk;
    chunk.mutable_header()->set_name("ok.off");
    edit(chunk.mutable_header());
    chunk.set_data(torusOff(12, 6));
    w->Write(chunk);
    w->WritesDone();
    const grpc::Status s = w->Finish();
    EXPECT_EQ(s.error_code(), grpc::INVALID_ARGUMENT) << what << ": " << s.error_message();
    expectUnchangedAndHealthy(what);
  };
  tryHeader("name of 5000 bytes", [](v1::ShapeHeader* h) { h->set_name(std::string(5000, 'n')); });
  tryHeader("name with NUL", [](v1::ShapeHeader* h) { h->set_name(std::string("a\0b.off", 7)); });
  tryHeader("label of 1000 bytes",
            [](v1::ShapeHeader* h) { h->set_label(std::string(1000, 'l')); });
  tryHeader("100 metadata entries", [](v1::ShapeHeader* h) {
    for (int i = 0; i < 100; ++i) (*h->mutable_metadata())["k" + std::to_string(i)] = "v";
  });
  tryHeader("metadata value of 10000 bytes",
            [](v1::ShapeHeader* h) { (*h->mutable_metadata())["k"] = std::string(10000, 'v'); });
  tryHeader("unknown format", [](v1::ShapeHeader* h) { h->set_format("exe"); });

  // IngestBatch: each bad shape gets its own code and the stream goes on.
  auto c = ctx(kToken);
  auto stream = server_->stub().IngestBatch(c.get());
  const std::vector<std::pair<std::string, std::string>> batch = {
      {std::string(3000, 'x'), torusOff(12, 6)},
      {"lying.off", "OFF\n100000 100000 0\n0 0 0\n"},
      {"one-triangle.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"}};
  for (const auto& [name, bytes] : batch) {
    v1::IngestChunk chunk;
    chunk.mutable_header()->set_name(name);
    chunk.set_data(bytes);
    stream->Write(chunk);
  }
  stream->WritesDone();
  v1::IngestReply reply;
  int replies = 0;
  while (stream->Read(&reply)) {
    EXPECT_EQ(reply.code(), grpc::INVALID_ARGUMENT)
        << reply.name().substr(0, 40) << ": " << reply.error();
    ++replies;
  }
  EXPECT_TRUE(stream->Finish().ok());
  EXPECT_EQ(replies, 3);
  expectUnchangedAndHealthy("IngestBatch of bad shapes");
}

TEST_F(Hostile, RequestFieldsAreBounded) {
  auto& stub = server_->stub();
  auto expectCode = [&](const std::string& what, grpc::StatusCode want, const grpc::Status& s) {
    EXPECT_EQ(s.error_code(), want) << what << ": " << s.error_message();
    expectUnchangedAndHealthy(what);
  };
  const auto INVALID = grpc::INVALID_ARGUMENT;
  // FSG parameters.
  auto reg = [&](const std::function<void(v1::RegisterRequest*)>& edit) {
    v1::RegisterRequest r;
    r.set_id(good_);
    edit(&r);
    v1::RegisterReply out;
    auto c = ctx(kToken);
    return stub.Register(c.get(), r, &out);
  };
  expectCode("fsg samples 1e6", INVALID,
             reg([](auto* r) { r->mutable_fsg()->set_samples(1000000); }));
  expectCode("fsg samples -1", INVALID, reg([](auto* r) { r->mutable_fsg()->set_samples(-1); }));
  expectCode("20 fsg scales", INVALID, reg([](auto* r) {
               for (int i = 0; i < 20; ++i) r->mutable_fsg()->add_scales(0.1);
             }));
  expectCode("fsg scale 2", INVALID, reg([](auto* r) { r->mutable_fsg()->add_scales(2.0); }));
  expectCode("fsg scale NaN", INVALID, reg([](auto* r) {
               r->mutable_fsg()->add_scales(std::numeric_limits<double>::quiet_NaN());
             }));
  expectCode("fsg eigenpairs 5000", INVALID,
             reg([](auto* r) { r->mutable_fsg()->set_eigenpairs(5000); }));
  expectCode("register top -1", INVALID, reg([](auto* r) { r->set_top(-1); }));
  expectCode("register vertex -1", INVALID, reg([](auto* r) { r->set_vertex(-1); }));
  expectCode("register id -5", INVALID, reg([](auto* r) { r->set_id(-5); }));
  expectCode("register unknown id", grpc::NOT_FOUND, reg([](auto* r) { r->set_id(987654); }));
  auto seg = [&](const std::function<void(v1::SegmentRequest*)>& edit) {
    v1::SegmentRequest r;
    r.set_id(good_);
    edit(&r);
    v1::SegmentReply out;
    auto c = ctx(kToken);
    return stub.Segment(c.get(), r, &out);
  };
  expectCode("segment k 1000", INVALID, seg([](auto* r) { r->set_k(1000); }));
  expectCode("segment k 1", INVALID, seg([](auto* r) { r->set_k(1); }));
  expectCode("coordinate weight 1e200", INVALID,
             seg([](auto* r) { r->set_coordinate_weight(1e200); }));
  expectCode("coordinate weight -1", INVALID, seg([](auto* r) { r->set_coordinate_weight(-1); }));
  expectCode("coordinate weight inf", INVALID, seg([](auto* r) {
               r->set_coordinate_weight(std::numeric_limits<double>::infinity());
             }));
  auto cor = [&](const std::function<void(v1::CorrespondRequest*)>& edit) {
    v1::CorrespondRequest r;
    r.set_id_a(good_);
    r.set_id_b(good_);
    edit(&r);
    v1::CorrespondReply out;
    auto c = ctx(kToken);
    const auto start = Clock::now();
    grpc::Status s = stub.Correspond(c.get(), r, &out);
    // Refused before any eigen-solve.
    EXPECT_LT(std::chrono::duration<double>(Clock::now() - start).count(), 1.0);
    return s;
  };
  expectCode("correspond points 1e6", INVALID, cor([](auto* r) { r->set_points(1000000); }));
  expectCode("correspond points -3", INVALID, cor([](auto* r) { r->set_points(-3); }));
  expectCode("correspond id 0", INVALID, cor([](auto* r) { r->set_id_b(0); }));
  expectCode("correspond dense by descriptor", INVALID, cor([](auto* r) {
               r->set_dense(true);
               r->set_by_descriptor(true);
             }));
  // Training parameters.
  auto tr = [&](const std::function<void(v1::TrainRequest*)>& edit) {
    v1::TrainRequest r;
    edit(&r);
    v1::TrainReply out;
    auto c = ctx(kToken);
    return stub.TrainVocabulary(c.get(), r, &out);
  };
  expectCode("vocabulary 100000", INVALID, tr([](auto* r) { r->set_vocabulary_size(100000); }));
  expectCode("vocabulary 1", INVALID, tr([](auto* r) { r->set_vocabulary_size(1); }));
  expectCode("levels 100", INVALID, tr([](auto* r) { r->set_levels(100); }));
  expectCode("levels -1", INVALID, tr([](auto* r) { r->set_levels(-1); }));
  expectCode("restarts 1e6", INVALID, tr([](auto* r) { r->set_restarts(1000000); }));
  expectCode("max_samples -5", INVALID, tr([](auto* r) { r->set_max_samples(-5); }));
  expectCode("coding x", INVALID, tr([](auto* r) { r->set_coding("x"); }));
  expectCode("distance x", INVALID, tr([](auto* r) { r->set_distance("x"); }));
  expectCode("activate unknown", grpc::NOT_FOUND, tr([](auto* r) { r->set_activate_id(999); }));
  expectCode("activate -1", INVALID, tr([](auto* r) { r->set_activate_id(-1); }));
  // Queries and reads.
  v1::QueryReply qr;
  v1::QueryRequest q;
  q.set_id(good_);
  q.set_top_k(1000000);
  auto c1 = ctx(kToken);
  expectCode("top_k 1e6", INVALID, stub.Query(c1.get(), q, &qr));
  q.set_top_k(-1);
  auto c2 = ctx(kToken);
  expectCode("top_k -1", INVALID, stub.Query(c2.get(), q, &qr));
  q.set_id(-7);
  q.set_top_k(1);
  auto c3 = ctx(kToken);
  expectCode("query id -7", INVALID, stub.Query(c3.get(), q, &qr));
  v1::ListRequest l;
  l.set_page_size(1000000);
  v1::ListReply lr;
  auto c4 = ctx(kToken);
  expectCode("page_size 1e6", INVALID, stub.List(c4.get(), l, &lr));
  l.set_page_size(10);
  l.set_label(std::string(1000, 'l'));
  auto c5 = ctx(kToken);
  expectCode("list label 1000 bytes", INVALID, stub.List(c5.get(), l, &lr));
  v1::GetRequest g;
  g.set_id(0);
  v1::ShapeInfo info;
  auto c6 = ctx(kToken);
  expectCode("get id 0", INVALID, stub.Get(c6.get(), g, &info));
  v1::DeleteRequest d;
  d.set_id(-1);
  v1::DeleteReply dr;
  auto c7 = ctx(kToken);
  expectCode("delete id -1", INVALID, stub.Delete(c7.get(), d, &dr));
}

// A heavy call that computes for seconds: a query by a 45,000-vertex mesh.
v1::QueryRequest slowQuery() {
  v1::QueryRequest q;
  q.set_mesh(torusOff(300, 150));
  q.set_top_k(1);
  return q;
}

// Starts `n` slow heavy calls on their own threads; they end when their contexts are cancelled.
struct SlowCalls {
  std::vector<std::unique_ptr<grpc::ClientContext>> contexts;
  std::vector<std::thread> threads;
  std::vector<grpc::Status> results;
  SlowCalls(ShapeRetrieval::Stub& stub, int n, const std::string& token) : results(n) {
    const v1::QueryRequest q = slowQuery();
    for (int i = 0; i < n; ++i) contexts.push_back(ctx(token, 120));
    for (int i = 0; i < n; ++i)
      threads.emplace_back([&, i, q] {
        v1::QueryReply r;
        results[i] = stub.Query(contexts[i].get(), q, &r);
      });
  }
  void cancel() {
    for (auto& c : contexts) c->TryCancel();
  }
  void join() {
    for (auto& t : threads) t.join();
    threads.clear();
  }
  ~SlowCalls() {
    cancel();
    join();
  }
};

// Waits until the server reports `running` heavy calls (up to 10 s).
bool waitForRunning(ShapeRetrieval::Stub& stub, int running, int waiting,
                    const std::string& token) {
  for (int i = 0; i < 200; ++i) {
    v1::StatsReply s;
    auto c = ctx(token, 1);
    if (stub.Stats(c.get(), v1::StatsRequest(), &s).ok() && s.heavy_running() == running &&
        s.heavy_waiting() == waiting)
      return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

// An ingest of a 45,000-vertex torus on its own thread (seconds of eigen-solve); *status
// receives its outcome.
std::thread slowIngest(ShapeRetrieval::Stub& stub, grpc::ClientContext* context,
                       grpc::Status* status) {
  return std::thread([&stub, context, status] {
    v1::IngestReply r;
    auto w = stub.Ingest(context, &r);
    v1::IngestChunk chunk;
    chunk.mutable_header()->set_name("slow.off");
    chunk.set_data(torusOff(300, 150));
    w->Write(chunk);
    w->WritesDone();
    *status = w->Finish();
  });
}

TEST(Admission, CheapCallsAreServedWhileHeavyCallsFillTheQueue) {
  TempDir dir("admission");
  ServerProcess server(dir.file("a.db"), {"--heavy-calls", "1", "--heavy-queue", "1"});
  auto& stub = server.stub();
  v1::IngestReply r;
  ASSERT_TRUE(ingest(stub, "a.off", torusOff(20, 10), "ring", &r).ok());
  const int64_t id = r.id();
  ASSERT_TRUE(ingest(stub, "b.off", torusOff(22, 11), "ring", &r).ok());
  v1::TrainReply tr;
  ASSERT_TRUE(train(stub, 8, &tr).ok());

  SlowCalls slow(stub, 2, "");
  ASSERT_TRUE(waitForRunning(stub, 1, 1, ""))
      << "the two slow calls did not take the slot and the queue";
  // A third heavy call is refused at once.
  {
    v1::QueryRequest q = slowQuery();
    v1::QueryReply qr;
    auto c = ctx("", 30);
    const auto start = Clock::now();
    const grpc::Status s = stub.Query(c.get(), q, &qr);
    EXPECT_EQ(s.error_code(), grpc::RESOURCE_EXHAUSTED) << s.error_message();
    EXPECT_NE(s.error_message().find("busy"), std::string::npos) << s.error_message();
    EXPECT_LT(std::chrono::duration<double>(Clock::now() - start).count(), 2.0);
  }
  // Cheap calls are answered meanwhile, each within a second.
  for (int i = 0; i < 20; ++i) {
    v1::QueryReply qr;
    v1::QueryRequest q;
    q.set_id(id);
    q.set_top_k(1);
    auto c1 = ctx("", 1);
    EXPECT_TRUE(stub.Query(c1.get(), q, &qr).ok());
    v1::ShapeInfo info;
    v1::GetRequest g;
    g.set_id(id);
    auto c2 = ctx("", 1);
    EXPECT_TRUE(stub.Get(c2.get(), g, &info).ok());
    v1::ListReply lr;
    auto c3 = ctx("", 1);
    EXPECT_TRUE(stub.List(c3.get(), v1::ListRequest(), &lr).ok());
    EXPECT_EQ(healthStatus(server.channel()), std::string("\x08\x01", 2));
  }
  v1::StatsReply s;
  auto c = ctx("", 1);
  ASSERT_TRUE(stub.Stats(c.get(), v1::StatsRequest(), &s).ok());
  EXPECT_GE(s.heavy_refused(), 1);
  slow.cancel();
  slow.join();
  for (const grpc::Status& st : slow.results) EXPECT_EQ(st.error_code(), grpc::CANCELLED);
}

TEST(Admission, ACancelledHeavyCallFreesItsSlotWithinASecond) {
  TempDir dir("cancel");
  ServerProcess server(dir.file("c.db"), {"--heavy-calls", "1", "--heavy-queue", "0"});
  auto& stub = server.stub();
  // Ingest (nothing trained: the slow ingest computes its spectrum, then would store it).
  grpc::Status slow_status;
  auto slow_ctx = ctx("", 120);
  std::thread slow = slowIngest(stub, slow_ctx.get(), &slow_status);
  ASSERT_TRUE(waitForRunning(stub, 1, 0, ""));
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // well inside the eigen-solve
  v1::IngestReply r;
  EXPECT_EQ(ingest(stub, "refused.off", torusOff(12, 6), "", &r).error_code(),
            grpc::RESOURCE_EXHAUSTED);
  slow_ctx->TryCancel();
  const auto cancelled_at = Clock::now();
  ASSERT_TRUE(waitForRunning(stub, 0, 0, "")) << "the cancelled call kept its slot";
  const double freed = std::chrono::duration<double>(Clock::now() - cancelled_at).count();
  EXPECT_LT(freed, 1.5) << "the slot was freed " << freed << " s after the cancel";
  slow.join();
  EXPECT_EQ(slow_status.error_code(), grpc::CANCELLED);
  // The slot serves the next heavy call, and the cancelled shape was not stored.
  EXPECT_TRUE(ingest(stub, "next.off", torusOff(12, 6), "", &r).ok());
  EXPECT_EQ(stats(stub).shapes(), 1);

  // A deadline that passes inside the eigen-solve: DEADLINE_EXCEEDED, and the slot is freed.
  v1::QueryRequest q = slowQuery();
  v1::IngestReply ir;
  auto dctx = ctx("", 0.8);
  auto w = stub.Ingest(dctx.get(), &ir);
  v1::IngestChunk chunk;
  chunk.mutable_header()->set_name("deadline.off");
  chunk.set_data(q.mesh());
  w->Write(chunk);
  w->WritesDone();
  EXPECT_EQ(w->Finish().error_code(), grpc::DEADLINE_EXCEEDED);
  EXPECT_TRUE(waitForRunning(stub, 0, 0, ""));
  EXPECT_EQ(stats(stub).shapes(), 1);
}

TEST(Admission, GraceIsEnforcedOnShutdown) {
  TempDir dir("grace");
  ServerProcess server(dir.file("g.db"), {"--grace", "1"});
  auto& stub = server.stub();
  auto slow_ctx = ctx("", 120);
  grpc::Status slow_status;
  std::thread slow = slowIngest(stub, slow_ctx.get(), &slow_status);
  ASSERT_TRUE(waitForRunning(stub, 1, 0, ""));
  const auto start = Clock::now();
  const int rc = server.stop();
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  slow.join();
  EXPECT_EQ(rc, 0);
  EXPECT_LT(seconds, 5.0) << "shutdown took " << seconds << " s with --grace 1";
  EXPECT_NE(slow_status.error_code(), grpc::OK);
  Store store(dir.file("g.db"));
  EXPECT_EQ(store.countShapes(), 0);
}

// The memory that heavy calls freed goes back to the system once none has run for
// --release-heap-after seconds: never while one is running, once per quiet spell, and never
// with 0.
TEST(Admission, FreedMemoryGoesBackOnceHeavyCallsGoQuiet) {
  TempDir dir("quiet");
  ServerProcess server(dir.file("q.db"), {"--release-heap-after", "1"});
  auto& stub = server.stub();
  auto releasesWithin = [&](int64_t want, double seconds) {
    const auto until = Clock::now() + std::chrono::duration<double>(seconds);
    int64_t n = stats(stub).heap_releases();
    while (n < want && Clock::now() < until) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      n = stats(stub).heap_releases();
    }
    return n;
  };
  v1::IngestReply r;
  ASSERT_TRUE(ingest(stub, "a.off", torusOff(20, 10), "ring", &r).ok());
  // A heavy call that begins before the quiet second is over holds the release back.
  grpc::Status slow_status;
  auto slow_ctx = ctx("", 120);
  std::thread slow = slowIngest(stub, slow_ctx.get(), &slow_status);
  ASSERT_TRUE(waitForRunning(stub, 1, 0, ""));
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  EXPECT_EQ(stats(stub).heap_releases(), 0) << "released while a heavy call was running";
  slow_ctx->TryCancel();
  slow.join();
  EXPECT_EQ(slow_status.error_code(), grpc::CANCELLED);
  EXPECT_EQ(releasesWithin(1, 5), 1);
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  EXPECT_EQ(stats(stub).heap_releases(), 1) << "released again within one quiet spell";
  ASSERT_TRUE(ingest(stub, "b.off", torusOff(22, 11), "ring", &r).ok());
  EXPECT_EQ(releasesWithin(2, 5), 2);

  ServerProcess keep(dir.file("k.db"), {"--release-heap-after", "0"});
  ASSERT_TRUE(ingest(keep.stub(), "a.off", torusOff(20, 10), "ring", &r).ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  EXPECT_EQ(stats(keep.stub()).heap_releases(), 0) << "released with --release-heap-after 0";
}

TEST(Auth, FailsClosed) {
  TempDir dir("auth");
  // An empty token is an error, whether from a file or from the environment.
  writeText(dir.file("empty"), "\n");
  std::string out;
  const std::string server = SHAPE_SERVER_BINARY;
  const std::string db = " --db " + dir.file("x.db") + " --listen 127.0.0.1:0 ";
  auto run = [&](const std::string& cmd) {
    const int rc = std::system((cmd + " > " + dir.file("out") + " 2>&1").c_str());
    out = readAll(dir.file("out"));
    return WEXITSTATUS(rc);
  };
  EXPECT_EQ(run(server + db + "--token-file " + dir.file("empty")), 2);
  EXPECT_NE(out.find("empty"), std::string::npos) << out;
  EXPECT_EQ(run("SHAPE_SERVER_TOKEN= " + server + db), 2);
  EXPECT_NE(out.find("empty"), std::string::npos) << out;
  EXPECT_EQ(run(server + db + "--auth all"), 2);
  EXPECT_NE(out.find("token"), std::string::npos) << out;

  // --auth all: reads need the token too; health checks do not.
  writeText(dir.file("token"), "t0ken\n");
  ServerProcess all(dir.file("all.db"), {"--token-file", dir.file("token"), "--auth", "all"});
  v1::StatsReply s;
  auto c1 = ctx();
  EXPECT_EQ(all.stub().Stats(c1.get(), v1::StatsRequest(), &s).error_code(), grpc::UNAUTHENTICATED);
  v1::ListReply lr;
  auto c2 = ctx("wrong");
  EXPECT_EQ(all.stub().List(c2.get(), v1::ListRequest(), &lr).error_code(), grpc::UNAUTHENTICATED);
  auto c3 = ctx("t0ken");
  EXPECT_TRUE(all.stub().Stats(c3.get(), v1::StatsRequest(), &s).ok());
  EXPECT_EQ(healthStatus(all.channel()), std::string("\x08\x01", 2));

  // Beyond loopback without TLS or a token, the server warns at start.
  ServerProcess open(dir.file("open.db"), {"--listen", "0.0.0.0:0"});
  const std::string log = open.log();
  EXPECT_NE(log.find("without TLS"), std::string::npos) << log;
  EXPECT_NE(log.find("without a token"), std::string::npos) << log;
}

}  // namespace
}  // namespace shape
