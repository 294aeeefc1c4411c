// shape-server: thin main. Parses flags, opens the collection, serves gRPC until SIGTERM or
// SIGINT, then stops taking writes, lets in-flight calls finish (up to --grace seconds) and
// saves the index.
#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <grpcpp/resource_quota.h>
#include <signal.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>

#include "collection/collection.h"
#include "service.h"
#include "util/file.h"

namespace {

std::string readFile(const std::string& path, const char* what) {
  return shape::readFileBytes(path, std::string(what) + " file", shape::ErrorCode::kNotFound);
}

std::string trim(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ')) s.pop_back();
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"shape-server: the non-rigid 3D shape retrieval service (gRPC over SQLite + FLANN)"};
  std::string db, listen = "127.0.0.1:50051", token_file, tls_cert, tls_key, port_file,
                  index_kind = "auto";
  int threads = 16, max_message_mb = 64, max_mesh_mb = 64, grace = 30;
  shape::CollectionOptions options;
  app.add_option("--db", db, "SQLite database file (created when missing)")->required();
  app.add_option("--listen", listen, "Address to serve on (host:port; port 0 picks a free one)")
      ->default_val(listen);
  app.add_option("--threads", threads, "Most requests served at once")
      ->default_val(threads)->check(CLI::Range(1, 1024));
  app.add_option("--max-message-mb", max_message_mb, "Largest gRPC message, MiB")
      ->default_val(max_message_mb)->check(CLI::Range(1, 2047));
  app.add_option("--max-mesh-mb", max_mesh_mb, "Largest mesh file, MiB")
      ->default_val(max_mesh_mb)->check(CLI::Range(1, 4096));
  app.add_option("--max-vertices", options.max_vertices, "Largest mesh, vertices after reading")
      ->default_val(options.max_vertices)->check(CLI::Range(3, 100000000));
  app.add_option("--index", index_kind, "Candidate index: auto, exact, kdtree, kmeans")
      ->default_val(index_kind)->check(CLI::IsMember({"auto", "exact", "kdtree", "kmeans"}));
  app.add_option("--exact-below", options.index.exact_below,
                 "With --index auto: brute force below this many shapes")
      ->default_val(options.index.exact_below)->check(CLI::NonNegativeNumber);
  app.add_option("--checks", options.index.checks, "FLANN leaves visited per search")
      ->default_val(options.index.checks)->check(CLI::Range(1, 1000000));
  app.add_option("--candidates", options.candidates, "Index candidates re-ranked exactly")
      ->default_val(options.candidates)->check(CLI::Range(1, 1000000));
  std::string descriptor = shape::descriptorChannelsName(options.pipeline);
  app.add_option("--descriptor", descriptor,
                 "Point signatures of a new database (sgws, hks, wks, sihks, or several joined "
                 "by +); an existing one must be opened with the ones it was made with")
      ->default_val(descriptor);
  app.add_option("--expand", options.pipeline.query_expansion,
                 "Query expansion: also average the distances of the query's N nearest (0 = off)")
      ->default_val(options.pipeline.query_expansion)->check(CLI::Range(0, 20));
  app.add_flag("--keep-spectra", options.keep_spectra, "Store whole eigenvector matrices too");
  app.add_option("--token-file", token_file,
                 "File holding the token that Ingest, Delete and TrainVocabulary require "
                 "(or set SHAPE_SERVER_TOKEN)");
  app.add_option("--tls-cert", tls_cert, "PEM certificate chain: serve TLS instead of plaintext");
  app.add_option("--tls-key", tls_key, "PEM private key of --tls-cert");
  app.add_option("--port-file", port_file, "Write the bound port to this file once serving");
  app.add_option("--grace", grace, "Seconds in-flight calls get to finish on SIGTERM")
      ->default_val(grace)->check(CLI::Range(0, 3600));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }

  // Signals are taken by sigwait() below; block them before gRPC starts its threads.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  try {
    shape::ServiceOptions service_options;
    if (!token_file.empty()) service_options.token = trim(readFile(token_file, "token"));
    else if (const char* t = std::getenv("SHAPE_SERVER_TOKEN")) service_options.token = t;
    if ((tls_cert.empty()) != (tls_key.empty())) {
      std::cerr << "error: --tls-cert and --tls-key go together\n";
      return 2;
    }
    options.index.kind = shape::parseIndexKind(index_kind);
    shape::setDescriptorChannels(options.pipeline, descriptor);
    if (options.pipeline.descriptor.type == shape::DescriptorType::kFsg) {
      std::cerr << "error: --descriptor fsg is for evaluate --local; the server's FSG calls "
                   "are Register, Correspond and Segment\n";
      return 2;
    }
    options.max_mesh_bytes = static_cast<int64_t>(max_mesh_mb) << 20;

    std::cerr << "opening " << db << "\n";
    shape::Collection collection(db, options);
    const auto stats = collection.stats();
    std::cerr << stats.shapes << " shapes, " << stats.vocabularies << " vocabularies"
              << (stats.active ? ", active vocabulary " + std::to_string(stats.active->id) : "")
              << ", index " << stats.index << "\n";

    shape::ShapeService service(collection, service_options);
    grpc::EnableDefaultHealthCheckService(true);
    grpc::reflection::InitProtoReflectionServerBuilderPlugin();
    grpc::ServerBuilder builder;
    std::shared_ptr<grpc::ServerCredentials> creds = grpc::InsecureServerCredentials();
    if (!tls_cert.empty()) {
      grpc::SslServerCredentialsOptions ssl;
      ssl.pem_key_cert_pairs.push_back(
          {readFile(tls_key, "TLS key"), readFile(tls_cert, "TLS certificate")});
      creds = grpc::SslServerCredentials(ssl);
    }
    int port = 0;
    builder.AddListeningPort(listen, creds, &port);
    builder.RegisterService(&service);
    builder.SetMaxReceiveMessageSize(max_message_mb << 20);
    builder.SetMaxSendMessageSize(max_message_mb << 20);
    grpc::ResourceQuota quota("shape-server");
    quota.SetMaxThreads(threads + 4);  // handlers plus gRPC's pollers
    builder.SetResourceQuota(quota);
    std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
    if (!server || port == 0) {
      std::cerr << "error: cannot listen on " << listen << " (address in use or invalid)\n";
      return 1;
    }
    const std::string host = listen.substr(0, listen.rfind(':'));
    std::cerr << "serving on " << host << ":" << port << (tls_cert.empty() ? "" : " (TLS)")
              << (service_options.token.empty() ? "" : ", token required for writes") << "\n";
    if (!port_file.empty()) {
      const std::string tmp = port_file + ".tmp";
      std::ofstream(tmp) << port << "\n";
      std::rename(tmp.c_str(), port_file.c_str());
    }
    grpc::HealthCheckServiceInterface* health = server->GetHealthCheckService();
    if (health) health->SetServingStatus(true);

    int sig = 0;
    sigwait(&signals, &sig);
    std::cerr << "signal " << sig << ": finishing in-flight calls (up to " << grace << " s)\n";
    if (health) health->SetServingStatus(false);
    collection.beginShutdown();
    server->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(grace));
    server->Wait();
    collection.saveIndex();
    std::cerr << "stopped\n";
    return 0;
  } catch (const shape::Error& e) {
    std::cerr << "error (" << shape::errorCodeName(e.code()) << "): " << e.what() << "\n";
    return 1;
  }
}
