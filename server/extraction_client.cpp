#include "extraction_client.h"

#include <algorithm>
#include <iostream>
#include <thread>

#include "extraction_codec.h"
#include "extraction_service.h"
#include "util/error.h"

namespace shape {

using grpc::Status;
using grpc::StatusCode;

namespace {

// Whether a failed attempt is the worker's fault (try another) rather than the shape's.
bool retryable(const Status& s) {
  switch (s.error_code()) {
    case StatusCode::UNAVAILABLE:        // died, shutting down, unreachable
    case StatusCode::DEADLINE_EXCEEDED:  // this attempt's deadline: a slow or hung worker
    case StatusCode::INTERNAL:           // a transport failure or a malformed reply
    case StatusCode::UNKNOWN:
    case StatusCode::ABORTED:
    case StatusCode::CANCELLED:  // not by us (we check our own cancellation first)
      return true;
    case StatusCode::RESOURCE_EXHAUSTED:  // every slot of that worker taken
      return s.error_message().rfind("the server is busy", 0) == 0;
    default:
      return false;
  }
}

// The worker's answer for the shape itself, as the core's error.
Error shapeError(const Status& s) {
  const std::string m = s.error_message();
  const std::string numerical = "numerical failure: ";
  switch (s.error_code()) {
    case StatusCode::INVALID_ARGUMENT:
      if (m.rfind(numerical, 0) == 0)
        return Error(ErrorCode::kNumericalFailure, m.substr(numerical.size()));
      return Error(ErrorCode::kInvalidMesh, m);
    case StatusCode::RESOURCE_EXHAUSTED:
      return Error(ErrorCode::kResourceExhausted, m);
    case StatusCode::FAILED_PRECONDITION:
      return Error(ErrorCode::kFailedPrecondition, "extraction worker: " + m);
    case StatusCode::UNAUTHENTICATED:
    case StatusCode::PERMISSION_DENIED:
      return Error(ErrorCode::kFailedPrecondition,
                   "the extraction workers refuse the primary's token (" + m +
                       "): give primary and workers the same token");
    default:
      return Error(ErrorCode::kUnavailable, "extraction worker: " + m);
  }
}

}  // namespace

std::string ExtractionClient::serviceConfig() {
  return R"({"loadBalancingConfig":[{"round_robin":{}}],)"
         R"("healthCheckConfig":{"serviceName":""}})";
}

ExtractionClient::ExtractionClient(WorkerPoolOptions options, RetrievalOptions pipeline,
                                   bool keep_vectors, ShapeLimits limits)
    : options_(std::move(options)), limits_(limits) {
  request_options_.set_channels(descriptorChannelsName(pipeline));
  request_options_.set_features(describeFeatureOptions(pipeline));
  request_options_.set_keep_vectors(keep_vectors);
  grpc::ChannelArguments args;
  args.SetServiceConfigJSON(serviceConfig());
  args.SetMaxReceiveMessageSize(options_.max_message_mb << 20);
  args.SetMaxSendMessageSize(options_.max_message_mb << 20);
  // A hung worker's connection is dropped within one try's deadline, so that the next try
  // (which round_robin may pick among the ready workers only) does not wait on it again.
  const auto keepalive = std::clamp(
      std::min(options_.keepalive,
               std::chrono::duration_cast<std::chrono::milliseconds>(options_.attempt_timeout) / 2),
      std::chrono::milliseconds(1000), std::chrono::milliseconds(3600 * 1000));
  args.SetInt(GRPC_ARG_KEEPALIVE_TIME_MS, static_cast<int>(keepalive.count()));
  args.SetInt(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, static_cast<int>(keepalive.count()));
  args.SetInt(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
  args.SetInt(GRPC_ARG_HTTP2_MAX_PINGS_WITHOUT_DATA, 0);
  // Reconnect to a worker that came back within a second or two, not gRPC's default minutes.
  args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 500);
  args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 5000);
  channel_ = grpc::CreateCustomChannel(options_.target, grpc::InsecureChannelCredentials(), args);
  stub_ = v1::ShapeExtraction::NewStub(channel_);
}

int ExtractionClient::running() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return running_;
}

