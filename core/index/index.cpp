// The index interface's shared parts and the brute-force index.
#include <algorithm>
#include <cmath>
#include <map>

#include "index/flann_index.h"
#include "index/index.h"
#include "util/error.h"

namespace shape {

IndexKind parseIndexKind(const std::string& name) {
  if (name == "auto") return IndexKind::kAuto;
  if (name == "exact") return IndexKind::kExact;
  if (name == "kdtree") return IndexKind::kKdTree;
  if (name == "kmeans") return IndexKind::kKMeans;
  throw Error(ErrorCode::kInvalidArgument,
              "unknown index '" + name + "' (expected auto, exact, kdtree or kmeans)");
}

const char* indexKindName(IndexKind kind) {
  switch (kind) {
    case IndexKind::kAuto: return "auto";
    case IndexKind::kExact: return "exact";
    case IndexKind::kKdTree: return "kdtree";
    case IndexKind::kKMeans: return "kmeans";
  }
  return "auto";
}

IndexKind chooseIndexKind(int64_t n, const IndexOptions& options) {
  if (options.kind != IndexKind::kAuto) return options.kind;
  return n < options.exact_below ? IndexKind::kExact : IndexKind::kKMeans;
}

Eigen::VectorXf indexVector(const Eigen::VectorXd& pyramid, int words, const PyramidOptions& p,
                            bool flipped) {
  Eigen::VectorXf out(pyramid.size());
  const int L = p.levels;
  for (int l = 0, offset = 0; offset < pyramid.size(); ++l) {
    const int parts = 1 << l;
    double w = 1;
    if (p.combine == Combine::kSingle) w = l == L ? 1 : 0;
    if (p.combine == Combine::kSpm) w = l == 0 ? std::ldexp(1.0, -L) : std::ldexp(1.0, -(L - l + 1));
    for (int q = 0; q < parts; ++q) {
      const int src = flipped ? parts - 1 - q : q;
      out.segment(offset + q * words, words) =
          (w * pyramid.segment(offset + src * words, words)).cast<float>();
    }
    offset += parts * words;
  }
  return out;
}

namespace {

// Brute force with the exact pyramid distance: the fallback and the ground truth.
class ExactIndex final : public PyramidIndex {
 public:
  ExactIndex(int words, const PyramidOptions& p) : words_(words), pyramid_(p) {}
  void add(int64_t id, const Eigen::VectorXd& v) override { rows_[id] = v; }
  void remove(int64_t id) override { rows_.erase(id); }
  std::vector<Candidate> search(const Eigen::VectorXd& q, int n) const override {
    std::vector<Candidate> all;
    all.reserve(rows_.size());
    for (const auto& [id, v] : rows_) all.push_back({id, pyramidDistance(q, v, words_, pyramid_)});
    const size_t k = std::min<size_t>(std::max(n, 0), all.size());
    auto less = [](const Candidate& a, const Candidate& b) {
      return a.distance < b.distance || (a.distance == b.distance && a.id < b.id);
    };
    std::partial_sort(all.begin(), all.begin() + static_cast<long>(k), all.end(), less);
    all.resize(k);
    return all;
  }
  int64_t size() const override { return static_cast<int64_t>(rows_.size()); }
  std::string name() const override { return "exact"; }
  void save(const std::string&, const std::string&) const override {}

 private:
  int words_;
  PyramidOptions pyramid_;
  std::map<int64_t, Eigen::VectorXd> rows_;
};

}  // namespace

std::unique_ptr<PyramidIndex> buildIndex(
    const std::vector<std::pair<int64_t, Eigen::VectorXd>>& pyramids, int words,
    const PyramidOptions& pyramid, const IndexOptions& options) {
  const IndexKind kind = chooseIndexKind(static_cast<int64_t>(pyramids.size()), options);
  if (kind == IndexKind::kExact || pyramids.empty()) {
    auto index = std::make_unique<ExactIndex>(words, pyramid);
    for (const auto& [id, v] : pyramids) index->add(id, v);
    return index;
  }
  return buildFlannIndex(kind, pyramids, words, pyramid, options);
}

std::unique_ptr<PyramidIndex> loadIndex(
    const std::string& path, const std::string& tag,
    const std::vector<std::pair<int64_t, Eigen::VectorXd>>& pyramids, int words,
    const PyramidOptions& pyramid, const IndexOptions& options, std::string* reason) {
  const IndexKind kind = chooseIndexKind(static_cast<int64_t>(pyramids.size()), options);
  if (kind == IndexKind::kExact || pyramids.empty()) {
    if (reason) *reason = "";
    return buildIndex(pyramids, words, pyramid, options);  // nothing to load: brute force
  }
  return loadFlannIndex(kind, path, tag, pyramids, words, pyramid, options, reason);
}

}  // namespace shape
