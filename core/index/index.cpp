// The index interface's shared parts (the pyramids and the exact ranking) and brute force.
#include "index/index.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <utility>

#include "index/flann_index.h"
#include "util/enum_names.h"
#include "util/error.h"

namespace shape {

namespace {
constexpr EnumName<IndexKind> kIndexNames[] = {{IndexKind::kAuto, "auto"},
                                               {IndexKind::kExact, "exact"},
                                               {IndexKind::kKdTree, "kdtree"},
                                               {IndexKind::kKMeans, "kmeans"}};
}  // namespace

IndexKind parseIndexKind(const std::string& name) { return parseEnum(kIndexNames, name, "index"); }
const char* indexKindName(IndexKind kind) { return enumName(kIndexNames, kind); }

IndexKind chooseIndexKind(int64_t n, const IndexOptions& options) {
  if (options.kind != IndexKind::kAuto) return options.kind;
  return n < options.exact_below ? IndexKind::kExact : IndexKind::kKMeans;
}

Eigen::VectorXf indexVector(const PyramidRef& pyramid, int words, const PyramidOptions& p,
                            bool flipped) {
  // The partitions only: the global channels (L1 terms) are left to the exact re-rank.
  const int length = pyramidLength(words, p.levels);
  Eigen::VectorXf out(length);
  const int L = p.levels;
  for (int l = 0, offset = 0; offset < length; ++l) {
    const int parts = 1 << l;
    double w = 1;
    if (p.combine == Combine::kSingle) w = l == L ? 1 : 0;
    if (p.combine == Combine::kSpm)
      w = l == 0 ? std::ldexp(1.0, -L) : std::ldexp(1.0, -(L - l + 1));
    for (int q = 0; q < parts; ++q) {
      const int src = flipped ? parts - 1 - q : q;
      out.segment(offset + q * words, words) =
          (w * pyramid.segment(offset + src * words, words)).cast<float>();
    }
    offset += parts * words;
  }
  return out;
}

PyramidIndex::PyramidIndex(int words, const PyramidOptions& pyramid)
    : words_(words), pyramid_(pyramid), rows_(vectorLength(words, pyramid)) {
  std::vector<Eigen::Index> starts;
  for (const GlobalBlock& b : globalBlocks(words, pyramid)) starts.push_back(b.start);
  if (!starts.empty()) probe_ = std::make_unique<SpectrumProbe>(std::move(starts));
}

void PyramidIndex::keep(int64_t id, const PyramidRef& pyramid) {
  if (pyramid.size() != rows_.length())
    throw Error(ErrorCode::kInvalidArgument, "pyramid vectors do not match the options' layout");
  const double* row = rows_.put(pyramid.data());
  auto it = pyramids_.find(id);
  if (it != pyramids_.end()) {
    rows_.release(it->second.data());
    pyramids_.erase(it);
  }
  try {
    const PyramidView& kept = pyramids_.emplace(id, PyramidView(row, rows_.length())).first->second;
    if (probe_) probe_->put(id, kept);
  } catch (...) {  // out of memory: the shape is not held, and its row goes back
    pyramids_.erase(id);
    rows_.release(row);
    throw;
  }
}

void PyramidIndex::add(int64_t id, const PyramidRef& pyramid) {
  const bool held = pyramids_.count(id) > 0;
  keep(id, pyramid);  // checks the layout first: a refused vector changes nothing
  if (held) removePoints(id);
  addPoints(id, pyramid);
}

void PyramidIndex::remove(int64_t id) {
  auto it = pyramids_.find(id);
  if (it == pyramids_.end()) return;
  removePoints(id);
  if (probe_) probe_->erase(id);
  rows_.release(it->second.data());
  pyramids_.erase(it);
}

const PyramidView* PyramidIndex::pyramid(int64_t id) const {
  auto it = pyramids_.find(id);
  return it == pyramids_.end() ? nullptr : &it->second;
}

std::vector<Candidate> PyramidIndex::search(const PyramidRef& query,
                                            const SearchParams& params) const {
  std::vector<Candidate> out;
  auto score = [&](int64_t id, const PyramidView& v) {
    if (id == params.exclude) return;
    const PyramidParts parts = pyramidParts(query, v, words_, pyramid_);
    out.push_back({id, parts.histograms + parts.spectrum, &v, parts.spectrum});
  };
  if (params.exact || kind() == IndexKind::kExact || size() <= params.pool) {
    out.reserve(pyramids_.size());
    for (const auto& [id, v] : pyramids_) score(id, v);
  } else {
    if (query.size() != vectorLength(words_, pyramid_))
      throw Error(ErrorCode::kInvalidArgument, "pyramid vectors do not match the options' layout");
    std::vector<int64_t> ids = propose(query, params.pool);
    if (probe_) {
      const std::vector<int64_t> near = probe_->nearest(query, params.pool, params.exclude);
      ids.insert(ids.end(), near.begin(), near.end());
      std::sort(ids.begin(), ids.end());
      ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
    }
    for (int64_t id : ids)
      if (const PyramidView* v = pyramid(id)) score(id, *v);
  }
  const size_t k = std::min<size_t>(static_cast<size_t>(std::max(params.sorted, 0)), out.size());
  std::partial_sort(out.begin(), out.begin() + static_cast<long>(k), out.end(),
                    [](const Candidate& a, const Candidate& b) {
                      return a.distance < b.distance || (a.distance == b.distance && a.id < b.id);
                    });
  return out;
}

namespace {

// Brute force with the exact pyramid distance: the kind for small collections and the ground
// truth; it has no structure beyond the pyramids.
class ExactIndex final : public PyramidIndex {
 public:
  using PyramidIndex::PyramidIndex;
  IndexKind kind() const override { return IndexKind::kExact; }
  void save(const std::string&, const std::string&) const override {}

