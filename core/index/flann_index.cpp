// Every FLANN call of the project. FLANN keeps pointers into the point matrices it is given,
// so the points live in blocks owned here for the life of the index.
#include "index/flann_index.h"

#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <deque>
#include <filesystem>
#include <flann/flann.hpp>
#include <fstream>
#include <memory>
#include <sstream>
#include <string_view>
#include <unordered_map>
#include <unordered_set>

#include "index/chi2_distance.h"
#include "util/error.h"
#include "util/file.h"
#include "util/hash.h"
#include "util/huge_pages.h"

namespace shape {
namespace {

// Version 2 keeps removed points (flagged, with their vectors) so a file can be saved after
// deletes; version 1 files are rebuilt once.
constexpr const char* kMagic = "SHAPEIDX2";
constexpr unsigned char kFlipped = 1, kRemoved = 2;
constexpr size_t kPointBytes = sizeof(int64_t) + 1;

// FLANN 1.9's k-means index gives its centre chooser the vector length only when it builds
// the tree, so on a loaded index the first leaf split in addPoints reads it unset (a crash).
// The chooser is private; an explicit instantiation may name a private member, which yields
// a pointer to it, and the length is set after loading.
template <class Tag, typename Tag::type Member>
struct Expose {
  friend typename Tag::type member(Tag) { return Member; }
};
template <class Dist>
using ChooserMember = flann::CenterChooser<Dist>* flann::KMeansIndex<Dist>::*;
struct ChooserL1 {
  using type = ChooserMember<flann::L1<float>>;
  friend type member(ChooserL1);
};
struct ChooserL2 {
  using type = ChooserMember<flann::L2<float>>;
  friend type member(ChooserL2);
};
struct ChooserChi2 {
  using type = ChooserMember<Chi2Distance>;
  friend type member(ChooserChi2);
};
template struct Expose<ChooserL1, &flann::KMeansIndex<flann::L1<float>>::chooseCenters_>;
template struct Expose<ChooserL2, &flann::KMeansIndex<flann::L2<float>>::chooseCenters_>;
template struct Expose<ChooserChi2, &flann::KMeansIndex<Chi2Distance>::chooseCenters_>;
template <class Dist>
struct ChooserOf;
template <>
struct ChooserOf<flann::L1<float>> {
  using tag = ChooserL1;
};
template <>
struct ChooserOf<flann::L2<float>> {
  using tag = ChooserL2;
};
template <>
struct ChooserOf<Chi2Distance> {
  using tag = ChooserChi2;
};

template <class Dist>
std::unique_ptr<flann::NNIndex<Dist>> makeFlann(IndexKind kind, const IndexOptions& o,
                                                const flann::Matrix<float>& data) {
  if (kind == IndexKind::kKMeans)
    return std::make_unique<flann::KMeansIndex<Dist>>(
        data, flann::KMeansIndexParams(o.branching, o.iterations));
  return std::make_unique<flann::KDTreeIndex<Dist>>(data, flann::KDTreeIndexParams(o.trees));
}

struct Point {
  int64_t id;
  bool flipped;
  bool removed;
};

// A saved file, read and checked (sizes against the file before anything is allocated).
struct SavedFile {
  std::string kind;
  size_t dim = 0, built = 0, added = 0;
  std::vector<Point> points;
  std::vector<float> removed_rows;  // dim floats per removed point, in point order
  std::string flann;                // FLANN's own file
};

bool readSaved(const std::string& path, const std::string& tag, SavedFile* f, std::string* why) {
  auto fail = [&](const std::string& w) {
    *why = w;
    return false;
  };
  std::ifstream in(path, std::ios::binary);
  if (!in) return fail("no index file");
  std::error_code size_error;
  const uintmax_t file_size = std::filesystem::file_size(path, size_error);
  if (size_error) return fail("unreadable (" + size_error.message() + ")");
  std::string magic, file_tag, line;
  std::getline(in, magic);
  std::getline(in, file_tag);
  if (magic.rfind("SHAPEIDX", 0) == 0 && magic != kMagic)
    return fail("written in an older format (" + magic + ")");
  if (magic != kMagic) return fail("not an index file");
  if (file_tag != tag) return fail("stale (built for '" + file_tag + "')");
  size_t count = 0, removed = 0, body_size = 0;
  uint64_t checksum = 0;
  std::getline(in, line);
  std::istringstream header(line);
  if (!(header >> f->kind >> f->dim >> count >> removed >> f->built >> f->added >> body_size >>
        checksum))
    return fail("corrupt header");
  const std::streamoff at = in.tellg();
  if (at < 0 || body_size != file_size - static_cast<uintmax_t>(at))
    return fail("corrupt (the header's size does not match the file)");
  if (f->dim == 0 || f->dim > (1u << 24)) return fail("corrupt (dimension)");
  if (count > body_size / kPointBytes || removed > count ||
      removed > (body_size - count * kPointBytes) / (f->dim * sizeof(float)))
    return fail("corrupt (point table)");
  std::string body(body_size, '\0');
  if (!in.read(body.data(), static_cast<std::streamsize>(body_size)) || fnv1a64(body) != checksum)
    return fail("corrupt (checksum mismatch)");
  f->points.resize(count);
  size_t flagged = 0;
  for (size_t p = 0; p < count; ++p) {
    std::memcpy(&f->points[p].id, body.data() + p * kPointBytes, sizeof(int64_t));
    const auto flags = static_cast<unsigned char>(body[p * kPointBytes + sizeof(int64_t)]);
    f->points[p].flipped = flags & kFlipped;
    f->points[p].removed = flags & kRemoved;
    flagged += f->points[p].removed;
  }
  if (flagged != removed) return fail("corrupt (removed points)");
  const size_t rows_at = count * kPointBytes, rows_bytes = removed * f->dim * sizeof(float);
  f->removed_rows.resize(removed * f->dim);
  if (rows_bytes) std::memcpy(f->removed_rows.data(), body.data() + rows_at, rows_bytes);
  body.erase(0, rows_at + rows_bytes);  // in place: the body is FLANN's file's size
  f->flann = std::move(body);
  return true;
}

template <class Dist>
class FlannIndex final : public PyramidIndex {
 public:
  FlannIndex(IndexKind kind, int words, const PyramidOptions& p, const IndexOptions& o)
      : PyramidIndex(words, p), kind_(kind), options_(o) {}
  ~FlannIndex() override { index_.reset(); }  // before the blocks FLANN points into

