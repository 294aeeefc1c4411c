#include "server_flags.h"

#include <grpcpp/resource_quota.h>
#include <grpcpp/security/server_credentials.h>
#include <grpcpp/server.h>
#include <grpcpp/server_builder.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>

#include "util/file.h"

namespace shape {
namespace {

std::string trim(std::string s) {
  while (!s.empty() &&
         (s.back() == '\n' || s.back() == '\r' || s.back() == ' ' || s.back() == '\t'))
    s.pop_back();
  size_t first = 0;
  while (first < s.size() && (s[first] == ' ' || s[first] == '\t')) ++first;
  return s.substr(first);
}

// Whether a listen address only reaches this machine.
bool loopbackOnly(const std::string& listen) {
  const std::string host = listen.substr(0, listen.rfind(':'));
  return host == "127.0.0.1" || host == "localhost" || host == "[::1]" || host == "::1" ||
         host.rfind("127.", 0) == 0 || host.rfind("unix:", 0) == 0 || listen.rfind("unix:", 0) == 0;
}

}  // namespace

std::string readServerFile(const std::string& path, const char* what) {
  return readFileBytes(path, std::string(what) + " file", ErrorCode::kNotFound);
}

void listenAsFlagsSay(grpc::ServerBuilder& builder, const ServerFlags& f, int* port) {
  std::shared_ptr<grpc::ServerCredentials> creds = grpc::InsecureServerCredentials();
  if (!f.tls_cert.empty()) {
    grpc::SslServerCredentialsOptions ssl;
    ssl.pem_key_cert_pairs.push_back(
        {readServerFile(f.tls_key, "TLS key"), readServerFile(f.tls_cert, "TLS certificate")});
    creds = grpc::SslServerCredentials(ssl);
  }
  *port = 0;
  builder.AddListeningPort(f.listen, creds, port);
  builder.SetMaxReceiveMessageSize(f.max_message_mb << 20);
  builder.SetMaxSendMessageSize(f.max_message_mb << 20);
}

std::unique_ptr<grpc::Server> startServer(grpc::ServerBuilder& builder, const ServerFlags& f,
                                          const char* quota_name, int handler_threads, int* port) {
  listenAsFlagsSay(builder, f, port);
  grpc::ResourceQuota quota(quota_name);
  quota.SetMaxThreads(handler_threads + 4);  // + gRPC's pollers
  builder.SetResourceQuota(quota);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (!server || *port == 0) {
    std::cerr << "error: cannot listen on " << f.listen << " (address in use or invalid)\n";
    return nullptr;
  }
  return server;
}

void writePortFile(const ServerFlags& f, int port) {
  if (f.port_file.empty()) return;
  const std::string tmp = f.port_file + ".tmp";
  std::ofstream(tmp) << port << "\n";
  std::rename(tmp.c_str(), f.port_file.c_str());
}

void addServerFlags(CLI::App& app, ServerFlags& f) {
  CollectionOptions& options = f.options;
  app.add_option("--db", f.db,
                 "SQLite database file (created when missing); required with --role primary");
  app.add_option("--listen", f.listen, "Address to serve on (host:port; port 0 picks a free one)")
      ->default_val(f.listen);
  app.add_option("--threads", f.threads,
                 "Threads for cheap calls (health, Stats, Get, List, query by id), served "
                 "beside the heavy ones")
      ->default_val(f.threads)
      ->check(CLI::Range(1, 1024));
  app.add_option("--heavy-calls", f.heavy_calls,
                 "Heavy calls (ingest, query by mesh, delete, train, evaluate, FSG) computing "
                 "at once; default: the machine's cores")
      ->default_val(f.heavy_calls)
      ->check(CLI::Range(1, 256));
  app.add_option("--heavy-queue", f.heavy_queue,
                 "Heavy calls waiting for a slot; more are refused with RESOURCE_EXHAUSTED "
                 "(-1: four times --heavy-calls)")
      ->default_val(f.heavy_queue)
      ->check(CLI::Range(-1, 4096));
  app.add_option("--max-call-seconds", f.max_call_seconds,
                 "A heavy call still running after this long is cancelled, client deadline "
                 "or not")
      ->default_val(f.max_call_seconds)
      ->check(CLI::Range(1, 7 * 24 * 3600));
  app.add_option("--release-heap-after", f.release_heap_after,
                 "Seconds without a heavy call after which the memory freed by the last ones "
                 "goes back to the system (0 = keep it for the next call)")
      ->default_val(f.release_heap_after)
      ->check(CLI::Range(0.0, 86400.0));
  app.add_option("--max-message-mb", f.max_message_mb, "Largest gRPC message, MiB")
      ->default_val(f.max_message_mb)
      ->check(CLI::Range(1, 2047));
  app.add_option("--max-mesh-mb", f.max_mesh_mb, "Largest mesh file, MiB")
      ->default_val(f.max_mesh_mb)
      ->check(CLI::Range(1, 4096));
  app.add_option("--max-vertices", options.max_vertices, "Largest mesh, vertices after reading")
      ->default_val(options.max_vertices)
      ->check(CLI::Range(3, 100000000));
  app.add_option("--index", f.index_kind, "Candidate index: auto, exact, kdtree, kmeans")
      ->default_val(f.index_kind)
      ->check(CLI::IsMember({"auto", "exact", "kdtree", "kmeans"}));
  app.add_option("--exact-below", options.index.exact_below,
                 "With --index auto: brute force below this many shapes")
      ->default_val(options.index.exact_below)
      ->check(CLI::NonNegativeNumber);
  app.add_option("--checks", options.index.checks,
                 "Points the index trees visit per search (more: higher recall, slower)")
      ->default_val(options.index.checks)
      ->check(CLI::Range(1, 1000000));
  app.add_option("--candidates", options.candidates, "Index candidates re-ranked exactly")
      ->default_val(options.candidates)
      ->check(CLI::Range(1, 1000000));
  f.descriptor = descriptorChannelsName(options.pipeline);
  // Feature options: a new database gets them; an existing one is opened with those it was
  // made with when none of these is given, and refuses a server given others.
  CLI::Option* feature_flags[] = {
      app.add_option("--descriptor", f.descriptor,
                     "Point signatures of a new database (sgws, hks, wks, sihks, or several "
                     "joined by +)")
          ->default_val(f.descriptor),
      app.add_option("--k-fraction", options.pipeline.k_fraction,
                     "Eigenpairs of a new database: at most this fraction of each mesh's "
                     "vertices (0 = no cap)")
          ->default_val(options.pipeline.k_fraction)
          ->check(CLI::Range(0.0, 1.0)),
      app.add_option("--edges-per-wavelength", options.pipeline.edges_per_wavelength,
                     "Eigenpairs of a new database: only those whose wavelength spans at least S "
                     "mean edge lengths of the mesh (0 = off)")
          ->default_val(options.pipeline.edges_per_wavelength)
          ->check(CLI::Range(0.0, 100.0)),
      app.add_option("--faces", options.pipeline.prepare.target_faces,
                     "Meshes of a new database (ingests and queries by mesh) are decimated to at "
                     "most N faces first, keeping their topology (0 = as sent)")
          ->default_val(options.pipeline.prepare.target_faces)
          ->check(CLI::Range(0, 100000000)),
      app.add_option("--geodesic-faces", options.pipeline.geodesic_faces,
                     "Geodesic channel's features of a new database: computed on a copy of each "
                     "mesh simplified to at most F faces (0 = none)")
          ->default_val(options.pipeline.geodesic_faces)
          ->check(CLI::Range(0, 100000))
          ->check([](const std::string& v) {
            return v == "1" || v == "2" || v == "3" ? std::string("0 or at least 4")
                                                    : std::string();
          }),
  };
  app.parse_complete_callback([&f, feature_flags] {
    f.feature_flags_given = false;
    for (const CLI::Option* o : feature_flags) f.feature_flags_given |= o->count() > 0;
  });
  app.footer(
      "An existing database is opened with the feature options it was made with (--descriptor, "
      "--k-fraction, --edges-per-wavelength, --faces, --geodesic-faces) unless one of them is "
      "given; then they "
      "must all match it.");
  app.add_option("--local-scale", options.pipeline.local_scale,
                 "Local scaling: read each histogram distance in units of the two shapes' "
                 "distances to their N-th nearest stored shape (0 = off)")
      ->default_val(options.pipeline.local_scale)
      ->check(CLI::Range(0, 1000));
  app.add_option("--expand", options.pipeline.query_expansion,
                 "Query expansion: also average the distances of the query's N nearest (0 = off)")
      ->default_val(options.pipeline.query_expansion)
      ->check(CLI::Range(0, 20));
  app.add_option("--diffuse", options.pipeline.diffusion.neighbours,
                 "Diffusion re-ranking over each query's nearest shapes, N neighbours per node "
                 "(0 = off)")
      ->default_val(options.pipeline.diffusion.neighbours)
      ->check(CLI::Range(0, 100));
  app.add_option("--diffuse-alpha", options.pipeline.diffusion.alpha,
                 "Diffusion's alpha (0.01 to 0.99): how far the ranking spreads along the graph")
      ->default_val(options.pipeline.diffusion.alpha)
      ->check(CLI::Range(0.01, 0.99));
  app.add_option("--diffuse-pool", options.pipeline.diffusion.pool,
                 "Nearest shapes that form each query's diffusion graph")
      ->default_val(options.pipeline.diffusion.pool)
      ->check(CLI::Range(2, 5000));
  app.add_option("--spectrum", options.pipeline.pyramid.spectrum,
                 "Spectrum channel of new vocabularies: up to N eigenvalues compared beside the "
                 "histograms (0 = none)")
      ->default_val(options.pipeline.pyramid.spectrum)
      ->check(CLI::Range(0, 1000));
  app.add_option("--geodesic", options.pipeline.pyramid.geodesic,
                 "Geodesic channel of new vocabularies: the N largest eigenvalues of the geodesic "
                 "distance kernel compared beside the histograms (0 = none; at most 100)")
      ->default_val(options.pipeline.pyramid.geodesic)
      ->check(CLI::Range(0, kGeodesicTerms));
  app.add_option("--global-weight", options.pipeline.pyramid.global_weight,
                 "New vocabularies weight each global channel (spectrum, geodesic) at this "
                 "fraction of a descriptor channel's mean distance")
      ->default_val(options.pipeline.pyramid.global_weight)
      ->check(CLI::Range(0.0, 100.0));
  app.add_flag("--keep-spectra", options.keep_spectra, "Store whole eigenvector matrices too");
  app.add_option("--token-file", f.token_file,
                 "File holding the token clients must send (or set SHAPE_SERVER_TOKEN); "
                 "an empty token is an error");
  app.add_option("--auth", f.auth,
                 "What the token guards: writes = every call that changes the collection or "
                 "makes the server compute (ingest, query by mesh, delete, train, evaluate, "
                 "FSG); all = every call but health checks")
      ->default_val(f.auth)
      ->check(CLI::IsMember({"writes", "all"}));
  app.add_option("--tls-cert", f.tls_cert, "PEM certificate chain: serve TLS instead of plaintext");
  app.add_option("--tls-key", f.tls_key, "PEM private key of --tls-cert");
  app.add_option("--port-file", f.port_file, "Write the bound port to this file once serving");
  app.add_option("--grace", f.grace,
                 "Seconds in-flight calls get to finish on SIGTERM; then they are cancelled")
      ->default_val(f.grace)
      ->check(CLI::Range(0, 3600));
  app.add_option("--http", f.http,
                 "Also serve the HTTP/JSON API and the web page on this address (host:port; "
                 "port 0 picks a free one), with the same token, TLS and limits; off by default");
  app.add_option("--http-port-file", f.http_port_file,
                 "Write the bound HTTP port to this file once serving");
  app.add_option("--role", f.role,
                 "primary: owns the database and serves ShapeRetrieval; worker: serves "
                 "ShapeExtraction (mesh in, features out) to primaries and stores nothing")
      ->default_val(f.role)
      ->check(CLI::IsMember({"primary", "worker"}));
  app.add_option("--workers", f.workers,
                 "Primary: send ingest extraction to these workers, a gRPC target "
                 "(dns:///shape-worker:50052, ipv4:127.0.0.1:5001,127.0.0.1:5002), balanced "
                 "round_robin over the healthy ones; default: extract in this process");
  app.add_option("--worker-calls", f.worker_calls,
                 "With --workers: extractions in flight at once (ingests admitted at once, "
                 "and shapes in flight per IngestBatch stream)")
      ->default_val(f.worker_calls)
      ->check(CLI::Range(1, 4096));
  app.add_option("--worker-timeout", f.worker_timeout,
                 "With --workers: seconds one worker gets for one shape before it is tried "
                 "on another")
      ->default_val(f.worker_timeout)
      ->check(CLI::Range(0.1, 86400.0));
  app.add_option("--worker-attempts", f.worker_attempts,
                 "With --workers: workers tried per shape before the ingest fails UNAVAILABLE")
      ->default_val(f.worker_attempts)
      ->check(CLI::Range(1, 100));
  app.add_option("--cache-extractions", f.cache_extractions,
                 "Worker: keep the last N extractions in memory, so the same mesh again costs "
                 "no compute (re-ingesting into a rebuilt primary; benchmarks); 0 = off")
      ->default_val(f.cache_extractions)
      ->check(CLI::Range(0, 10000000));
}

int resolveServerFlags(ServerFlags& f, ServiceOptions* service) {
  if (!f.token_file.empty()) {
    service->token = trim(readServerFile(f.token_file, "token"));
    if (service->token.empty()) {
      std::cerr << "error: the token file '" << f.token_file
                << "' is empty: put a token in it (e.g. openssl rand -hex 32), or drop "
                   "--token-file to run without authentication on loopback\n";
      return 2;
    }
  } else if (const char* t = std::getenv("SHAPE_SERVER_TOKEN")) {
    service->token = trim(t);
    if (service->token.empty()) {
      std::cerr << "error: SHAPE_SERVER_TOKEN is set but empty: set it to a token, or "
                   "unset it to run without authentication on loopback\n";
      return 2;
    }
  }
  service->auth = parseAuthMode(f.auth);
  if (service->auth == AuthMode::kAll && service->token.empty()) {
    std::cerr << "error: --auth all needs a token (--token-file or SHAPE_SERVER_TOKEN)\n";
    return 2;
  }
  for (char c : service->token)
    if (static_cast<unsigned char>(c) < 0x21 || static_cast<unsigned char>(c) > 0x7e) {
      std::cerr << "error: the token must be printable ASCII without spaces\n";
      return 2;
    }
  if ((f.tls_cert.empty()) != (f.tls_key.empty())) {
    std::cerr << "error: --tls-cert and --tls-key go together\n";
    return 2;
  }
  service->limits.max_mesh_bytes = static_cast<int64_t>(f.max_mesh_mb) << 20;
  service->heavy_slots = f.heavy_calls;
  service->heavy_queue = f.heavy_queue < 0 ? 4 * f.heavy_calls : f.heavy_queue;
  service->max_call = std::chrono::seconds(f.max_call_seconds);
  service->release_heap_after =
      std::chrono::milliseconds(static_cast<int64_t>(f.release_heap_after * 1000));
  if (!loopbackOnly(f.listen)) {
    if (f.tls_cert.empty())
      std::cerr << "warning: listening on " << f.listen
                << " beyond loopback without TLS: tokens and meshes cross the network in "
                   "clear (--tls-cert/--tls-key)\n";
    if (service->token.empty())
      std::cerr << "warning: listening on " << f.listen
                << " beyond loopback without a token: anyone who reaches the port can "
                   "ingest, delete and train (--token-file)\n";
  }
  if (!f.http.empty() && !loopbackOnly(f.http)) {
    if (f.tls_cert.empty())
      std::cerr << "warning: --http " << f.http
                << " beyond loopback without TLS: tokens and meshes cross the network in "
                   "clear (--tls-cert/--tls-key)\n";
    if (service->token.empty())
      std::cerr << "warning: --http " << f.http
                << " beyond loopback without a token: anyone who reaches the port can "
                   "delete shapes and make the server compute (--token-file)\n";
  }
  f.options.index.kind = parseIndexKind(f.index_kind);
  setDescriptorChannels(f.options.pipeline, f.descriptor);
  if (f.options.pipeline.use_fsg) {
    std::cerr << "error: --descriptor fsg is for evaluate --local; the server's FSG calls "
                 "are Register, Correspond and Segment\n";
    return 2;
  }
  f.options.max_mesh_bytes = static_cast<int64_t>(f.max_mesh_mb) << 20;
  if (f.role == "worker") {
    if (!f.db.empty() || !f.workers.empty()) {
      std::cerr << "error: a worker (--role worker) stores nothing and has no workers: drop "
                   "--db and --workers\n";
      return 2;
    }
  } else {
    if (f.db.empty()) {
      std::cerr << "error: --db is required (the primary's database)\n";
      return 2;
    }
    if (!f.workers.empty()) service->remote_ingests = f.worker_calls;
  }
  return 0;
}

std::string adoptStoredFeatures(ServerFlags& f) {
  if (f.feature_flags_given || f.db.empty()) return "";
  const std::string stored = Collection::storedFeatures(f.db);
  if (stored.empty() || stored == describeFeatureOptions(f.options.pipeline)) return "";
  try {
    f.options.pipeline = withFeatureOptions(f.options.pipeline, stored);
  } catch (const Error&) {
    return "";  // the collection refuses it, naming both descriptions
  }
  return stored;
}

}  // namespace shape
