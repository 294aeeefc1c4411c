// The optional HTTP/JSON surface of shape-server (--http) and the web page it serves.
//
// Every API route makes its call on the gRPC server's own in-process channel, so it runs the
// very handler a gRPC client's call runs: the same token check (the request's Authorization
// header is passed on as the call's `authorization` metadata), request bounds, admission
// control, mesh and message limits, time limit and error codes. A failed call answers with
// the HTTP status of httpStatusOf() and the JSON body of errorJson() (http_status.h); replies
// are the proto's messages in protobuf's JSON mapping (field names as in the .proto, int64 as
// strings, every field printed).
//
// Routes (ids are positive integers; k, limit, after are integers):
//   GET    /api/stats                             Stats
//   GET    /api/shapes?after=&limit=&label=       List (one page)
//   GET    /api/shapes/ID                         Get (without the mesh)
//   GET    /api/shapes/ID/mesh                    the stored mesh file (its format in the
//                                                 X-Shape-Format header)
//   DELETE /api/shapes/ID                         Delete
//   POST   /api/shapes?name=&label=&format=       Ingest; the body is the mesh file
//   GET    /api/query?id=&k=&exact=               Query by a stored shape
//   POST   /api/query?k=&exact=&as_sent=&format=  Query by mesh; the body is the mesh file
//   POST   /api/train                             TrainVocabulary; the body is a TrainRequest
//                                                 in JSON (empty = the server's defaults)
//   POST   /api/evaluate                          Evaluate
// Everything else under / is the page (http_assets.h).
#pragma once

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>

namespace shape {

struct HttpOptions {
  std::string address;                  // host:port (port 0 picks a free one); [::1]:port for IPv6
  std::string tls_cert, tls_key;        // PEM files: serve HTTPS; both empty: plain HTTP
  int threads = 16;                     // connections served at once (each blocks on its call)
  int64_t max_body_bytes = 65 << 20;    // larger request bodies: 413 before they are read
  std::chrono::seconds max_call{3600};  // the in-process calls' deadline
};

class HttpGateway {
 public:
  // Binds `options.address` and starts serving on its own threads, calling `server`.
  // Throws Error(kUnavailable) when the address cannot be bound or TLS cannot be set up.
  HttpGateway(grpc::Server& server, const HttpOptions& options);
  ~HttpGateway();  // stop() and wait for the requests in flight
  HttpGateway(const HttpGateway&) = delete;
  HttpGateway& operator=(const HttpGateway&) = delete;

  int port() const { return port_; }
  bool tls() const { return tls_; }
  // Stops taking connections; requests in flight finish (their calls end as the gRPC
  // server's shutdown decides).
  void stop();

 private:
  class Impl;
  std::unique_ptr<Impl> impl_;
  std::thread thread_;
  int port_ = 0;
  bool tls_ = false;
};

}  // namespace shape