  IndexKind kind() const override { return kind_; }

  // Takes the pyramids (the structure is made by buildStructure or loadStructure).
  void take(Pyramids&& pyramids) {
    const Eigen::Index length = pyramids.front().second.size();
    dim_ = pyramidLength(words(), pyramidOptions().levels);  // what FLANN sees (indexVector)
    if (length != vectorLength(words(), pyramidOptions()))
      throw Error(ErrorCode::kInvalidArgument, "vectors that do not fit the index's layout");
    for (auto& [id, v] : pyramids) {
      keep(id, v);            // refuses a vector of another length
      v = Eigen::VectorXd();  // freed as it goes: the index's row is the copy kept
    }
    Pyramids().swap(pyramids);
  }

  // Builds over every pyramid, both orientations.
  void buildStructure() {
    reset();
    std::vector<Point> points;
    for (const auto& [id, v] : pyramids()) {
      points.push_back({id, false, false});
      if (copies() == 2) points.push_back({id, true, false});
    }
    auto& block = blocks_.emplace_back(points.size() * dim_);
    for (size_t r = 0; r < points.size(); ++r)
      fill(block.data() + r * dim_, *pyramid(points[r].id), points[r].flipped);
    flann::Matrix<float> data(block.data(), points.size(), dim_);
    flann::seed_random(options_.seed);
    index_ = makeFlann<Dist>(kind_, options_, data);
    index_->buildIndex();
    adopt(std::move(points), block.data());
    built_ = pyramids().size();
    added_ = 0;
  }

