// The gRPC service: a thin adapter from the contract in proto/ to shape::Collection. Each
// handler authorises the call, checks every request field (request_checks.h), passes heavy
// calls through admission control (admission.h), calls the collection with a Cancellation
// tied to the call (client cancel, deadline, the server's own time limit, shutdown), fills
// the reply and returns a Status with a precise code; no exception leaves a handler.
#pragma once

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "admission.h"
#include "collection/collection.h"
#include "request_checks.h"
#include "shape_retrieval.grpc.pb.h"
#include "util/cancel.h"
#include "util/error.h"

namespace shape {

// The one mapping from the core's error codes to gRPC status codes.
grpc::StatusCode statusCodeOf(ErrorCode code);
grpc::Status toStatus(const Error& error);

enum class AuthMode {
  kWrites,  // the token guards every call that changes the collection or makes the server
            // compute on a client's input (Ingest, IngestBatch, Delete, TrainVocabulary,
            // Query by mesh, Evaluate, Register, Correspond, Segment)
  kAll,     // the token guards every call (health checks excepted)
};
AuthMode parseAuthMode(const std::string& name);  // "writes" or "all"

struct ServiceOptions {
  std::string token;  // "" = no authentication (loopback development only)
  AuthMode auth = AuthMode::kWrites;
  RequestLimits limits;
  int heavy_slots = 2;                  // heavy calls computing at once
  int heavy_queue = 8;                  // heavy calls waiting for a slot; more: RESOURCE_EXHAUSTED
  std::chrono::seconds max_call{3600};  // a heavy call running longer is cancelled
};

class ShapeService final : public v1::ShapeRetrieval::Service {
 public:
  ShapeService(Collection& collection, ServiceOptions options);
  ~ShapeService() override;

  // Refuses new heavy calls (UNAVAILABLE) from now on.
  void beginShutdown();
  // Cancels every heavy call still running (after --grace).
  void cancelAll();
  const Admission& admission() const { return admission_; }

  grpc::Status Ingest(grpc::ServerContext* context, grpc::ServerReader<v1::IngestChunk>* reader,
                      v1::IngestReply* reply) override;
  grpc::Status IngestBatch(
      grpc::ServerContext* context,
      grpc::ServerReaderWriter<v1::IngestReply, v1::IngestChunk>* stream) override;
  grpc::Status Query(grpc::ServerContext* context, const v1::QueryRequest* request,
                     v1::QueryReply* reply) override;
  grpc::Status Get(grpc::ServerContext* context, const v1::GetRequest* request,
                   v1::ShapeInfo* reply) override;
  grpc::Status List(grpc::ServerContext* context, const v1::ListRequest* request,
                    v1::ListReply* reply) override;
  grpc::Status Delete(grpc::ServerContext* context, const v1::DeleteRequest* request,
                      v1::DeleteReply* reply) override;
  grpc::Status TrainVocabulary(grpc::ServerContext* context, const v1::TrainRequest* request,
                               v1::TrainReply* reply) override;
  grpc::Status Stats(grpc::ServerContext* context, const v1::StatsRequest* request,
                     v1::StatsReply* reply) override;
  grpc::Status Evaluate(grpc::ServerContext* context, const v1::EvaluateRequest* request,
                        v1::EvaluateReply* reply) override;
  grpc::Status Register(grpc::ServerContext* context, const v1::RegisterRequest* request,
                        v1::RegisterReply* reply) override;
  grpc::Status Correspond(grpc::ServerContext* context, const v1::CorrespondRequest* request,
                          v1::CorrespondReply* reply) override;
  grpc::Status Segment(grpc::ServerContext* context, const v1::SegmentRequest* request,
                       v1::SegmentReply* reply) override;

 private:
  enum class Access { kRead, kWrite };
  class HeavyCall;

  grpc::Status authorize(grpc::ServerContext* context, Access access) const;
  // Authorises, validates (before any work), admits and runs a heavy call's body with its
  // HeavyCall (the call's Cancellation).
  template <class V, class F>
  grpc::Status heavy(grpc::ServerContext* context, V&& validate, F&& body);
  // Authorises and runs a cheap call's body.
  template <class F>
  grpc::Status cheap(grpc::ServerContext* context, Access access, F&& body);
  void watchdog();

  Collection& collection_;
  ServiceOptions options_;
  Admission admission_;
  Cancellation shutdown_;  // fired by cancelAll()
  // Heavy calls in flight and when each must end; the watchdog cancels the overdue ones
  // (also those blocked reading a stream, which no Cancellation check reaches).
  std::mutex calls_mutex_;
  std::condition_variable calls_changed_;
  std::map<grpc::ServerContext*, std::chrono::steady_clock::time_point> calls_;
  bool stop_watchdog_ = false;
  std::thread watchdog_;
};

}  // namespace shape
