#include "extraction_service.h"

#include <algorithm>
#include <functional>

#include "extraction_codec.h"
#include "mesh/read_mesh.h"
#include "request_checks.h"

namespace shape {

using grpc::Status;
using grpc::StatusCode;

ExtractionService::ExtractionService(ServiceOptions options, RetrievalOptions pipeline,
                                     ShapeLimits limits, int cache_entries, bool follow_primary)
    : options_(std::move(options)),
      pipeline_(std::move(pipeline)),
      limits_(limits),
      guard_(options_),
      cache_entries_(cache_entries),
      follow_primary_(follow_primary) {}

namespace {

uint64_t fnv1a(const std::string& s) {
  uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  return h;
}

}  // namespace

int64_t ExtractionService::cacheHits() const {
  std::lock_guard<std::mutex> lock(cache_mutex_);
  return cache_hits_;
}

std::optional<ExtractionService::Cached> ExtractionService::cached(const std::string& key) const {
  std::lock_guard<std::mutex> lock(cache_mutex_);
  auto it = cache_.find(key);
  if (it == cache_.end()) return std::nullopt;
  ++cache_hits_;
  return it->second;
}

void ExtractionService::remember(const std::string& key, Cached value) {
  std::lock_guard<std::mutex> lock(cache_mutex_);
  if (!cache_.emplace(key, std::move(value)).second) return;
  cache_order_.push_back(key);
  while (static_cast<int>(cache_order_.size()) > cache_entries_) {
    cache_.erase(cache_order_.front());
    cache_order_.pop_front();
  }
}

Status ExtractionService::Extract(
    grpc::ServerContext* context,
    grpc::ServerReaderWriter<v1::ExtractReply, v1::ExtractChunk>* stream) {
  return guard_.heavy(
      context, guard_.admission(), [] {},
      [&](const CallGuard::HeavyCall& call) -> Status {
        v1::ExtractChunk chunk;
        if (!stream->Read(&chunk)) {
          if (call.gone()) return call.cancelled("the extraction ended before its mesh arrived");
          return Status(StatusCode::INVALID_ARGUMENT, "the extraction stream was empty");
        }
        if (!chunk.has_header() || !chunk.has_options())
          return Status(StatusCode::INVALID_ARGUMENT,
                        "the first message of an extraction must carry a header and options");
        checkHeader(chunk.header());
        const v1::ExtractOptions request = chunk.options();
        if (request.channels().empty())
          return Status(StatusCode::INVALID_ARGUMENT, "options.channels is required");
        RetrievalOptions pipeline = pipeline_;
        if (follow_primary_) {
          try {
            pipeline = withFeatureOptions(pipeline_, request.features());
          } catch (const Error& e) {
            return Status(
                StatusCode::FAILED_PRECONDITION,
                std::string("this worker cannot compute the primary's features: ") + e.what());
          }
        }
        setDescriptorChannels(pipeline, request.channels());
        if (pipeline.use_fsg)
          return Status(StatusCode::INVALID_ARGUMENT,
                        "options.channels fsg: extraction workers compute spectral channels");
        const std::string mine = describeFeatureOptions(pipeline);
        if (request.features() != mine)
          return Status(StatusCode::FAILED_PRECONDITION,
                        "this worker computes features '" + mine + "', the primary needs '" +
                            request.features() +
                            "' (run workers of the primary's version and build)");
        if (request.collection_vertices() < 0 || request.collection_faces() < 0 ||
            request.collection_faces_high() < 0)
          return Status(StatusCode::INVALID_ARGUMENT,
                        "options.collection_vertices, _faces and _faces_high must be >= 0");
        CollectionResolution collection;
        collection.vertices = request.collection_vertices();
        collection.faces = request.collection_faces();
        collection.faces_high = request.collection_faces_high();
        const std::string name = chunk.header().name();
        const std::string format = chunk.header().format();
        std::string bytes;
        do {
          if (chunk.has_header() && chunk.header().name() != name)
            return Status(StatusCode::INVALID_ARGUMENT, "Extract takes one shape");
          checkMeshSize(bytes.size() + chunk.data().size(), name, options_.limits);
          bytes += chunk.data();
        } while (stream->Read(&chunk));
        // Read() also ends when the call is cancelled: then the bytes are incomplete.
        if (call.gone()) return call.cancelled("the extraction ended before its mesh arrived");
        // The cache key: everything the extraction depends on (the name only through the
        // format it implies), the bytes by two independent 64-bit hashes and their length.
        std::string key;
        if (cache_entries_ > 0) {
          const std::string fmt = format.empty() ? formatFromPath(name) : format;
          key = fmt + '\n' + mine + '\n' + (request.keep_vectors() ? "v" : "-") + '\n' +
                std::to_string(collection.vertices) + ':' + std::to_string(collection.faces) + ':' +
                std::to_string(collection.faces_high) + '\n' + std::to_string(bytes.size()) + ':' +
                std::to_string(fnv1a(bytes)) + ':' +
                std::to_string(std::hash<std::string>()(bytes));
        }
        std::optional<Cached> hit = key.empty() ? std::nullopt : cached(key);
        if (!hit) {
          const ShapeExtraction x = extractShape(bytes, format, name, pipeline, limits_,
                                                 request.keep_vectors(), call.cancel(), collection);
          hit = Cached{extractionSummary(x), extractionData(x)};
          if (!key.empty()) remember(key, *hit);
        }
        const std::string& data = hit->data;
        v1::ExtractReply reply;
        *reply.mutable_summary() = hit->summary;
        size_t at = 0;
        do {
          const size_t n = std::min(kChunkBytes, data.size() - at);
          reply.set_data(data.substr(at, n));
          at += n;
          if (!stream->Write(reply)) return call.cancelled("the primary went away");
          reply.Clear();
        } while (at < data.size());
        served_.fetch_add(1, std::memory_order_relaxed);
        return Status::OK;
      });
}

}  // namespace shape
