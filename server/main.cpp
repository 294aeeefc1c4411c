// shape-server: thin main. Parses flags, opens the collection, serves gRPC until SIGTERM or
// SIGINT, then stops taking heavy calls, lets in-flight calls finish for up to --grace
// seconds, cancels the rest, and saves the index.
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
#include <condition_variable>
#include <mutex>
#include <thread>
#include <unistd.h>

#include "collection/collection.h"
#include "service.h"
#include "util/file.h"

namespace {

std::string readFile(const std::string& path, const char* what) {
  return shape::readFileBytes(path, std::string(what) + " file", shape::ErrorCode::kNotFound);
}

std::string trim(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ' ||
                        s.back() == '\t'))
    s.pop_back();
  size_t first = 0;
  while (first < s.size() && (s[first] == ' ' || s[first] == '\t')) ++first;
  return s.substr(first);
}

// Whether a listen address only reaches this machine.
bool loopbackOnly(const std::string& listen) {
  const std::string host = listen.substr(0, listen.rfind(':'));
  return host == "127.0.0.1" || host == "localhost" || host == "[::1]" || host == "::1" ||
         host.rfind("127.", 0) == 0 || host.rfind("unix:", 0) == 0 ||
         listen.rfind("unix:", 0) == 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"shape-server: the non-rigid 3D shape retrieval service (gRPC over SQLite + FLANN)"};
  std::string db, listen = "127.0.0.1:50051", token_file, tls_cert, tls_key, port_file,
                  index_kind = "auto";
  const int cores = std::max(1u, std::thread::hardware_concurrency());
  int threads = 8, max_message_mb = 64, max_mesh_mb = 64, grace = 30, heavy_calls = cores,
      heavy_queue = -1, max_call_seconds = 3600;
  std::string auth = "writes";
  shape::CollectionOptions options;
  app.add_option("--db", db, "SQLite database file (created when missing)")->required();
  app.add_option("--listen", listen, "Address to serve on (host:port; port 0 picks a free one)")
      ->default_val(listen);
  app.add_option("--threads", threads,
                 "Threads for cheap calls (health, Stats, Get, List, query by id), served "
                 "beside the heavy ones")
      ->default_val(threads)->check(CLI::Range(1, 1024));
  app.add_option("--heavy-calls", heavy_calls,
                 "Heavy calls (ingest, query by mesh, delete, train, evaluate, FSG) computing "
                 "at once; default: the machine's cores")
      ->default_val(heavy_calls)->check(CLI::Range(1, 256));
  app.add_option("--heavy-queue", heavy_queue,
                 "Heavy calls waiting for a slot; more are refused with RESOURCE_EXHAUSTED "
                 "(-1: four times --heavy-calls)")
      ->default_val(heavy_queue)->check(CLI::Range(-1, 4096));
  app.add_option("--max-call-seconds", max_call_seconds,
                 "A heavy call still running after this long is cancelled, client deadline "
                 "or not")
      ->default_val(max_call_seconds)->check(CLI::Range(1, 7 * 24 * 3600));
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
                 "File holding the token clients must send (or set SHAPE_SERVER_TOKEN); "
                 "an empty token is an error");
  app.add_option("--auth", auth,
                 "What the token guards: writes = every call that changes the collection or "
                 "makes the server compute (ingest, query by mesh, delete, train, evaluate, "
                 "FSG); all = every call but health checks")
      ->default_val(auth)->check(CLI::IsMember({"writes", "all"}));
  app.add_option("--tls-cert", tls_cert, "PEM certificate chain: serve TLS instead of plaintext");
  app.add_option("--tls-key", tls_key, "PEM private key of --tls-cert");
  app.add_option("--port-file", port_file, "Write the bound port to this file once serving");
  app.add_option("--grace", grace,
                 "Seconds in-flight calls get to finish on SIGTERM; then they are cancelled")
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
    if (!token_file.empty()) {
      service_options.token = trim(readFile(token_file, "token"));
      if (service_options.token.empty()) {
        std::cerr << "error: the token file '" << token_file
                  << "' is empty: put a token in it (e.g. openssl rand -hex 32), or drop "
                     "--token-file to run without authentication on loopback\n";
        return 2;
      }
    } else if (const char* t = std::getenv("SHAPE_SERVER_TOKEN")) {
      service_options.token = trim(t);
      if (service_options.token.empty()) {
        std::cerr << "error: SHAPE_SERVER_TOKEN is set but empty: set it to a token, or "
                     "unset it to run without authentication on loopback\n";
        return 2;
      }
    }
    service_options.auth = shape::parseAuthMode(auth);
    if (service_options.auth == shape::AuthMode::kAll && service_options.token.empty()) {
      std::cerr << "error: --auth all needs a token (--token-file or SHAPE_SERVER_TOKEN)\n";
      return 2;
    }
    for (char c : service_options.token)
      if (static_cast<unsigned char>(c) < 0x21 || static_cast<unsigned char>(c) > 0x7e) {
        std::cerr << "error: the token must be printable ASCII without spaces\n";
        return 2;
      }
    if ((tls_cert.empty()) != (tls_key.empty())) {
      std::cerr << "error: --tls-cert and --tls-key go together\n";
      return 2;
    }
    service_options.limits.max_mesh_bytes = static_cast<int64_t>(max_mesh_mb) << 20;
    service_options.heavy_slots = heavy_calls;
    service_options.heavy_queue = heavy_queue < 0 ? 4 * heavy_calls : heavy_queue;
    service_options.max_call = std::chrono::seconds(max_call_seconds);
    if (!loopbackOnly(listen)) {
      if (tls_cert.empty())
        std::cerr << "warning: listening on " << listen
                  << " beyond loopback without TLS: tokens and meshes cross the network in "
                     "clear (--tls-cert/--tls-key)\n";
      if (service_options.token.empty())
        std::cerr << "warning: listening on " << listen
                  << " beyond loopback without a token: anyone who reaches the port can "
                     "ingest, delete and train (--token-file)\n";
    }
    options.index.kind = shape::parseIndexKind(index_kind);
    shape::setDescriptorChannels(options.pipeline, descriptor);
    if (options.pipeline.use_fsg) {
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
    const int handler_threads =
        service_options.heavy_slots + service_options.heavy_queue + threads;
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
    // Heavy calls hold at most slots + queue threads (admission refuses the rest at once),
    // so `threads` always stay for the cheap calls; plus gRPC's pollers.
    quota.SetMaxThreads(handler_threads + 4);
    builder.SetResourceQuota(quota);
    std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
    if (!server || port == 0) {
      std::cerr << "error: cannot listen on " << listen << " (address in use or invalid)\n";
      return 1;
    }
    const std::string host = listen.substr(0, listen.rfind(':'));
    std::cerr << "serving on " << host << ":" << port << (tls_cert.empty() ? "" : " (TLS)")
              << (service_options.token.empty()
                      ? ""
                      : service_options.auth == shape::AuthMode::kAll
                            ? ", token required for every call"
                            : ", token required for heavy calls")
              << ", " << service_options.heavy_slots << " heavy calls at once, "
              << service_options.heavy_queue << " queued\n";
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
    service.beginShutdown();
    // After --grace, gRPC cancels the calls still in flight and so does the service (its
    // Cancellations reach the solvers); a call that still has not returned 10 s later is
    // abandoned: the process exits without saving the index (the next start rebuilds it,
    // and SQLite rolls back what was not committed).
    std::mutex drain_mutex;
    std::condition_variable drain_cv;
    bool drained = false;
    std::thread enforcer([&] {
      std::unique_lock<std::mutex> lock(drain_mutex);
      if (drain_cv.wait_for(lock, std::chrono::seconds(grace), [&] { return drained; })) return;
      service.cancelAll();
      if (drain_cv.wait_for(lock, std::chrono::seconds(10), [&] { return drained; })) return;
      std::cerr << "error: calls still running " << grace + 10
                << " s after the signal; exiting without saving the index\n";
      std::_Exit(3);
    });
    server->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(grace));
    server->Wait();
    {
      std::lock_guard<std::mutex> lock(drain_mutex);
      drained = true;
    }
    drain_cv.notify_all();
    enforcer.join();
    collection.saveIndex();
    std::cerr << "stopped\n";
    return 0;
  } catch (const shape::Error& e) {
    std::cerr << "error (" << shape::errorCodeName(e.code()) << "): " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 1;
  }
}
