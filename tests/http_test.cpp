// The HTTP/JSON surface (shape-server --http) end to end on loopback: every route against the
// running server, the gRPC codes as HTTP statuses with their JSON body, the token, the
// limits, TLS and the page's files.
#include <nlohmann/json.hpp>

#include "http_status.h"
#include "server_util.h"

// After Eigen (through server_util.h): httplib.h brings <resolv.h>, whose `_res` macro would
// rename a parameter of Eigen's product kernels.
#include <httplib.h>

namespace shape::test {
namespace {

using nlohmann::json;

const std::string kToken = "http-test-token";

class HttpServer {
 public:
  explicit HttpServer(const TempDir& dir, std::vector<std::string> extra = {}) {
    const std::string port_file = dir.file("http.port");
    extra.insert(extra.end(), {"--http", "127.0.0.1:0", "--http-port-file", port_file});
    process = std::make_unique<ServerProcess>(dir.file("shapes.db"), extra);
    for (int i = 0; i < 200 && port == 0; ++i) {
      std::ifstream f(port_file);
      if (!(f >> port)) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  }
  httplib::Client client(const std::string& token = "") const {
    httplib::Client c("127.0.0.1", port);
    c.set_read_timeout(120);
    if (!token.empty()) c.set_bearer_token_auth(token.c_str());
    return c;
  }
  std::unique_ptr<ServerProcess> process;
  int port = 0;
};

std::string tokenFile(const TempDir& dir) {
  std::ofstream(dir.file("token")) << kToken << "\n";
  return dir.file("token");
}

// The JSON error body of a failed call: its code name.
std::string errorCode(const httplib::Result& r) {
  if (!r) return "no response";
  EXPECT_EQ(r->get_header_value("Content-Type"), "application/json");
  const json body = json::parse(r->body, nullptr, false);
  if (!body.is_object() || !body.contains("code")) return "not a JSON error: " + r->body;
  EXPECT_FALSE(body["message"].get<std::string>().empty());
  return body["code"];
}

TEST(HttpStatus, MapsEveryGrpcCode) {
  using grpc::Status;
  using grpc::StatusCode;
  EXPECT_EQ(httpStatusOf(Status::OK), 200);
  EXPECT_EQ(httpStatusOf(Status(StatusCode::INVALID_ARGUMENT, "x")), 400);
  EXPECT_EQ(httpStatusOf(Status(StatusCode::UNAUTHENTICATED, "x")), 401);
  EXPECT_EQ(httpStatusOf(Status(StatusCode::NOT_FOUND, "x")), 404);
  EXPECT_EQ(httpStatusOf(Status(StatusCode::FAILED_PRECONDITION, "x")), 409);
  EXPECT_EQ(httpStatusOf(Status(StatusCode::RESOURCE_EXHAUSTED, "mesh of 70 MiB is over")), 413);
  EXPECT_EQ(httpStatusOf(Status(StatusCode::RESOURCE_EXHAUSTED, "the server is busy: 2 heavy")),
            429);
  EXPECT_EQ(httpStatusOf(Status(StatusCode::CANCELLED, "x")), 499);
  EXPECT_EQ(httpStatusOf(Status(StatusCode::UNAVAILABLE, "x")), 503);
  EXPECT_EQ(httpStatusOf(Status(StatusCode::DEADLINE_EXCEEDED, "x")), 504);
  EXPECT_EQ(httpStatusOf(Status(StatusCode::INTERNAL, "x")), 500);
  const json e = json::parse(errorJson(Status(StatusCode::NOT_FOUND, "no shape 7 \xff")));
  EXPECT_EQ(e["code"], "NOT_FOUND");
  EXPECT_EQ(e["grpc_code"], 5);
  EXPECT_EQ(e["message"].get<std::string>().rfind("no shape 7 ", 0), 0u);
}

TEST(Http, EveryRouteAsTheGrpcCallsDo) {
  TempDir dir("http");
  HttpServer server(dir, {"--token-file", tokenFile(dir)});
  ASSERT_GT(server.port, 0) << server.process->log();
  auto anyone = server.client();
  auto owner = server.client(kToken);

  auto empty = anyone.Get("/api/stats");
  ASSERT_TRUE(empty);
  EXPECT_EQ(empty->status, 200);
  EXPECT_EQ(json::parse(empty->body)["shapes"], "0");  // int64 as a string (proto JSON)

  // Ingest needs the token, as over gRPC (--auth writes).
  const std::string mesh = torusOff(14, 9);
  auto refused = anyone.Post("/api/shapes?name=a.off&label=ring", mesh, "application/octet-stream");
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->status, 401);
  EXPECT_EQ(errorCode(refused), "UNAUTHENTICATED");
  auto wrong = server.client("not-the-token").Post("/api/shapes?name=a.off", mesh, "text/plain");
  EXPECT_EQ(wrong->status, 401);
  std::vector<int64_t> ids;
  for (int i = 0; i < 6; ++i) {
    const std::string name = "t" + std::to_string(i) + ".off";
    auto r =
        owner.Post(("/api/shapes?name=" + name + "&label=" + (i < 3 ? "thin" : "thick")).c_str(),
                   torusOff(12 + i, 8 + i % 2, i < 3 ? 0.2 : 0.45), "application/octet-stream");
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 200) << r->body;
    const json reply = json::parse(r->body);
    EXPECT_EQ(reply["name"], name);
    EXPECT_FALSE(reply["duplicate"]);
    ids.push_back(std::stoll(reply["id"].get<std::string>()));
  }
  auto broken = owner.Post("/api/shapes?name=b.off", "OFF\n3 1 0\n", "text/plain");
  EXPECT_EQ(broken->status, 400);
  EXPECT_EQ(errorCode(broken), "INVALID_ARGUMENT");
  auto nameless = owner.Post("/api/shapes", mesh, "text/plain");
  EXPECT_EQ(nameless->status, 400);

