// The worker role's gRPC service (shape-server --role worker): ShapeExtraction.Extract, the
// stateless half of an ingest (extractShape) on a primary's mesh, with the same limits,
// validation, token and admission as the primary's heavy calls. Nothing is stored.
#pragma once

#include <grpcpp/grpcpp.h>

#include <atomic>
#include <deque>
#include <map>
#include <mutex>
#include <optional>
#include <string>

#include "call_guard.h"
#include "retrieval/features.h"
#include "retrieval/options.h"
#include "shape_retrieval.grpc.pb.h"

namespace shape {

class ExtractionService final : public v1::ShapeExtraction::Service {
 public:
  // `pipeline`: the options of this build (the request names the descriptor channels; the
  // rest must describe as the request's `features` do). With `follow_primary` (a worker
  // started without feature flags) the request's `features` are computed whatever they are,
  // within the command lines' bounds. `limits`: --max-mesh-mb and --max-vertices.
  // `cache_entries` > 0: the last that many extractions are kept in memory, keyed by the
  // mesh bytes and the options, so the same mesh again costs no compute (re-ingesting into a
  // rebuilt primary; the commit-rate benchmark).
  ExtractionService(ServiceOptions options, RetrievalOptions pipeline, ShapeLimits limits,
                    int cache_entries = 0, bool follow_primary = false);

  void beginShutdown() { guard_.beginShutdown(); }
  void cancelAll() { guard_.cancelAll(); }
  const Admission& admission() const { return guard_.admission(); }

  grpc::Status Extract(
      grpc::ServerContext* context,
      grpc::ServerReaderWriter<v1::ExtractReply, v1::ExtractChunk>* stream) override;

  // The piece of feature data per reply message.
  static constexpr size_t kChunkBytes = 1 << 20;
  int64_t cacheHits() const;
  // Extractions answered in full (the shutdown log reports it: which workers got work).
  int64_t served() const { return served_.load(std::memory_order_relaxed); }

 private:
  struct Cached {
    v1::ExtractSummary summary;
    std::string data;
  };
  std::optional<Cached> cached(const std::string& key) const;
  void remember(const std::string& key, Cached value);

  ServiceOptions options_;
  RetrievalOptions pipeline_;
  ShapeLimits limits_;
  CallGuard guard_;
  const int cache_entries_;
  const bool follow_primary_;
  mutable std::mutex cache_mutex_;
  std::map<std::string, Cached> cache_;
  std::deque<std::string> cache_order_;  // oldest first
  mutable int64_t cache_hits_ = 0;
  std::atomic<int64_t> served_{0};
};

}  // namespace shape