 protected:
  std::vector<int64_t> propose(const PyramidRef&, int) const override { return {}; }
  void addPoints(int64_t, const PyramidRef&) override {}
  void removePoints(int64_t) override {}
};

}  // namespace

std::unique_ptr<PyramidIndex> buildIndex(Pyramids pyramids, int words,
                                         const PyramidOptions& pyramid,
                                         const IndexOptions& options) {
  const IndexKind kind = chooseIndexKind(static_cast<int64_t>(pyramids.size()), options);
  if (kind == IndexKind::kExact || pyramids.empty()) {
    auto index = std::make_unique<ExactIndex>(words, pyramid);
    for (auto& [id, v] : pyramids) index->add(id, v);
    return index;
  }
  return buildFlannIndex(kind, std::move(pyramids), words, pyramid, options);
}

std::unique_ptr<PyramidIndex> openIndex(const std::string& path, const std::string& tag,
                                        Pyramids pyramids, int words, const PyramidOptions& pyramid,
                                        const IndexOptions& options, IndexOpenReport* report) {
  IndexOpenReport local;
  IndexOpenReport& r = report ? *report : local;
  r = IndexOpenReport{};
  const IndexKind kind = chooseIndexKind(static_cast<int64_t>(pyramids.size()), options);
  if (kind == IndexKind::kExact || pyramids.empty())
    return buildIndex(std::move(pyramids), words, pyramid, options);  // nothing to load
  return openFlannIndex(kind, path, tag, std::move(pyramids), words, pyramid, options, true, &r);
}

std::unique_ptr<PyramidIndex> loadIndex(const std::string& path, const std::string& tag,
                                        const Pyramids& pyramids, int words,
                                        const PyramidOptions& pyramid, const IndexOptions& options,
                                        std::string* reason, IndexOpenReport* report) {
  IndexOpenReport local;
  IndexOpenReport& r = report ? *report : local;
  r = IndexOpenReport{};
  const IndexKind kind = chooseIndexKind(static_cast<int64_t>(pyramids.size()), options);
  std::unique_ptr<PyramidIndex> index;
  if (kind == IndexKind::kExact || pyramids.empty())
    index = buildIndex(pyramids, words, pyramid, options);  // nothing to load: brute force
  else
    index = openFlannIndex(kind, path, tag, pyramids, words, pyramid, options, false, &r);
  if (reason) *reason = r.reason;
  return index;
}

}  // namespace shape