  // Queries before a vocabulary: FAILED_PRECONDITION is 409.
  auto early = owner.Post("/api/query", torusOff(12, 8, 0.2), "application/octet-stream");
  EXPECT_EQ(early->status, 409);
  EXPECT_EQ(errorCode(early), "FAILED_PRECONDITION");
  auto bad_train = owner.Post("/api/train", "{\"vocabulary_size\": \"many\"}", "application/json");
  EXPECT_EQ(bad_train->status, 400);
  EXPECT_EQ(errorCode(bad_train), "INVALID_ARGUMENT");
  auto out_of_bounds = owner.Post("/api/train", "{\"vocabulary_size\": 1}", "application/json");
  EXPECT_EQ(out_of_bounds->status, 400);
  auto trained =
      owner.Post("/api/train", "{\"vocabulary_size\": 8, \"seed\": 3}", "application/json");
  ASSERT_EQ(trained->status, 200) << trained->body;
  EXPECT_EQ(json::parse(trained->body)["vocabulary"]["size"], 8);

  // Query by mesh: a stored mesh finds itself first, at distance 0, with per-level distances.
  auto by_mesh = owner.Post("/api/query?k=3&format=off", torusOff(13, 9, 0.2), "text/plain");
  ASSERT_EQ(by_mesh->status, 200) << by_mesh->body;
  const json matches = json::parse(by_mesh->body)["matches"];
  ASSERT_EQ(matches.size(), 3u);
  EXPECT_EQ(matches[0]["id"], std::to_string(ids[1]));
  EXPECT_EQ(matches[0]["distance"], 0.0);
  EXPECT_EQ(matches[0]["label"], "thin");
  EXPECT_FALSE(matches[0]["level_distances"].empty());
  EXPECT_EQ(json::parse(by_mesh->body)["query_simplified_from"], 0);  // its bytes are stored
  // A mesh with ten times the faces of the stored ones is simplified to their median first,
  // unless as_sent.
  const std::string fine = torusOff(48, 32, 0.2);  // 3,072 faces; stored: 192 to 306
  const json met = json::parse(owner.Post("/api/query?k=3", fine, "text/plain")->body);
  EXPECT_EQ(met["query_simplified_from"], 3072);
  EXPECT_LE(met["query_faces"].get<int>(), 306);
  const json sent = json::parse(owner.Post("/api/query?k=3&as_sent=1", fine, "text/plain")->body);
  EXPECT_EQ(sent["query_simplified_from"], 0);
  EXPECT_EQ(sent["query_faces"], 3072);
  EXPECT_EQ(anyone.Post("/api/query", mesh, "text/plain")->status, 401);  // heavy: token
  // Query by id is cheap: no token; the shape is not in its own list.
  auto by_id = anyone.Get(("/api/query?id=" + std::to_string(ids[0]) + "&k=5").c_str());
  ASSERT_EQ(by_id->status, 200) << by_id->body;
  const json by_id_reply = json::parse(by_id->body);  // kept: the loop reads inside it
  for (const json& m : by_id_reply["matches"]) EXPECT_NE(m["id"], std::to_string(ids[0]));
  EXPECT_EQ(errorCode(anyone.Get("/api/query?id=1&k=0x10")), "INVALID_ARGUMENT");
  EXPECT_EQ(anyone.Get("/api/query?id=1&k=100000")->status, 400);  // the service's bound
  EXPECT_EQ(anyone.Get("/api/query?k=3")->status, 400);
  EXPECT_EQ(anyone.Get("/api/query?id=999999")->status, 404);

