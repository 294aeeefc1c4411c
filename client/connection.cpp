#include "connection.h"

#include <chrono>
#include <utility>

#include "util/error.h"
#include "util/file.h"

namespace shape {

Connection::Connection(ConnectionArgs args, OpenStub open)
    : args_(std::move(args)), open_(std::move(open)) {}

Connection::Connection(ConnectionArgs args, Stub& stub) : args_(std::move(args)), stub_(&stub) {}

Connection::Stub& Connection::stub() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!stub_) {
    owned_ = open_(args_);
    stub_ = owned_.get();
  }
  return *stub_;
}

std::unique_ptr<grpc::ClientContext> Connection::context(double factor) const {
  auto ctx = std::make_unique<grpc::ClientContext>();
  ctx->set_deadline(std::chrono::system_clock::now() +
                    std::chrono::milliseconds(static_cast<int64_t>(args_.timeout * factor * 1000)));
  if (!args_.token.empty()) ctx->AddMetadata("authorization", "Bearer " + args_.token);
  return ctx;
}

const char* codeName(grpc::StatusCode c) {
  switch (c) {
    case grpc::OK:
      return "OK";
    case grpc::CANCELLED:
      return "CANCELLED";
    case grpc::UNKNOWN:
      return "UNKNOWN";
    case grpc::INVALID_ARGUMENT:
      return "INVALID_ARGUMENT";
    case grpc::DEADLINE_EXCEEDED:
      return "DEADLINE_EXCEEDED";
    case grpc::NOT_FOUND:
      return "NOT_FOUND";
    case grpc::ALREADY_EXISTS:
      return "ALREADY_EXISTS";
    case grpc::PERMISSION_DENIED:
      return "PERMISSION_DENIED";
    case grpc::RESOURCE_EXHAUSTED:
      return "RESOURCE_EXHAUSTED";
    case grpc::FAILED_PRECONDITION:
      return "FAILED_PRECONDITION";
    case grpc::ABORTED:
      return "ABORTED";
    case grpc::OUT_OF_RANGE:
      return "OUT_OF_RANGE";
    case grpc::UNIMPLEMENTED:
      return "UNIMPLEMENTED";
    case grpc::INTERNAL:
      return "INTERNAL";
    case grpc::UNAVAILABLE:
      return "UNAVAILABLE";
    case grpc::DATA_LOSS:
      return "DATA_LOSS";
    case grpc::UNAUTHENTICATED:
      return "UNAUTHENTICATED";
    default:
      return "UNKNOWN";
  }
}

int fail(std::ostream& err, const grpc::Status& s, const std::string& what) {
  err << "error: " << codeName(s.error_code()) << " (" << static_cast<int>(s.error_code())
      << "): " << (what.empty() ? "" : what + ": ") << s.error_message() << "\n";
  return 1;
}

bool isBusy(const grpc::Status& s) {
  return s.error_code() == grpc::RESOURCE_EXHAUSTED &&
         s.error_message().rfind("the server is busy", 0) == 0;
}

std::string readFile(const std::string& path) {
  return readFileBytes(path, "file", ErrorCode::kNotFound);
}

nlohmann::json infoJson(const v1::ShapeInfo& s) {
  nlohmann::json j = {{"id", s.id()},
                      {"name", s.name()},
                      {"label", s.label()},
                      {"format", s.format()},
                      {"content_hash", s.content_hash()},
                      {"vertices", s.vertices()},
                      {"faces", s.faces()},
                      {"components", s.repairs().components()},
                      {"mesh_bytes", s.mesh_bytes()},
                      {"created_at", s.created_at()},
                      {"eigenpairs", s.eigenpairs()},
                      {"max_residual", s.max_residual()},
                      {"has_histogram", s.has_histogram()}};
  j["metadata"] = nlohmann::json::object();
  for (const auto& [k, v] : s.metadata()) j["metadata"][k] = v;
  return j;
}

nlohmann::json vocabularyJson(const v1::VocabularyInfo& v) {
  return {{"id", v.id()},
          {"size", v.size()},
          {"dimension", v.dimension()},
          {"s", v.s()},
          {"samples", v.samples()},
          {"inertia", v.inertia()},
          {"options", v.options()},
          {"active", v.active()},
          {"histograms", v.histograms()},
          {"created_at", v.created_at()},
          {"spectrum", v.spectrum()},
          {"spectrum_weight", v.spectrum_weight()},
          {"geodesic", v.geodesic()},
          {"geodesic_weight", v.geodesic_weight()}};
}

}  // namespace shape
