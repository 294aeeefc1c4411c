// Every FLANN call of the project. FLANN keeps pointers into the point matrices it is given,
// so the points live in blocks owned here for the life of the index.
#include "index/flann_index.h"

#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstring>
#include <deque>
#include <filesystem>
#include <flann/flann.hpp>
#include <fstream>
#include <sstream>
#include <unordered_map>
#include <unordered_set>

#include "util/error.h"
#include "util/file.h"
#include "util/hash.h"

namespace shape {
namespace {

constexpr const char* kMagic = "SHAPEIDX1";

std::string tempPath(const std::string& near) {
  static std::atomic<int> counter{0};
  return near + ".tmp." + std::to_string(getpid()) + "." + std::to_string(counter++);
}

flann::IndexParams paramsFor(IndexKind kind, const IndexOptions& o) {
  if (kind == IndexKind::kKMeans) return flann::KMeansIndexParams(o.branching, o.iterations);
  return flann::KDTreeIndexParams(o.trees);
}

struct Point {
  int64_t id;
  bool flipped;
};

template <class Dist>
class FlannIndex final : public PyramidIndex {
 public:
  FlannIndex(IndexKind kind, int words, const PyramidOptions& p, const IndexOptions& o)
      : PyramidIndex(words, p), kind_(kind), options_(o) {}

  IndexKind kind() const override { return kind_; }

  // Builds over the pyramids (both orientations), or loads the structure from a FLANN file
  // written over the same points in the same order.
  void build(const std::vector<std::pair<int64_t, Eigen::VectorXd>>& pyramids,
             const std::vector<Point>* order, const std::string& flann_file) {
    dim_ = static_cast<int>(pyramids.front().second.size());
    std::unordered_map<int64_t, const Eigen::VectorXd*> by_id;
    for (const auto& [id, v] : pyramids) by_id[id] = &v;
    for (const auto& [id, v] : pyramids) keep(id, v);
    std::vector<Point> points;
    if (order) {
      points = *order;
    } else {
      for (const auto& [id, v] : pyramids) {
        points.push_back({id, false});
        if (pyramidOptions().levels > 0) points.push_back({id, true});
      }
    }
    auto& block = blocks_.emplace_back(points.size() * dim_);
    for (size_t r = 0; r < points.size(); ++r) {
      auto it = by_id.find(points[r].id);
      if (it == by_id.end() || it->second->size() != dim_)
        throw Error(ErrorCode::kIo, "index file does not match the stored histograms");
      Eigen::Map<Eigen::VectorXf>(block.data() + r * dim_, dim_) =
          indexVector(*it->second, words(), pyramidOptions(), points[r].flipped);
    }
    flann::Matrix<float> data(block.data(), points.size(), dim_);
    flann::seed_random(options_.seed);
    if (flann_file.empty()) {
      index_ = std::make_unique<flann::Index<Dist>>(data, paramsFor(kind_, options_));
      index_->buildIndex();
    } else {
      index_ = std::make_unique<flann::Index<Dist>>(data, flann::SavedIndexParams(flann_file));
    }
    points_ = std::move(points);
    for (size_t p = 0; p < points_.size(); ++p) point_ids_[points_[p].id].push_back(p);
  }

  void addPoints(int64_t id, const Eigen::VectorXd& v) override {
    const int copies = pyramidOptions().levels > 0 ? 2 : 1;
    auto& block = blocks_.emplace_back(static_cast<size_t>(copies) * dim_);
    for (int c = 0; c < copies; ++c) {
      Eigen::Map<Eigen::VectorXf>(block.data() + c * dim_, dim_) =
          indexVector(v, words(), pyramidOptions(), c == 1);
      point_ids_[id].push_back(points_.size());
      points_.push_back({id, c == 1});
    }
    index_->addPoints(flann::Matrix<float>(block.data(), copies, dim_));
  }

  void removePoints(int64_t id) override {
    auto it = point_ids_.find(id);
    if (it == point_ids_.end()) return;
    for (size_t p : it->second) index_->removePoint(p);
    removed_ += it->second.size();
    point_ids_.erase(it);
  }

  std::vector<int64_t> propose(const Eigen::VectorXd& q, int n) const override {
    std::vector<int64_t> out;
    const int64_t live = static_cast<int64_t>(point_ids_.size());
    if (n <= 0 || live == 0) return out;
    const size_t knn = static_cast<size_t>(
        std::min<int64_t>(static_cast<int64_t>(n) * (pyramidOptions().levels > 0 ? 2 : 1),
                          static_cast<int64_t>(points_.size() - removed_)));
    Eigen::VectorXf query = indexVector(q, words(), pyramidOptions(), false);
    std::vector<size_t> idx(knn);
    std::vector<float> dist(knn);
    flann::Matrix<float> qm(query.data(), 1, dim_);
    flann::Matrix<size_t> im(idx.data(), 1, knn);
    flann::Matrix<float> dm(dist.data(), 1, knn);
    flann::SearchParams sp(options_.checks);
    index_->knnSearch(qm, im, dm, knn, sp);
    std::unordered_set<int64_t> seen;
    for (size_t r = 0; r < knn && static_cast<int>(out.size()) < n; ++r) {
      if (idx[r] >= points_.size()) continue;  // FLANN pads short results
      const int64_t id = points_[idx[r]].id;
      if (!point_ids_.count(id) || !seen.insert(id).second) continue;
      out.push_back(id);
    }
    return out;
  }