  // Get, the mesh file, List with paging and a label.
  auto info = anyone.Get(("/api/shapes/" + std::to_string(ids[2])).c_str());
  ASSERT_EQ(info->status, 200);
  EXPECT_EQ(json::parse(info->body)["label"], "thin");
  EXPECT_TRUE(json::parse(info->body)["has_histogram"]);
  auto file = anyone.Get(("/api/shapes/" + std::to_string(ids[2]) + "/mesh").c_str());
  ASSERT_EQ(file->status, 200);
  EXPECT_EQ(file->body, torusOff(14, 8, 0.2));
  EXPECT_EQ(file->get_header_value("X-Shape-Format"), "off");
  EXPECT_EQ(errorCode(anyone.Get("/api/shapes/424242")), "NOT_FOUND");
  EXPECT_EQ(anyone.Get("/api/shapes/424242/mesh")->status, 404);
  EXPECT_EQ(errorCode(anyone.Get("/api/shapes/0")), "INVALID_ARGUMENT");
  EXPECT_EQ(anyone.Get("/api/shapes/99999999999999999999")->status, 400);
  auto page1 = anyone.Get("/api/shapes?limit=4");
  ASSERT_EQ(page1->status, 200);
  const json p1 = json::parse(page1->body);
  EXPECT_EQ(p1["shapes"].size(), 4u);
  EXPECT_EQ(p1["total"], "6");
  auto page2 =
      anyone.Get(("/api/shapes?limit=4&after=" + p1["next_after_id"].get<std::string>()).c_str());
  EXPECT_EQ(json::parse(page2->body)["shapes"].size(), 2u);
  EXPECT_EQ(json::parse(page2->body)["next_after_id"], "0");
  auto thick = anyone.Get("/api/shapes?label=thick");
  EXPECT_EQ(json::parse(thick->body)["total"], "3");
  EXPECT_EQ(anyone.Get("/api/shapes?limit=5000")->status, 400);

  // Evaluate (heavy: token), then Delete.
  EXPECT_EQ(anyone.Post("/api/evaluate", "", "text/plain")->status, 401);
  auto evaluation = owner.Post("/api/evaluate", "", "text/plain");
  ASSERT_EQ(evaluation->status, 200) << evaluation->body;
  const json e = json::parse(evaluation->body);
  EXPECT_EQ(e["shapes"], 6);
  EXPECT_EQ(e["per_class"].size(), 2u);
  EXPECT_EQ(e["recall"].size(), e["precision"].size());
  EXPECT_EQ(anyone.Delete(("/api/shapes/" + std::to_string(ids[5])).c_str())->status, 401);
  auto deleted = owner.Delete(("/api/shapes/" + std::to_string(ids[5])).c_str());
  ASSERT_EQ(deleted->status, 200);
  EXPECT_EQ(anyone.Get(("/api/shapes/" + std::to_string(ids[5])).c_str())->status, 404);
  EXPECT_EQ(owner.Delete(("/api/shapes/" + std::to_string(ids[5])).c_str())->status, 404);

