// shape-server's command line: the flags with their defaults and checks, and what they make
// of the service's and the collection's options.
#pragma once

#include <memory>
#include <string>
#include <thread>

#include "collection/collection.h"
#include "service.h"

namespace CLI {
class App;
}
namespace grpc {
class Server;
class ServerBuilder;
}  // namespace grpc

namespace shape {

struct ServerFlags {
  std::string db, listen = "127.0.0.1:50051", token_file, tls_cert, tls_key, port_file,
                  index_kind = "auto", auth = "writes", descriptor;
  int threads = 8, max_message_mb = 64, max_mesh_mb = 64, grace = 30,
      heavy_calls = static_cast<int>(std::max(1u, std::thread::hardware_concurrency())),
      heavy_queue = -1, max_call_seconds = 3600;
  double release_heap_after = 2;  // seconds without a heavy call before the free heap goes back
  CollectionOptions options;      // --max-vertices, --exact-below, ... land here directly
  // Whether --descriptor, --k-fraction, --edges-per-wavelength or --faces was given: if not,
  // an existing database's own feature options are used (adoptStoredFeatures).
  bool feature_flags_given = false;
  // The optional HTTP/JSON surface and web page (http_gateway.h); "" = off.
  std::string http, http_port_file;
  // Extraction workers (server/extraction_client.h, extraction_service.h).
  std::string role = "primary";  // --role: primary (owns the store) or worker (extracts)
  std::string workers;           // --workers: the workers' gRPC target ("" = extract here)
  int worker_calls = 16, worker_attempts = 3, cache_extractions = 0;
  double worker_timeout = 600;  // seconds per attempt
};

void addServerFlags(CLI::App& app, ServerFlags& flags);

// The service's options and the rest of the collection's (flags.options) from the parsed
// flags, reading the token file; warns on stderr about a listen address beyond loopback
// without TLS or a token. Returns 0, or exit code 2 with the message on stderr for a token or
// flag combination that cannot serve. Throws Error for an unreadable token file or a bad
// --descriptor.
int resolveServerFlags(ServerFlags& flags, ServiceOptions* service);

// When no feature flag was given and the database at --db exists with other feature options
// than the flags' defaults, takes those (when they read back exactly) and returns them; else
// "" and the options stay as they are (a mismatch is then refused when the database opens).
std::string adoptStoredFeatures(ServerFlags& flags);

// A file the server is given (the token, TLS key and certificate); Error(kNotFound) naming
// it as `what` when it cannot be read.
std::string readServerFile(const std::string& path, const char* what);

// Adds the listening port on --listen to `builder`, TLS with --tls-cert/--tls-key or
// plaintext, and the --max-message-mb limits; `*port` is the bound port once the server is
// built and started (0 when it could not listen). Throws Error for an unreadable TLS file.
void listenAsFlagsSay(grpc::ServerBuilder& builder, const ServerFlags& flags, int* port);

// listenAsFlagsSay, at most `handler_threads` handler threads (plus gRPC's pollers) under a
// resource quota named `quota_name`, then BuildAndStart: the running server, or nullptr after
// printing that it cannot listen on --listen. The services must be registered already.
std::unique_ptr<grpc::Server> startServer(grpc::ServerBuilder& builder, const ServerFlags& flags,
                                          const char* quota_name, int handler_threads, int* port);

// Writes `port` to --port-file (when given) through a rename, so a reader never sees half.
void writePortFile(const ServerFlags& flags, int port);

}  // namespace shape