  // Loads the saved structure and brings it up to date with the pyramids; false (and why)
  // when the file cannot be used. The report counts what was applied.
  bool loadStructure(const std::string& path, const std::string& tag, IndexOpenReport* r,
                     std::string* why) {
    reset();
    auto fail = [&](const std::string& w) {
      reset();
      *why = w;
      return false;
    };
    SavedFile f;
    if (!readSaved(path, tag, &f, why)) return false;
    if (f.kind != indexKindName(kind_)) return fail("built as " + f.kind);
    if (f.dim != static_cast<size_t>(dim_)) return fail("stale (different dimension)");
    // Live points per shape: exactly the orientations a shape enters in.
    std::unordered_map<int64_t, int> live;
    for (const Point& p : f.points)
      if (!p.removed) live[p.id] += p.flipped ? 2 : 1;
    const int full = copies() == 2 ? 3 : 1;
    for (const auto& [id, mask] : live)
      if (mask != full) return fail("corrupt (a shape's points are incomplete)");
    int64_t gone = 0, fresh = 0;
    for (const auto& [id, mask] : live) gone += pyramid(id) ? 0 : 1;
    for (const auto& [id, v] : pyramids()) fresh += live.count(id) ? 0 : 1;
    r->saved = static_cast<int64_t>(live.size());
    r->added = fresh;
    r->removed = gone;
    if (2 * (fresh + gone) > r->saved)
      return fail("more than half of its " + std::to_string(r->saved) + " shapes changed since (" +
                  std::to_string(fresh) + " added, " + std::to_string(gone) + " removed)");
    // The data FLANN's file was written over: live points from the pyramids, removed ones
    // from the file, and zeros for the shapes deleted since (removed right after loading).
    auto& block = blocks_.emplace_back(f.points.size() * dim_, 0.0f);
    for (size_t p = 0, removed = 0; p < f.points.size(); ++p) {
      float* row = block.data() + p * dim_;
      if (f.points[p].removed)
        std::memcpy(row, f.removed_rows.data() + (removed++) * dim_, dim_ * sizeof(float));
      else if (const PyramidView* v = pyramid(f.points[p].id))
        fill(row, *v, f.points[p].flipped);
    }
    try {
      flann::Matrix<float> data(block.data(), f.points.size(), dim_);
      index_ = makeFlann<Dist>(kind_, options_, data);
      FILE* in = fmemopen(f.flann.data(), f.flann.size(), "rb");
      if (!in) throw Error(ErrorCode::kIo, "cannot read the index in memory");
      try {
        index_->loadIndex(in);
      } catch (...) {
        fclose(in);
        throw;
      }
      fclose(in);
      if (kind_ == IndexKind::kKMeans) {
        auto* kmeans = static_cast<flann::KMeansIndex<Dist>*>(index_.get());
        (kmeans->*member(typename ChooserOf<Dist>::tag{}))->setDataSize(dim_);
      }
    } catch (const std::exception& e) {
      return fail(std::string("unreadable (") + e.what() + ")");
    }
    std::string().swap(f.flann);
    const size_t flagged = f.removed_rows.size() / static_cast<size_t>(dim_);
    if (index_->size() != f.points.size() - flagged)
      return fail("corrupt (FLANN's removed points differ from the table)");
    adopt(std::move(f.points), block.data());
    built_ = f.built;
    added_ = f.added;
    // Brought up to date: the deleted shapes out, the new ones in.
    std::vector<int64_t> stale;
    for (const auto& [id, mask] : live)
      if (!pyramid(id)) stale.push_back(id);
    for (int64_t id : stale) removePoints(id);
    Pyramids missing;
    for (const auto& [id, v] : pyramids())
      if (!point_ids_.count(id)) missing.emplace_back(id, Eigen::VectorXd());
    addMany(missing);
    return true;
  }

  void addPoints(int64_t id, const PyramidRef&) override { addMany({{id, {}}}); }

  void removePoints(int64_t id) override {
    auto it = point_ids_.find(id);
    if (it == point_ids_.end()) return;
    for (size_t p : it->second) {
      index_->removePoint(p);
      points_[p].removed = true;
    }
    removed_ += it->second.size();
    point_ids_.erase(it);
  }

  bool wantsRebuild() const override {
    return added_ > built_ || removed_ > points_.size() - removed_;
  }

  std::vector<int64_t> propose(const PyramidRef& q, int n) const override {
    std::vector<int64_t> out;
    const int64_t live = static_cast<int64_t>(point_ids_.size());
    if (n <= 0 || live == 0) return out;
    const size_t knn = static_cast<size_t>(std::min<int64_t>(
        static_cast<int64_t>(n) * copies(), static_cast<int64_t>(points_.size() - removed_)));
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
      const Point& p = points_[idx[r]];
      if (p.removed || !seen.insert(p.id).second) continue;
      out.push_back(p.id);
    }
    return out;
  }

  void save(const std::string& path, const std::string& tag) const override {
    // FLANN's file in memory, written as it is: the point table, FLANN's bytes and the header
    // are separate parts of one write, so the file is never held twice.
    std::unique_ptr<char, void (*)(void*)> flann_bytes(nullptr, &free);
    size_t flann_size = 0;
    {
      char* buffer = nullptr;
      FILE* out = open_memstream(&buffer, &flann_size);
      if (!out) throw Error(ErrorCode::kResourceExhausted, "no memory to save the index");
      try {
        index_->saveIndex(out);
      } catch (...) {
        fclose(out);
        free(buffer);
        throw;
      }
      fclose(out);
      flann_bytes.reset(buffer);
    }
    const std::string_view payload(flann_bytes.get(), flann_size);
    std::string table;
    table.reserve(points_.size() * kPointBytes + removed_ * dim_ * sizeof(float));
    for (const Point& p : points_) {
      table.append(reinterpret_cast<const char*>(&p.id), sizeof p.id);
      table.push_back(static_cast<char>((p.flipped ? kFlipped : 0) | (p.removed ? kRemoved : 0)));
    }
    for (size_t p = 0; p < points_.size(); ++p)
      if (points_[p].removed)
        table.append(reinterpret_cast<const char*>(rows_[p]), dim_ * sizeof(float));
    std::ostringstream head;
    head << kMagic << "\n"
         << tag << "\n"
         << indexKindName(kind_) << " " << dim_ << " " << points_.size() << " " << removed_ << " "
         << built_ << " " << added_ << " " << table.size() + payload.size() << " "
         << fnv1a64(payload, fnv1a64(table)) << "\n";
    const std::string header = head.str();
    writeFileDurably(path, {header, table, payload});
  }