  // What the gRPC side sees is the same collection.
  EXPECT_EQ(stats(server.process->stub()).shapes(), 5);
  // Unknown routes are JSON errors; the page is served.
  EXPECT_EQ(errorCode(anyone.Get("/api/nothing")), "NOT_FOUND");
  EXPECT_EQ(anyone.Get("/api/evaluate")->status, 404);
  auto index = anyone.Get("/");
  ASSERT_EQ(index->status, 200);
  EXPECT_EQ(anyone.Get("/no-such-file.js")->status, 404);
  EXPECT_EQ(server.process->stop(), 0);
  // A build without web/node_modules serves a page that says so instead of the app.
  if (index->body.find("not built into this shape-server") != std::string::npos) {
    EXPECT_NE(index->body.find("npm ci --prefix web"), std::string::npos);
    GTEST_SKIP() << "the page's three.js is not in this build (web/node_modules missing: run "
                    "npm ci --prefix web and build again); every /api/ route was checked, the "
                    "app page was not";
  }
  EXPECT_NE(index->body.find("shape-retrieval"), std::string::npos);
}

TEST(Http, LimitsAndAuthAllAsOverGrpc) {
  TempDir dir("http-limits");
  HttpServer server(dir, {"--token-file", tokenFile(dir), "--auth", "all", "--max-mesh-mb", "1",
                          "--max-message-mb", "1", "--max-vertices", "500"});
  ASSERT_GT(server.port, 0) << server.process->log();
  EXPECT_EQ(errorCode(server.client().Get("/api/stats")), "UNAUTHENTICATED");
  EXPECT_EQ(server.client().Get("/api/shapes/1")->status, 401);
  auto owner = server.client(kToken);
  EXPECT_EQ(owner.Get("/api/stats")->status, 200);
  // Over --max-vertices: refused on the header, 413.
  auto big = owner.Post("/api/shapes?name=big.off", torusOff(40, 30), "text/plain");
  EXPECT_EQ(big->status, 413);
  EXPECT_EQ(errorCode(big), "RESOURCE_EXHAUSTED");
  // Over --max-mesh-mb (checked by the service) and far over it (refused before reading).
  const std::string mb(3 << 19, ' ');
  EXPECT_EQ(errorCode(owner.Post("/api/shapes?name=pad.off", mb, "text/plain")),
            "RESOURCE_EXHAUSTED");
  EXPECT_EQ(errorCode(owner.Post("/api/query", mb, "text/plain")), "RESOURCE_EXHAUSTED");
  auto huge = owner.Post("/api/query", std::string(5 << 20, ' '), "text/plain");
  ASSERT_TRUE(huge);
  EXPECT_EQ(huge->status, 413);
  EXPECT_EQ(json::parse(owner.Get("/api/stats")->body)["shapes"], "0");  // nothing stored
  EXPECT_EQ(server.process->stop(), 0);
}

TEST(Http, ServesHttpsWithTheServersCertificate) {
  TempDir dir("http-tls");
  const std::string cert = dir.file("cert.pem"), key = dir.file("key.pem");
  const std::string cmd =
      "openssl req -x509 -newkey rsa:2048 -nodes -days 1 -subj /CN=localhost "
      "-addext subjectAltName=IP:127.0.0.1 -keyout " +
      key + " -out " + cert + " > /dev/null 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << "openssl could not make a certificate";
  HttpServer server(dir, {"--tls-cert", cert, "--tls-key", key});
  ASSERT_GT(server.port, 0) << server.process->log();
  httplib::SSLClient tls("127.0.0.1", server.port);
  tls.set_ca_cert_path(cert.c_str());
  tls.enable_server_certificate_verification(true);
  auto r = tls.Get("/api/stats");
  ASSERT_TRUE(r) << httplib::to_string(r.error());
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(json::parse(r->body)["shapes"], "0");
  // Plain HTTP on the TLS port gets no reply.
  auto plain = server.client().Get("/api/stats");
  EXPECT_FALSE(plain && plain->status == 200);
  EXPECT_EQ(server.process->stop(), 0);
}

}  // namespace
}  // namespace shape::test
