#include "worker_role.h"

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>
#include <grpcpp/resource_quota.h>

#include <chrono>
#include <cstdlib>
#include <iostream>

#include "extraction_service.h"
#include "shutdown_deadline.h"

namespace shape {

CollectionOptions primaryCollectionOptions(const ServerFlags& f, const ServiceOptions& service,
                                           std::unique_ptr<ExtractionClient>* client) {
  CollectionOptions options = f.options;
  client->reset();
  if (f.workers.empty()) return options;
  WorkerPoolOptions w;
  w.target = f.workers;
  w.token = service.token;
  w.attempt_timeout = std::chrono::milliseconds(static_cast<int64_t>(f.worker_timeout * 1000));
  w.attempts = f.worker_attempts;
  w.in_flight = f.worker_calls;
  w.max_message_mb = f.max_message_mb;
  ShapeLimits limits;
  limits.max_mesh_bytes = options.max_mesh_bytes;
  limits.max_vertices = options.max_vertices;
  *client = std::make_unique<ExtractionClient>(w, options.pipeline, options.keep_spectra, limits);
  ExtractionClient* c = client->get();
  options.extractor = [c](const IngestInput& in, const Cancellation& cancel) {
    return c->extract(in, cancel);
  };
  std::cerr << "extraction (ingest, query by mesh) goes to the workers at " << f.workers
            << " (round_robin, " << f.worker_calls << " at once, " << f.worker_timeout
            << " s per try, " << f.worker_attempts << " tries)\n";
  return options;
}

int serveWorker(const ServerFlags& f, const ServiceOptions& service_options,
                const sigset_t& signals) {
  ShapeLimits limits;
  limits.max_mesh_bytes = f.options.max_mesh_bytes;
  limits.max_vertices = f.options.max_vertices;
  ExtractionService service(service_options, f.options.pipeline, limits, f.cache_extractions,
                            !f.feature_flags_given);
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  builder.RegisterService(&service);
  configureWorkerServer(builder);
  int port = 0;
  std::unique_ptr<grpc::Server> server =
      startServer(builder, f, "shape-worker",
                  service_options.heavy_slots + service_options.heavy_queue + f.threads, &port);
  if (!server) return 1;
  const std::string host = f.listen.substr(0, f.listen.rfind(':'));
  std::cerr << "extraction worker serving on " << host << ":" << port
            << (f.tls_cert.empty() ? "" : " (TLS)")
            << (service_options.token.empty() ? "" : ", token required") << ", "
            << service_options.heavy_slots << " extractions at once, "
            << service_options.heavy_queue << " queued, features "
            << (f.feature_flags_given ? describeFeatureOptions(f.options.pipeline)
                                      : std::string("as each primary asks"))
            << "\n";
  writePortFile(f, port);
  grpc::HealthCheckServiceInterface* health = server->GetHealthCheckService();
  if (health) health->SetServingStatus(true);

  int sig = 0;
  sigwait(&signals, &sig);
  std::cerr << "signal " << sig << ": finishing in-flight extractions (up to " << f.grace
            << " s)\n";
  // NOT_SERVING first: primaries' health checks stop sending new work here.
  if (health) health->SetServingStatus(false);
  service.beginShutdown();
  ShutdownDeadline deadline(
      f.grace, [&] { service.cancelAll(); }, "extractions");
  server->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(f.grace));
  server->Wait();
  deadline.drained();
  std::cerr << "stopped after " << service.served() << " extractions\n";
  return 0;
}

}  // namespace shape