Status ExtractionClient::attempt(const IngestInput& in, const Cancellation& cancel,
                                 ShapeExtraction* out) const {
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + options_.attempt_timeout);
  // While every worker is down or unhealthy, wait (up to the deadline) for one to come back.
  context.set_wait_for_ready(true);
  if (!options_.token.empty()) context.AddMetadata("authorization", "Bearer " + options_.token);
  // The ingest's own cancellation (its client, deadline, shutdown) reaches the worker.
  std::mutex m;
  std::condition_variable cv;
  bool finished = false;
  std::thread watcher([&] {
    std::unique_lock<std::mutex> lock(m);
    while (!finished) {
      if (cancel.requested()) {
        context.TryCancel();
        return;
      }
      cv.wait_for(lock, std::chrono::milliseconds(50));
    }
  });
  Status status;
  try {
    auto stream = stub_->Extract(&context);
    v1::ExtractChunk chunk;
    chunk.mutable_header()->set_name(in.name);
    chunk.mutable_header()->set_format(in.format);
    *chunk.mutable_options() = request_options_;
    chunk.mutable_options()->set_collection_vertices(in.query_collection.vertices);
    chunk.mutable_options()->set_collection_faces(in.query_collection.faces);
    chunk.mutable_options()->set_collection_faces_high(in.query_collection.faces_high);
    size_t at = 0;
    bool writing = true;
    do {
      const size_t n = std::min(ExtractionService::kChunkBytes, in.bytes.size() - at);
      chunk.set_data(in.bytes.substr(at, n));
      at += n;
      writing = stream->Write(chunk);
      chunk.Clear();
    } while (writing && at < in.bytes.size());
    if (writing) stream->WritesDone();
    v1::ExtractReply reply;
    v1::ExtractSummary summary;
    std::string data;
    int64_t expected = -1;
    std::string malformed;
    while (stream->Read(&reply)) {
      if (expected < 0) {
        if (!reply.has_summary()) {
          malformed = "the worker's first reply carries no summary";
          context.TryCancel();
          break;
        }
        summary = reply.summary();
        try {
          expected = extractionDataBytes(summary, limits_.max_vertices);
        } catch (const Error& e) {
          malformed = e.what();
          context.TryCancel();
          break;
        }
        data.reserve(static_cast<size_t>(expected));
      }
      if (static_cast<int64_t>(data.size() + reply.data().size()) > expected) {
        malformed = "the worker sent more feature bytes than its summary announces";
        context.TryCancel();
        break;
      }
      data += reply.data();
    }
    status = stream->Finish();
    if (!malformed.empty()) {
      status = Status(StatusCode::INTERNAL, malformed);
    } else if (status.ok()) {
      *out = decodeExtraction(summary, data, limits_.max_vertices);
    }
  } catch (const Error& e) {
    status = Status(StatusCode::INTERNAL, e.what());
  }
  {
    std::lock_guard<std::mutex> lock(m);
    finished = true;
  }
  cv.notify_all();
  watcher.join();
  return status;
}

ShapeExtraction ExtractionClient::extract(const IngestInput& in, const Cancellation& cancel) const {
  {  // At most in_flight extractions at once; the rest wait here, cancellably.
    std::unique_lock<std::mutex> lock(mutex_);
    while (running_ >= options_.in_flight) {
      cancel.check("waiting for an extraction worker");
      freed_.wait_for(lock, std::chrono::milliseconds(50));
    }
    ++running_;
  }
  struct Release {
    const ExtractionClient* c;
    ~Release() {
      {
        std::lock_guard<std::mutex> lock(c->mutex_);
        --c->running_;
      }
      c->freed_.notify_one();
    }
  } release{this};

  Status last;
  for (int tries = 0; tries < options_.attempts; ++tries) {
    if (tries > 0) {  // a short pause: long enough for a dead worker's subchannel to go
      for (int i = 0; i < 2 * tries; ++i) {
        cancel.check("the extraction");
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
      }
    }
    cancel.check("the extraction");
    ShapeExtraction x;
    last = attempt(in, cancel, &x);
    if (last.ok()) return x;
    cancel.check("the extraction");
    if (!retryable(last)) throw shapeError(last);
    std::cerr << "extraction of '" << in.name << "' failed on a worker (try " << tries + 1 << " of "
              << options_.attempts << "): " << last.error_code() << " " << last.error_message()
              << "\n";
  }
  throw Error(ErrorCode::kUnavailable, "no extraction worker at " + options_.target +
                                           " computed the shape in " +
                                           std::to_string(options_.attempts) +
                                           " tries (last: " + last.error_message() + ")");
}

void configureWorkerServer(grpc::ServerBuilder& builder) {
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MIN_RECV_PING_INTERVAL_WITHOUT_DATA_MS, 1000);
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MAX_PING_STRIKES, 0);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
  builder.AddChannelArgument(GRPC_ARG_MAX_CONNECTION_AGE_MS, 60000);
  // An extraction in flight when the connection ages out still finishes.
  builder.AddChannelArgument(GRPC_ARG_MAX_CONNECTION_AGE_GRACE_MS, 3600 * 1000);
}

}  // namespace shape