  void save(const std::string& path, const std::string& tag) const override {
    if (removed_ > 0) {
      // FLANN keeps removed points in its file; the histograms of deleted shapes are gone
      // from the database, so such a file could not be loaded. Let the next start rebuild.
      std::error_code ec;
      std::filesystem::remove(path, ec);
      return;
    }
    const std::string flann_tmp = tempPath(path);
    index_->save(flann_tmp);
    std::ifstream in(flann_tmp, std::ios::binary);
    std::ostringstream payload;
    payload << in.rdbuf();
    in.close();
    std::filesystem::remove(flann_tmp);
    std::string body;
    for (const Point& p : points_) {
      body.append(reinterpret_cast<const char*>(&p.id), sizeof p.id);
      body.push_back(p.flipped ? 1 : 0);
    }
    body += payload.str();
    std::ostringstream head;
    head << kMagic << "\n"
         << tag << "\n"
         << indexKindName(kind_) << " " << dim_ << " " << points_.size() << " " << body.size()
         << " " << fnv1a64(body) << "\n";
    writeFileDurably(path, head.str() + body);
  }

 private:
  IndexKind kind_;
  IndexOptions options_;
  int dim_ = 0;
  std::deque<std::vector<float>> blocks_;
  std::unique_ptr<flann::Index<Dist>> index_;
  std::vector<Point> points_;                                   // FLANN point id -> shape
  std::unordered_map<int64_t, std::vector<size_t>> point_ids_;  // live shapes only
  size_t removed_ = 0;
};

template <class F>
auto withDistance(HistogramDistance d, F&& make) {
  switch (d) {
    case HistogramDistance::kL1:
      return make(flann::L1<float>());
    case HistogramDistance::kL2:
      return make(flann::L2<float>());
    case HistogramDistance::kChi2:
      break;
  }
  return make(flann::ChiSquareDistance<float>());
}

}  // namespace

std::unique_ptr<PyramidIndex> buildFlannIndex(
    IndexKind kind, const std::vector<std::pair<int64_t, Eigen::VectorXd>>& pyramids, int words,
    const PyramidOptions& pyramid, const IndexOptions& options) {
  return withDistance(pyramid.distance, [&](auto dist) -> std::unique_ptr<PyramidIndex> {
    using Dist = decltype(dist);
    auto index = std::make_unique<FlannIndex<Dist>>(kind, words, pyramid, options);
    index->build(pyramids, nullptr, "");
    return index;
  });
}

std::unique_ptr<PyramidIndex> loadFlannIndex(
    IndexKind kind, const std::string& path, const std::string& tag,
    const std::vector<std::pair<int64_t, Eigen::VectorXd>>& pyramids, int words,
    const PyramidOptions& pyramid, const IndexOptions& options, std::string* reason) {
  auto fail = [&](const std::string& why) -> std::unique_ptr<PyramidIndex> {
    if (reason) *reason = why;
    return nullptr;
  };
  std::ifstream in(path, std::ios::binary);
  if (!in) return fail("no index file");
  std::error_code size_error;
  const uintmax_t file_size = std::filesystem::file_size(path, size_error);
  if (size_error) return fail("unreadable (" + size_error.message() + ")");
  std::string magic, file_tag, kind_name;
  std::getline(in, magic);
  std::getline(in, file_tag);
  if (magic != kMagic) return fail("not an index file");
  if (file_tag != tag) return fail("stale (built for '" + file_tag + "')");
  size_t dim = 0, count = 0, body_size = 0;
  uint64_t checksum = 0;
  std::string line;
  std::getline(in, line);
  std::istringstream header(line);
  if (!(header >> kind_name >> dim >> count >> body_size >> checksum))
    return fail("corrupt header");
  if (kind_name != indexKindName(kind)) return fail("built as " + kind_name);
  // Every size is checked against the file before anything is allocated from it.
  const std::streamoff at = in.tellg();
  if (at < 0 || body_size != file_size - static_cast<uintmax_t>(at))
    return fail("corrupt (the header's size does not match the file)");
  std::string body(body_size, '\0');
  if (!in.read(body.data(), static_cast<std::streamsize>(body_size)) || fnv1a64(body) != checksum)
    return fail("corrupt (checksum mismatch)");
  const size_t point_bytes = sizeof(int64_t) + 1;
  if (count > body.size() / point_bytes) return fail("corrupt (point table)");
  std::vector<Point> order(count);
  std::unordered_set<int64_t> ids;
  for (size_t p = 0; p < count; ++p) {
    std::memcpy(&order[p].id, body.data() + p * point_bytes, sizeof(int64_t));
    order[p].flipped = body[p * point_bytes + sizeof(int64_t)] != 0;
    ids.insert(order[p].id);
  }
  if (ids.size() != pyramids.size()) return fail("stale (different shapes)");
  if (pyramids.empty() || pyramids.front().second.size() != static_cast<long>(dim))
    return fail("stale (different dimension)");
  const std::string flann_tmp = tempPath(path);
  {
    std::ofstream out(flann_tmp, std::ios::binary);
    out.write(body.data() + count * point_bytes,
              static_cast<std::streamsize>(body.size() - count * point_bytes));
  }
  try {
    auto index = withDistance(pyramid.distance, [&](auto dist) -> std::unique_ptr<PyramidIndex> {
      using Dist = decltype(dist);
      auto ix = std::make_unique<FlannIndex<Dist>>(kind, words, pyramid, options);
      ix->build(pyramids, &order, flann_tmp);
      return ix;
    });
    std::filesystem::remove(flann_tmp);
    if (reason) *reason = "";
    return index;
  } catch (const std::exception& e) {
    std::filesystem::remove(flann_tmp);
    return fail(std::string("unreadable (") + e.what() + ")");
  }
}

}  // namespace shape
