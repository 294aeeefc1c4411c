// How the server commands reach shape-server: the connection flags, the stub they call (the
// real channel's, opened by main on first use, or a test's fake) with per-call contexts, and
// what every server command shares: the error line of a failed call, file bytes, the JSON of
// stored records and the chunks of an ingest stream.
#pragma once

#include <grpcpp/grpcpp.h>

#include <cstddef>
#include <functional>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>

#include "shape_retrieval.grpc.pb.h"

namespace shape {

struct ConnectionArgs {
  std::string server = "127.0.0.1:50051";
  std::string token;    // sent as "authorization: Bearer <token>" on writes
  std::string tls_ca;   // PEM file: connect with TLS, trusting these roots
  double timeout = 60;  // seconds, per call (long calls get a multiple, see each command)
};

class Connection {
 public:
  using Stub = v1::ShapeRetrieval::StubInterface;
  using OpenStub = std::function<std::unique_ptr<Stub>(const ConnectionArgs&)>;

  // `open` makes the stub the first time a command asks for it (commands that compute
  // locally never do).
  Connection(ConnectionArgs args, OpenStub open);
  // Over a stub the caller keeps alive (a test's fake).
  Connection(ConnectionArgs args, Stub& stub);

  Stub& stub();
  // A context with the deadline (timeout x factor) and the token, when there is one (a server
  // with --auth all wants it on every call).
  std::unique_ptr<grpc::ClientContext> context(double factor = 1) const;
  const ConnectionArgs& args() const { return args_; }

 private:
  ConnectionArgs args_;
  OpenStub open_;
  std::unique_ptr<Stub> owned_;
  Stub* stub_ = nullptr;
  std::mutex mutex_;
};

// "OK", "NOT_FOUND", ... as the gRPC documentation spells them.
const char* codeName(grpc::StatusCode code);

// A failed call: "error: NOT_FOUND (5): <what>: no shape with id 7" on err; returns 1.
int fail(std::ostream& err, const grpc::Status& status, const std::string& what = "");

// The server refused a heavy call because every slot and queue place was taken.
bool isBusy(const grpc::Status& status);

// The bytes of a file; Error(kNotFound) when it cannot be read.
std::string readFile(const std::string& path);

nlohmann::json infoJson(const v1::ShapeInfo& info);
nlohmann::json vocabularyJson(const v1::VocabularyInfo& vocabulary);

// One shape on an ingest stream: its header with the first chunk, then 1 MiB chunks. *ok
// turns false once a write fails (the stream is then closed).
constexpr size_t kIngestChunk = 1 << 20;
template <class Writer>
void writeShape(Writer* w, const std::string& name, const std::string& label,
                const std::string& bytes, bool* ok) {
  v1::IngestChunk first;
  first.mutable_header()->set_name(name);
  first.mutable_header()->set_label(label);
  first.set_data(bytes.substr(0, kIngestChunk));
  *ok = w->Write(first);
  for (size_t off = kIngestChunk; *ok && off < bytes.size(); off += kIngestChunk) {
    v1::IngestChunk c;
    c.set_data(bytes.substr(off, kIngestChunk));
    *ok = w->Write(c);
  }
}

}  // namespace shape