 private:
  int copies() const { return pyramidOptions().levels > 0 ? 2 : 1; }
  void fill(float* row, const PyramidRef& v, bool flipped) const {
    Eigen::Map<Eigen::VectorXf>(row, dim_) = indexVector(v, words(), pyramidOptions(), flipped);
  }
  void reset() {
    index_.reset();
    blocks_.clear();
    points_.clear();
    rows_.clear();
    point_ids_.clear();
    removed_ = 0;
  }
  // The points of a new structure, their rows consecutive from `data`.
  void adopt(std::vector<Point>&& points, const float* data) {
    points_ = std::move(points);
    rows_.resize(points_.size());
    removed_ = 0;
    for (size_t p = 0; p < points_.size(); ++p) {
      rows_[p] = data + p * dim_;
      if (points_[p].removed)
        ++removed_;
      else
        point_ids_[points_[p].id].push_back(p);
    }
  }
  // Adds the structure's points of shapes whose pyramids are stored, in one FLANN call and
  // without FLANN's own rebuild (wantsRebuild tells the owner when one is due).
  void addMany(const Pyramids& shapes) {
    if (shapes.empty()) return;
    const int c = copies();
    auto& block = blocks_.emplace_back(shapes.size() * c * dim_);
    for (size_t s = 0; s < shapes.size(); ++s)
      for (int k = 0; k < c; ++k) {
        float* row = block.data() + (s * c + k) * dim_;
        fill(row, *pyramid(shapes[s].first), k == 1);
        point_ids_[shapes[s].first].push_back(points_.size());
        points_.push_back({shapes[s].first, k == 1, false});
        rows_.push_back(row);
      }
    index_->addPoints(flann::Matrix<float>(block.data(), shapes.size() * c, dim_), 0);
    added_ += shapes.size();
  }

  IndexKind kind_;
  IndexOptions options_;
  int dim_ = 0;
  std::deque<std::vector<float, BulkAllocator<float>>> blocks_;  // in huge pages
  std::unique_ptr<flann::NNIndex<Dist>> index_;
  std::vector<Point> points_;                                   // FLANN point id -> shape
  std::vector<const float*> rows_;                              // FLANN point id -> its vector
  std::unordered_map<int64_t, std::vector<size_t>> point_ids_;  // live shapes only
  size_t removed_ = 0;                                          // points removed
  size_t built_ = 0;  // shapes the structure was built over
  size_t added_ = 0;  // shapes added since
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
  return make(Chi2Distance());
}

}  // namespace

std::unique_ptr<PyramidIndex> buildFlannIndex(IndexKind kind, Pyramids pyramids, int words,
                                              const PyramidOptions& pyramid,
                                              const IndexOptions& options) {
  return withDistance(pyramid.distance, [&](auto dist) -> std::unique_ptr<PyramidIndex> {
    using Dist = decltype(dist);
    auto index = std::make_unique<FlannIndex<Dist>>(kind, words, pyramid, options);
    index->take(std::move(pyramids));
    index->buildStructure();
    return index;
  });
}

std::unique_ptr<PyramidIndex> openFlannIndex(IndexKind kind, const std::string& path,
                                             const std::string& tag, Pyramids pyramids, int words,
                                             const PyramidOptions& pyramid,
                                             const IndexOptions& options, bool fallback,
                                             IndexOpenReport* report) {
  return withDistance(pyramid.distance, [&](auto dist) -> std::unique_ptr<PyramidIndex> {
    using Dist = decltype(dist);
    auto index = std::make_unique<FlannIndex<Dist>>(kind, words, pyramid, options);
    index->take(std::move(pyramids));
    std::string why;
    bool loaded = false;
    try {
      loaded = index->loadStructure(path, tag, report, &why);
    } catch (const std::exception& e) {  // a malformed file is rebuilt, never fatal
      why = std::string("unreadable (") + e.what() + ")";
    }
    report->loaded = loaded;
    report->reason = loaded ? "" : why;
    if (!loaded) {
      report->added = report->removed = 0;
      if (!fallback) return nullptr;
      index->buildStructure();
    }
    return index;
  });
}

}  // namespace shape
