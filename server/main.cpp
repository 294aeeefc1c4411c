// shape-server: thin main. Parses the flags (server_flags.h), opens the collection, serves
// gRPC until SIGTERM or SIGINT, then stops taking heavy calls, lets in-flight calls finish for
// up to --grace seconds, cancels the rest, and saves the index.
#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <grpcpp/resource_quota.h>
#include <signal.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdlib>
#include <iostream>

#include "collection/collection.h"
#include "http_start.h"
#include "server_flags.h"
#include "service.h"
#include "shutdown_deadline.h"
#include "util/allocator.h"
#include "worker_role.h"

namespace {

// Serves until one of `signals` arrives; the exit code.
int serve(shape::ServerFlags f, const shape::ServiceOptions& service_options,
          const sigset_t& signals) {
  std::cerr << "opening " << f.db << "\n";
  const std::string adopted = shape::adoptStoredFeatures(f);
  if (!adopted.empty())
    std::cerr << "feature options of the database: " << adopted
              << " (new shapes get them too; --descriptor, --k-fraction, "
                 "--edges-per-wavelength or --faces would have to match them)\n";
  std::unique_ptr<shape::ExtractionClient> workers;
  shape::Collection collection(f.db, shape::primaryCollectionOptions(f, service_options, &workers));
  const auto stats = collection.stats();
  std::cerr << stats.shapes << " shapes, " << stats.vocabularies << " vocabularies"
            << (stats.active ? ", active vocabulary " + std::to_string(stats.active->id) : "")
            << ", index " << stats.index << "\n";

  shape::ShapeService service(collection, service_options);
  const int handler_threads = service_options.heavy_slots + service_options.heavy_queue + f.threads;
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  builder.RegisterService(&service);
  // Heavy calls hold at most slots + queue threads (admission refuses the rest at once),
  // so `threads` always stay for the cheap calls.
  int port = 0;
  std::unique_ptr<grpc::Server> server =
      shape::startServer(builder, f, "shape-server", handler_threads, &port);
  if (!server) return 1;
  const std::string host = f.listen.substr(0, f.listen.rfind(':'));
  std::cerr << "serving on " << host << ":" << port << (f.tls_cert.empty() ? "" : " (TLS)")
            << (service_options.token.empty() ? ""
                : service_options.auth == shape::AuthMode::kAll
                    ? ", token required for every call"
                    : ", token required for heavy calls")
            << ", " << service_options.heavy_slots << " heavy calls at once, "
            << service_options.heavy_queue << " queued\n";
  shape::writePortFile(f, port);
  grpc::HealthCheckServiceInterface* health = server->GetHealthCheckService();
  if (health) health->SetServingStatus(true);
  std::unique_ptr<shape::HttpGateway> http;  // --http: the same calls over HTTP/JSON
  if (!f.http.empty() && !(http = shape::startHttpGateway(*server, f, service_options))) return 1;

  int sig = 0;
  sigwait(&signals, &sig);
  std::cerr << "signal " << sig << ": finishing in-flight calls (up to " << f.grace << " s)\n";
  if (health) health->SetServingStatus(false);
  collection.beginShutdown();
  service.beginShutdown();
  // After --grace, gRPC cancels the calls still in flight and so does the service (its
  // Cancellations reach the solvers); a call that still has not returned 10 s later is
  // abandoned: the process exits without saving the index (the next start rebuilds it,
  // and SQLite rolls back what was not committed).
  shape::ShutdownDeadline deadline(
      f.grace, [&] { service.cancelAll(); }, "calls", "; exiting without saving the index");
  if (http) http->stop();  // no new HTTP requests; those in flight end with their calls
  server->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(f.grace));
  server->Wait();
  deadline.drained();
  collection.saveIndex();
  std::cerr << "stopped\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  shape::tuneAllocatorForLargeMatrices();
  CLI::App app{"shape-server: the non-rigid 3D shape retrieval service (gRPC over SQLite + FLANN)"};
  shape::ServerFlags flags;
  shape::addServerFlags(app, flags);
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
    if (const int code = shape::resolveServerFlags(flags, &service_options)) return code;
    if (flags.role == "worker") return shape::serveWorker(flags, service_options, signals);
    return serve(flags, service_options, signals);
  } catch (const shape::Error& e) {
    std::cerr << "error (" << shape::errorCodeName(e.code()) << "): " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 1;
  }
}
