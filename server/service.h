// The gRPC service: a thin adapter from the contract in proto/ to shape::Collection. Each
// handler validates the request, calls the collection, fills the reply and returns a Status
// with a precise code; no exception leaves a handler.
#pragma once

#include <string>

#include <grpcpp/grpcpp.h>

#include "collection/collection.h"
#include "shape_retrieval.grpc.pb.h"
#include "util/error.h"

namespace shape {

// The one mapping from the core's error codes to gRPC status codes.
grpc::StatusCode statusCodeOf(ErrorCode code);
grpc::Status toStatus(const Error& error);

struct ServiceOptions {
  std::string token;  // when non-empty, writes need "authorization: Bearer <token>"
};

class ShapeService final : public v1::ShapeRetrieval::Service {
 public:
  ShapeService(Collection& collection, ServiceOptions options)
      : collection_(collection), options_(std::move(options)) {}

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
  grpc::Status authorize(grpc::ServerContext* context) const;
  Collection& collection_;
  ServiceOptions options_;
};

}  // namespace shape
