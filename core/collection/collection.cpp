#include "collection/collection.h"

#include <signal.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <limits>
#include <set>
#include <unordered_set>

#include "bof/pyramid.h"
#include "retrieval/diffusion.h"
#include "retrieval/query_expansion.h"
#include "retrieval/training.h"
#include "util/allocator.h"
#include "util/error.h"
#include "util/parallel.h"
#include "util/timer.h"

namespace shape {
namespace {

void checkTopK(int top_k) {
  if (top_k < 1 || top_k > Collection::kMaxTopK)
    throw Error(ErrorCode::kInvalidArgument, "top_k must be 1.." +
                                                 std::to_string(Collection::kMaxTopK) + ", got " +
                                                 std::to_string(top_k));
}

}  // namespace

Eigen::VectorXd Collection::pyramidOf(const ShapeFeatures& f, const VocabularyRecord& v) {
  return shapePyramid(f, v.vocabulary, v.coding, v.pyramid, v.area_weighted);
}

Collection::Collection(const std::string& db_path, CollectionOptions options)
    : options_(std::move(options)),
      index_path_(options_.index_path.empty() ? db_path + ".index" : options_.index_path),
      store_(std::make_unique<Store>(db_path)) {
  // Vocabularies and histograms can change freely; features are fixed per database.
  const std::string features = describeFeatureOptions(options_.pipeline);
  const std::string stored = store_->meta("features");
  if (stored.empty()) {
    store_->setMeta("features", features);
  } else if (stored != features) {
    throw Error(ErrorCode::kFailedPrecondition,
                "database '" + db_path + "' holds features made with '" + stored +
                    "' but this server computes '" + features +
                    "': use the options the database was made with, or a new --db");
  }
  removeStaleTemporaries();
  std::lock_guard<std::mutex> lock(write_);
  reloadState(true);
}

std::string Collection::storedFeatures(const std::string& db_path) {
  std::error_code ec;
  if (!std::filesystem::exists(db_path, ec)) return "";
  return Store(db_path).meta("features");
}

void Collection::removeStaleTemporaries() const {
  namespace fs = std::filesystem;
  const fs::path index(index_path_);
  const std::string prefix = index.filename().string() + ".tmp.";
  std::error_code ec;
  const fs::path folder = index.has_parent_path() ? index.parent_path() : fs::path(".");
  for (const auto& entry : fs::directory_iterator(folder, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind(prefix, 0) != 0) continue;
    // <index>.tmp.<pid>.<n>: left behind only when <pid> is gone.
    const long pid = std::strtol(name.c_str() + prefix.size(), nullptr, 10);
    if (pid <= 0 || (::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH))
      fs::remove(entry.path(), ec);
  }
}

Collection::~Collection() {
  try {
    saveIndex();
  } catch (const std::exception& e) {
    std::cerr << "warning: could not save the index: " << e.what() << "\n";
  }
}

std::string Collection::indexTag(int64_t vocabulary_id) {
  return "store=" + store_->storeId() + " vocabulary=" + std::to_string(vocabulary_id);
}

void Collection::reloadState(bool try_index_file) {
  std::optional<VocabularyRecord> active = store_->activeVocabulary();
  Pyramids pyramids;
  if (active) pyramids = store_->histograms(active->id);
  State state =
      makeState(std::move(active), std::move(pyramids), store_->catalog(), try_index_file);
  const bool loaded = state.loaded_from_file;
  const int64_t unsaved = state.unsaved;
  const int64_t vocabulary_id = state.active ? state.active->id : 0;
  const auto computed = std::move(state.computed);
  installState(std::move(state));  // frees the state it replaced
  releaseFreeHeap();               // the pyramids as read from the store, and the old state
  saveNeighboursQuietly(vocabulary_id, computed);
  if (!loaded) saveIndexQuietly();
  unsaved_changes_ = loaded ? unsaved : 0;
}

Collection::State Collection::makeState(std::optional<VocabularyRecord> active, Pyramids pyramids,
                                        const std::vector<ShapeRecord>& catalog,
                                        bool try_index_file) {
  Stopwatch watch;
  State state;
  if (active) {
    std::set<int64_t> with_pyramid;
    for (const auto& entry : pyramids) with_pyramid.insert(entry.first);
    for (const ShapeRecord& r : catalog)
      if (with_pyramid.count(r.id)) state.entries[r.id] = {r.name, r.label, r.vertices, r.faces};
  }
  // The index is loaded or built without the state lock, so queries keep being served under
  // the old state meanwhile (the caller holds write_, so nothing else changes the store).
  const int words = active ? active->vocabulary.size() : 0;
  const PyramidOptions pyr = active ? active->pyramid : PyramidOptions{};
  const size_t n = pyramids.size();
  if (try_index_file) {
    IndexOpenReport report;
    state.index = openIndex(index_path_, indexTag(active ? active->id : 0), std::move(pyramids),
                            words, pyr, options_.index, &report);
    state.loaded_from_file = report.loaded;
    state.unsaved = report.added + report.removed;
    if (report.loaded) {
      state.opened = "loaded the saved index of " + std::to_string(report.saved) + " shapes, +" +
                     std::to_string(report.added) + " -" + std::to_string(report.removed) +
                     " since";
    } else if (!report.reason.empty()) {
      state.opened = "built (index file: " + report.reason + ")";
    } else {
      state.opened = std::string("built (") + state.index->name() + ", no file needed)";
    }
  } else {
    state.index = buildIndex(std::move(pyramids), words, pyr, options_.index);
    state.opened = "built";
  }
  // Local scaling: every shape's nearest others, read from the store where a valid list is
  // kept, else computed by a search of the new index.
  const int k = options_.pipeline.local_scale;
  // Each list keeps 2k nearest, so most deletes only shorten lists (retrieval/local_scale.h).
  state.scales = NeighbourScales(k, 2 * k);
  if (active && k > 0) {
    const auto& held = state.index->pyramids();
    const size_t want =
        std::min<size_t>(static_cast<size_t>(k), held.empty() ? 0 : held.size() - 1);
    std::set<int64_t> kept;
    if (active->id > 0)
      for (auto& [id, list] : store_->histogramNeighbours(active->id)) {
        if (!held.count(id) || list.size() < want) continue;
        const bool valid = std::all_of(list.begin(), list.end(), [&, id = id](const auto& e) {
          return e.first != id && held.count(e.first) && std::isfinite(e.second) && e.second >= 0;
        });
        if (!valid) continue;
        state.scales.set(id, std::move(list));
        kept.insert(id);
      }
    std::vector<int64_t> missing;
    for (const auto& entry : held)
      if (!kept.count(entry.first)) missing.push_back(entry.first);
    std::vector<Neighbours> lists(missing.size());
    ParallelErrors errors;
#pragma omp parallel for schedule(dynamic, 16)
    for (size_t i = 0; i < missing.size(); ++i)
      errors.run([&] {
        lists[i] = state.scales.nearestOf(
            missing[i], histogramDistances(*state.index, held.at(missing[i]), missing[i]));
      });
    errors.rethrow();
    for (size_t i = 0; i < missing.size(); ++i) {
      state.scales.set(missing[i], std::move(lists[i]));
      state.computed.emplace_back(missing[i], state.scales.list(missing[i]));
    }
  }
  state.seconds = watch.lap();
  if (try_index_file)
    std::cerr << "index '" << index_path_ << "': " << state.opened << "; " << state.index->name()
              << " over " << n << " shapes in " << state.seconds << " s\n";
  state.active = std::move(active);
  return state;
}

void Collection::installState(State state) noexcept {
  std::unique_lock<std::shared_mutex> lock(state_);
  active_ = std::move(state.active);
  entries_.swap(state.entries);
  resolution_.reset();
  index_.swap(state.index);
  std::swap(scales_, state.scales);
  index_opened_ = std::move(state.opened);
  index_open_seconds_ = state.seconds;
}  // the old state goes with the parameter, after the lock

void Collection::indexChanged() {
  ++unsaved_changes_;
  std::unique_ptr<PyramidIndex> fresh;
  if (index_->wantsRebuild() || chooseIndexKind(index_->size(), options_.index) != index_->kind()) {
    // Off to the side: only holders of write_ change index_, so it is read here without the
    // state lock and queries go on with it until the new one is swapped in.
    Stopwatch watch;
    fresh = buildIndex(Pyramids(index_->pyramids().begin(), index_->pyramids().end()),
                       index_->words(), index_->pyramidOptions(), options_.index);
    {
      std::unique_lock<std::shared_mutex> state(state_);
      index_.swap(fresh);
      index_opened_ = "rebuilt after inserts and deletes";
      index_open_seconds_ = watch.lap();
    }
    fresh.reset();
    releaseFreeHeap();  // the old index and the copies it was built from
    saveIndexQuietly();
    return;
  }
  const int64_t every = options_.index_save_changes > 0
                            ? options_.index_save_changes
                            : std::max<int64_t>(1000, index_->size() / 20);
  if (unsaved_changes_ >= every) saveIndexQuietly();
}

void Collection::saveIndexQuietly() {
  try {
    saveIndex();
  } catch (const std::exception& e) {
    std::cerr << "warning: could not save the index file (the next start rebuilds it): " << e.what()
              << "\n";
  }
}

Neighbours Collection::histogramDistances(const PyramidIndex& index, const PyramidRef& pyramid,
                                          int64_t exclude) const {
  SearchParams params;
  const int k = std::max(options_.pipeline.local_scale, 1);
  params.sorted = k;
  params.pool = std::max(options_.candidates, 10 * k);
  params.exclude = exclude;
  const std::vector<Candidate> scored = index.search(pyramid, params);
  Neighbours out;
  out.reserve(scored.size());
  for (const Candidate& c : scored) out.emplace_back(c.id, std::max(0.0, c.distance - c.spectrum));
  return out;
}

void Collection::saveNeighboursQuietly(int64_t vocabulary_id,
                                       const std::vector<std::pair<int64_t, Neighbours>>& lists) {
  if (vocabulary_id <= 0 || lists.empty()) return;
  try {
    store_->setHistogramNeighbours(vocabulary_id, lists);
  } catch (const std::exception& e) {
    std::cerr << "warning: could not store the shapes' nearest others (the next start computes "
                 "them again): "
              << e.what() << "\n";
  }
}

std::vector<std::pair<int64_t, Neighbours>> Collection::listsOf(
    const std::vector<int64_t>& ids) const {
  std::vector<std::pair<int64_t, Neighbours>> out;
  out.reserve(ids.size());
  for (int64_t id : ids) out.emplace_back(id, scales_.list(id));
  return out;
}

void Collection::saveIndex() {
  std::shared_lock<std::shared_mutex> lock(state_);  // writers wait, queries go on
  const int64_t unsaved = unsaved_changes_.exchange(0);
  try {
    if (index_) index_->save(index_path_, indexTag(active_ ? active_->id : 0));
  } catch (...) {
    unsaved_changes_ += unsaved;
    throw;
  }
}

ShapeLimits Collection::limits() const {
  ShapeLimits limits;
  limits.max_mesh_bytes = options_.max_mesh_bytes;
  limits.max_vertices = options_.max_vertices;
  return limits;
}

void Collection::checkWritable() const {
  if (shutting_down_)
    throw Error(ErrorCode::kUnavailable, "the server is shutting down and takes no new writes");
}

CollectionResolution Collection::resolution() const {
  std::lock_guard<std::mutex> lock(resolution_mutex_);
  if (resolution_) return *resolution_;
  std::vector<int> vertices, faces;
  vertices.reserve(entries_.size());
  faces.reserve(entries_.size());
  for (const auto& [id, e] : entries_) {
    if (e.faces <= 0) continue;  // the service benchmark's synthetic rows have no mesh
    vertices.push_back(e.vertices);
    faces.push_back(e.faces);
  }
  CollectionResolution& r = resolution_.emplace();
  if (vertices.empty()) return r;
  const auto quantile = [](std::vector<int>& v, double q) {
    auto at = v.begin() + static_cast<std::ptrdiff_t>(q * static_cast<double>(v.size() - 1) + 0.5);
    std::nth_element(v.begin(), at, v.end());
    return *at;
  };
  r.vertices = quantile(vertices, 0.5);
  r.faces = quantile(faces, 0.5);
  r.faces_high = quantile(faces, 0.9);
  return r;
}

IngestResult Collection::ingest(const IngestInput& in, const Cancellation& cancel) {
  checkWritable();
  if (in.name.empty()) throw Error(ErrorCode::kInvalidArgument, "a shape needs a name");
  if (in.name.size() > 1024)
    throw Error(ErrorCode::kInvalidArgument, "the name is longer than 1024 bytes");
  IngestResult out;
  if (static_cast<int64_t>(in.bytes.size()) <= options_.max_mesh_bytes) {
    if (auto existing = store_->findDuplicate(in.bytes)) {
      out.id = *existing;
      out.duplicate = true;
      const ShapeRecord r = store_->getShape(*existing, false);
      out.repairs = r.repairs;
      out.vertices = r.vertices;
      out.faces = r.faces;
      return out;
    }
  }
  ShapeExtraction x;
  try {
    x = options_.extractor ? options_.extractor(in, cancel)
                           : extractShape(in.bytes, in.format, in.name, options_.pipeline, limits(),
                                          options_.keep_spectra, cancel);
  } catch (const Error& e) {
    throw Error(e.code(), "'" + in.name + "': " + e.what());
  }
  const ShapeFeatures& features = x.features;
  out.seconds = x.seconds;
  ShapeRecord rec;
  rec.name = in.name;
  rec.label = in.label;
  rec.metadata = in.metadata;
  rec.format = x.format;
  rec.vertices = x.vertices;
  rec.faces = x.faces;
  rec.repairs = {x.repairs.duplicate_vertices, x.repairs.unreferenced_vertices,
                 x.repairs.degenerate_faces,   x.repairs.duplicate_faces,
                 x.repairs.components,         x.triangulated};
  out.repairs = rec.repairs;
  out.vertices = rec.vertices;
  out.faces = rec.faces;

  std::lock_guard<std::mutex> lock(write_);
  checkWritable();
  if (cancel.requested())
    throw Error(ErrorCode::kCancelled, "the client went away before '" + in.name + "' was stored");
  Stopwatch watch;
  std::optional<VocabularyRecord> active;
  {
    std::shared_lock<std::shared_mutex> state(state_);
    active = active_;
  }
  Eigen::VectorXd histogram;
  if (active) histogram = pyramidOf(features, *active);
  out.seconds["histogram"] = watch.lap();
  bool duplicate = false;
  out.id = store_->insertShape(rec, in.bytes, features, active ? active->id : 0,
                               active ? &histogram : nullptr, &duplicate);
  out.duplicate = duplicate;
  out.seconds["store"] = watch.lap();
  if (!duplicate && active) {
    // The shape is committed: should the in-memory update fail (out of memory), the served
    // state is reloaded from the database so that the two agree.
    try {
      // Its distances to the others, for its own nearest others and theirs (local scaling):
      // searched before the exclusive lock, so queries go on meanwhile.
      Neighbours scored;
      if (scales_.k() > 0) {
        std::shared_lock<std::shared_mutex> state(state_);
        scored = histogramDistances(*index_, histogram, out.id);
      }
      std::vector<std::pair<int64_t, Neighbours>> lists;
      {
        std::unique_lock<std::shared_mutex> state(state_);
        entries_[out.id] = {rec.name, rec.label, rec.vertices, rec.faces};
        resolution_.reset();
        index_->add(out.id, histogram);
        if (scales_.k() > 0) lists = listsOf(scales_.insert(out.id, scored));
      }
      saveNeighboursQuietly(active->id, lists);
      indexChanged();
    } catch (const std::exception& e) {
      std::cerr << "warning: shape " << out.id << " is stored but the index update failed ("
                << e.what() << "); reloading the index from the database\n";
      try {
        reloadState(false);
      } catch (const std::exception& again) {
        std::cerr << "error: reloading failed too (" << again.what()
                  << "); restart the server to serve shape " << out.id << "\n";
      }
    }
    out.seconds["index"] = watch.lap();
  }
  return out;
}

QueryResult Collection::rank(const PyramidRef& query, int64_t exclude, int top_k,
                             bool exact) const {
  Stopwatch watch;
  QueryResult out;
  out.vocabulary_id = active_->id;
  const int words = index_->words();
  const PyramidOptions& p = index_->pyramidOptions();
  const int m = std::max(0, options_.pipeline.query_expansion);
  SearchParams params;
  const DiffusionOptions& diffusion = options_.pipeline.diffusion;
  const int diffused = diffusion.neighbours > 0 ? diffusion.pool : 0;
  params.sorted = std::max({top_k, m, diffused});
  // An approximate search scores at least twice the diffusion's pool, and with local scaling
  // the pool's stored neighbours too (below): the diffusion reads the pool's whole graph, so a
  // member the search misses moves answers well inside the top 10 (docs/design.md "Index").
  // Exact searches score every shape anyway.
  params.pool = std::max({options_.candidates, 20 * (top_k + (exclude ? 1 : 0)), 2 * diffused});
  params.exclude = exclude;
  params.exact = exact;
  std::vector<Candidate> scored = index_->search(query, params);
  // Local scaling (retrieval/local_scale.h): the histogram part of every distance in units of
  // the two shapes' scales. A stored query has its own; a new one's is its k-th nearest among
  // the scored shapes (all of them below exact_below, as the evaluation's row).
  const bool scaled = scales_.k() > 0;
  const double mean_scale = scales_.mean();
  std::vector<const PyramidView*> pyramid;
  std::vector<double> scale;
  if (scaled) {
    // Each candidate's histogram and spectrum parts, then its scaled distance.
    std::vector<double> h, s;
    auto addParts = [&](const Candidate& c) {
      pyramid.push_back(c.pyramid);
      scale.push_back(scales_.scale(c.id));
      s.push_back(c.spectrum);
      h.push_back(std::max(0.0, c.distance - c.spectrum));
    };
    for (const Candidate& c : scored) addParts(c);
    double own = exclude ? scales_.scale(exclude) : 0;
    if (!exclude) {
      std::vector<double> all = h;
      own = kthSmallest(all, scales_.k());
    }
    std::vector<double> d(scored.size());
    for (size_t x = 0; x < scored.size(); ++x)
      d[x] = locallyScaled(h[x], s[x], own, scale[x], mean_scale);
    auto nearer = [&](size_t a, size_t b) {
      return d[a] < d[b] || (d[a] == d[b] && scored[a].id < scored[b].id);
    };
    if (static_cast<int64_t>(scored.size()) + (exclude ? 1 : 0) < index_->size()) {
      // An approximate search proposes by the plain distance, which misses shapes that their
      // scales bring nearer, and the diffusion reads the whole graph of the nearest `pool`.
      // Best first on the collection's neighbour graph: every stored nearest other (the whole
      // list) of the nearest max(k, pool) candidates by the scaled distance is scored too,
      // until those have all been walked (at most 4 rounds and params.pool more scores).
      std::unordered_set<int64_t> seen;
      for (const Candidate& c : scored) seen.insert(c.id);
      std::vector<char> expanded(scored.size(), 0);
      std::vector<size_t> order;
      const size_t walked = static_cast<size_t>(std::max(scales_.k(), diffused));
      int budget = params.pool;
      for (int round = 0; round < 4 && budget > 0; ++round) {
        order.resize(scored.size());
        for (size_t x = 0; x < order.size(); ++x) order[x] = x;
        const size_t top = std::min(order.size(), walked);
        std::partial_sort(order.begin(), order.begin() + static_cast<long>(top), order.end(),
                          nearer);
        bool grew = false;
        for (size_t r = 0; r < top && budget > 0; ++r) {
          const size_t x = order[r];
          if (expanded[x]) continue;
          expanded[x] = 1;
          for (const auto& [id, distance] : scales_.list(scored[x].id)) {
            if (budget <= 0) break;
            if (id == exclude || !seen.insert(id).second) continue;
            const PyramidView* v = index_->pyramid(id);
            if (!v) continue;
            const PyramidParts qv = pyramidParts(query, *v, words, p);
            scored.push_back({id, qv.histograms + qv.spectrum, v, qv.spectrum});
            addParts(scored.back());
            d.push_back(locallyScaled(h.back(), s.back(), own, scale.back(), mean_scale));
            expanded.push_back(0);
            grew = true;
            --budget;
          }
        }
        if (!grew) break;
      }
    }
    // The nearest first (query expansion reads them there), ties by id.
    std::vector<size_t> order(scored.size());
    for (size_t x = 0; x < order.size(); ++x) order[x] = x;
    const size_t first = std::min(order.size(), static_cast<size_t>(params.sorted));
    std::partial_sort(order.begin(), order.begin() + static_cast<long>(first), order.end(), nearer);
    std::vector<Candidate> sorted(scored.size());
    std::vector<const PyramidView*> sorted_pyramid(scored.size());
    std::vector<double> sorted_scale(scored.size());
    for (size_t r = 0; r < order.size(); ++r) {
      sorted[r] = scored[order[r]];
      sorted[r].distance = d[order[r]];
      sorted_pyramid[r] = pyramid[order[r]];
      sorted_scale[r] = scale[order[r]];
    }
    scored.swap(sorted);
    pyramid.swap(sorted_pyramid);
    scale.swap(sorted_scale);
  } else {
    for (const Candidate& c : scored) pyramid.push_back(c.pyramid);
  }
  out.candidates = static_cast<int>(scored.size());
  // Two candidates' distance, H as everywhere else (the pyramid distance less the spectrum
  // part). With a finite bound (the diffusion graph's) the χ² may stop once the histogram part
  // is past what the bound allows; +∞ is then returned: farther than any neighbour.
  constexpr double kFar = std::numeric_limits<double>::infinity();
  auto bounded = [&](int a, int b, double bound) {
    const double spectrum = spectrumPartDistance(*pyramid[a], *pyramid[b], words, p);
    double h_bound = -1;  // none
    if (std::isfinite(bound)) {
      h_bound = scaled ? histogramBound(bound, spectrum, scale[a], scale[b], mean_scale)
                       : histogramBound(bound, spectrum, 1, 1, 1);
      if (h_bound < 0) return kFar;
    }
    const double h = histogramDistance(*pyramid[a], *pyramid[b], words, p, h_bound);
    if (h_bound >= 0 && h > h_bound) return kFar;
    if (!scaled) return h + spectrum;
    return locallyScaled(std::max(0.0, (h + spectrum) - spectrum), spectrum, scale[a], scale[b],
                         mean_scale);
  };
  auto between = [&](int a, int b) { return bounded(a, b, kFar); };
  // Query expansion over the same candidates: with an approximate index it re-ranks the
  // query's own candidates only.
  const size_t near = std::min(static_cast<size_t>(m), scored.size());
  if (near > 0) {
    std::vector<double> d(scored.size());
    for (size_t x = 0; x < scored.size(); ++x) d[x] = scored[x].distance;
    const std::vector<double> e =
        expandScores(d, static_cast<int>(near), [&](int i, int x) { return between(i, x); });
    for (size_t x = 0; x < scored.size(); ++x) scored[x].distance = e[x];
  }
  // Diffusion over the nearest candidates: the query's (expanded) distances, the (locally
  // scaled) distances between candidates, as the evaluation's matrix path does.
  if (diffused > 0 && scored.size() > 1) {
    std::vector<double> d(scored.size());
    for (size_t x = 0; x < scored.size(); ++x) d[x] = scored[x].distance;
    // The pool is the nearest `pool` candidates (sorted first above): the pairs that the
    // stored nearest-others lists join are asked first, so that the bounds tighten early.
    std::vector<std::pair<int, int>> first;
    if (scaled) {
      const int pool = std::min(static_cast<int>(scored.size()), diffusion.pool);
      std::unordered_map<int64_t, int> position;
      for (int x = 0; x < pool; ++x) position.emplace(scored[x].id, x);
      for (int x = 0; x < pool; ++x) {
        const Neighbours& others = scales_.list(scored[x].id);
        for (size_t e = 0; e < scales_.nearestCount(scored[x].id); ++e) {
          const auto it = position.find(others[e].first);
          if (it != position.end() && it->second != x) first.emplace_back(x, it->second);
        }
      }
    }
    const std::vector<double> s = diffuseScores(d, diffusion, bounded, first);
    for (size_t x = 0; x < scored.size(); ++x) scored[x].distance = s[x];
  }
  // The nearest shapes keep their own pyramids for the per-level distances.
  std::vector<const PyramidView*> nearest(pyramid.begin(), pyramid.begin() + near);
  std::vector<size_t> order(scored.size());
  for (size_t x = 0; x < order.size(); ++x) order[x] = x;
  const size_t k = std::min<size_t>(static_cast<size_t>(top_k), scored.size());
  std::partial_sort(
      order.begin(), order.begin() + static_cast<long>(k), order.end(), [&](size_t a, size_t b) {
        return scored[a].distance < scored[b].distance ||
               (scored[a].distance == scored[b].distance && scored[a].id < scored[b].id);
      });
  for (size_t r = 0; r < k; ++r) {
    const Candidate& c = scored[order[r]];
    const PyramidView& v = *pyramid[order[r]];
    std::vector<double> levels = levelDistances(query, v, words, p);
    double spectrum = spectrumPartDistance(query, v, words, p);
    for (const PyramidView* n : nearest) {
      const std::vector<double> more = levelDistances(*n, v, words, p);
      for (size_t l = 0; l < levels.size(); ++l) levels[l] += more[l];
      spectrum += spectrumPartDistance(*n, v, words, p);
    }
    for (double& l : levels) l /= static_cast<double>(nearest.size() + 1);
    spectrum /= static_cast<double>(nearest.size() + 1);
    auto e = entries_.find(c.id);
    out.matches.push_back({c.id, e == entries_.end() ? "" : e->second.name,
                           e == entries_.end() ? "" : e->second.label, c.distance,
                           std::move(levels), spectrum});
  }
  out.seconds = watch.lap();
  return out;
}

QueryResult Collection::queryById(int64_t id, int top_k, bool exact) {
  checkTopK(top_k);
  Stopwatch watch;
  std::shared_lock<std::shared_mutex> lock(state_);
  const PyramidView* pyramid = active_ ? index_->pyramid(id) : nullptr;
  if (!pyramid) {
    lock.unlock();
    store_->getShape(id, false);  // throws kNotFound for an unknown id
    throw Error(ErrorCode::kNotTrained,
                "no vocabulary is trained yet: call TrainVocabulary (shape-client train) first");
  }
  QueryResult r = rank(*pyramid, id, top_k, exact);
  r.seconds = watch.lap();
  return r;
}

QueryResult Collection::queryByMesh(const std::string& bytes, const std::string& format, int top_k,
                                    bool exact, bool as_sent, const Cancellation& cancel) {
  checkTopK(top_k);
  Stopwatch watch;
  // A stored mesh sent again is that shape: ranked by its stored features (so it comes first,
  // at 0), which are not computed again.
  const std::optional<int64_t> stored = store_->findDuplicate(bytes);
  CollectionResolution collection;
  {
    std::shared_lock<std::shared_mutex> lock(state_);
    if (!active_)
      throw Error(ErrorCode::kNotTrained,
                  "no vocabulary is trained yet: call TrainVocabulary (shape-client train) first");
    if (const PyramidView* pyramid = stored ? index_->pyramid(*stored) : nullptr) {
      QueryResult r = rank(*pyramid, 0, top_k, exact);
      const auto e = entries_.find(*stored);
      r.query_faces = e == entries_.end() ? 0 : e->second.faces;
      r.seconds = watch.lap();
      return r;
    }
    if (!as_sent && !stored) collection = resolution();
  }
  // With extraction workers the query's features come from one of them, as an ingest's do
  // (bit-identical to this process's, so the ranking is the same).
  ShapeExtraction x;
  if (options_.extractor) {
    IngestInput in;
    in.name = "query";  // a worker's request needs a name; it has no extension, so the
                        // format comes from `format` or the content, as here
    in.format = format;
    in.bytes = bytes;
    in.query_collection = collection;
    x = options_.extractor(in, cancel);
  } else {
    x = extractShape(bytes, format, "", options_.pipeline, limits(), false, cancel, collection);
  }
  std::shared_lock<std::shared_mutex> lock(state_);
  if (!active_) throw Error(ErrorCode::kNotTrained, "no vocabulary is trained yet");
  QueryResult r = rank(pyramidOf(x.features, *active_), 0, top_k, exact);
  r.query_faces = x.faces;
  r.query_simplified_from = x.simplified_from;
  r.seconds = watch.lap();
  return r;
}

ShapeRecord Collection::get(int64_t id, bool with_mesh) { return store_->getShape(id, with_mesh); }

std::vector<ShapeRecord> Collection::list(int64_t after_id, int page_size, const std::string& label,
                                          int64_t* total) {
  if (page_size < 1 || page_size > 1000)
    throw Error(ErrorCode::kInvalidArgument,
                "page_size must be 1..1000, got " + std::to_string(page_size));
  return store_->listShapes(after_id, page_size, label, total);
}

bool Collection::hasHistogram(int64_t id) const {
  std::shared_lock<std::shared_mutex> lock(state_);
  return entries_.count(id) > 0;
}

void Collection::remove(int64_t id) {
  checkWritable();
  std::lock_guard<std::mutex> lock(write_);
  store_->deleteShape(id);
  bool indexed = false;
  std::vector<int64_t> affected;   // the shapes that had it among their nearest others
  std::vector<int64_t> to_search;  // those of them now short of k: searched again
  {
    std::unique_lock<std::shared_mutex> state(state_);
    indexed = entries_.erase(id) > 0;
    resolution_.reset();
    if (index_) index_->remove(id);
    affected = scales_.erase(id, &to_search);
  }
  if (indexed) {
    try {
      if (!affected.empty()) {
        std::vector<std::pair<int64_t, Neighbours>> lists(to_search.size());
        {
          std::shared_lock<std::shared_mutex> state(state_);
          // One search per shape, on every core (the index is only read).
          ParallelErrors errors;
#pragma omp parallel for schedule(dynamic, 1)
          for (size_t i = 0; i < to_search.size(); ++i)
            errors.run([&] {
              const int64_t a = to_search[i];
              // A holder is in the index (write_ is held); a list left empty is not set.
              if (const PyramidView* v = index_->pyramid(a))
                lists[i] = {a, scales_.nearestOf(a, histogramDistances(*index_, *v, a))};
            });
          errors.rethrow();
        }
        {
          std::unique_lock<std::shared_mutex> state(state_);
          for (auto& [a, list] : lists)
            if (a != 0) scales_.set(a, std::move(list));
          lists = listsOf(affected);  // every list that changed, the shortened ones too
        }
        saveNeighboursQuietly(active_ ? active_->id : 0, lists);
      }
      indexChanged();
    } catch (const std::exception& e) {  // deleted and out of the index: only the upkeep failed
      std::cerr << "warning: after deleting shape " << id << ": " << e.what() << "\n";
    }
  }
}

VocabularyRecord Collection::train(const TrainParams& params, const Cancellation& cancel,
                                   std::map<std::string, double>* seconds) {
  checkWritable();
  std::lock_guard<std::mutex> lock(write_);
  Stopwatch watch;
  auto lap = [&](const char* stage) {
    const double s = watch.lap();
    if (seconds) (*seconds)[stage] = s;
  };
  const char* what = "training";

  // Histograms of `features` under `rec`, in parallel, cancellable.
  auto histogramsOf = [&](const std::vector<std::pair<int64_t, ShapeFeatures>>& features,
                          const VocabularyRecord& rec) {
    std::vector<std::pair<int64_t, Eigen::VectorXd>> out(features.size());
    ParallelErrors errors;
#pragma omp parallel for schedule(dynamic, 8)
    for (size_t i = 0; i < features.size(); ++i)
      errors.run([&] {
        cancel.check(what);
        out[i] = {features[i].first, pyramidOf(features[i].second, rec)};
      });
    errors.rethrow();
    return out;
  };

  VocabularyRecord rec;
  std::vector<std::pair<int64_t, Eigen::VectorXd>> histograms;  // the ones to store
  State state;
  if (params.activate_id > 0) {
    rec = store_->getVocabulary(params.activate_id);
    const auto features = store_->loadFeatures(store_->shapesWithoutHistogram(rec.id));
    lap("load");
    histograms = histogramsOf(features, rec);
    lap("histograms");
    auto all = store_->histograms(rec.id);
    all.insert(all.end(), histograms.begin(), histograms.end());
    std::sort(all.begin(), all.end(),
              [](const auto& a, const auto& b) { return a.first < b.first; });
    cancel.check(what);
    state = makeState(rec, std::move(all), store_->catalog(), false);
    cancel.check(what);
    store_->activateVocabulary(rec.id, histograms);
  } else {
    RetrievalOptions o = options_.pipeline;
    if (params.vocabulary_size) {
      o.vocabulary.size = *params.vocabulary_size;
    } else {
      // A retrain keeps the active vocabulary's word count, so the vectors keep their length
      // (and a query its cost) when the default has changed since that vocabulary was made.
      std::shared_lock<std::shared_mutex> read(state_);
      if (active_) o.vocabulary.size = active_->vocabulary.options.size;
    }
    if (params.coding) o.coding = *params.coding;
    if (params.levels) o.pyramid.levels = *params.levels;
    if (params.combine) o.pyramid.combine = *params.combine;
    if (params.distance) o.pyramid.distance = *params.distance;
    if (params.spectrum) o.pyramid.spectrum = *params.spectrum;
    if (params.geodesic) o.pyramid.geodesic = *params.geodesic;
    if (params.seed) o.vocabulary.seed = *params.seed;
    if (params.restarts) o.vocabulary.restarts = *params.restarts;
    if (params.max_samples) o.vocabulary.max_samples = *params.max_samples;

    const auto features = store_->loadFeatures();
    lap("load");
    if (features.empty())
      throw Error(ErrorCode::kFailedPrecondition,
                  "the collection is empty: ingest shapes before training a vocabulary");
    const std::vector<ShapeRecord> catalog = store_->catalog();
    std::map<int64_t, std::string> hash_of;
    for (const ShapeRecord& r : catalog) hash_of[r.id] = r.content_hash;
    std::vector<TrainingShape> training;
    training.reserve(features.size());
    for (const auto& [id, f] : features) training.push_back(trainingShape(f, hash_of[id]));
    cancel.check(what);
    rec.vocabulary = trainInHashOrder(training, o, cancel);
    rec.vocabulary.descriptor = describeOptions(o);
    rec.coding = o.coding;
    rec.pyramid = o.pyramid;
    rec.area_weighted = o.area_weighted;
    rec.options = describeOptions(o);
    lap("vocabulary");
    histograms = histogramsOf(features, rec);
    lap("histograms");
    cancel.check(what);
    state = makeState(rec, Pyramids(histograms), catalog, false);
    cancel.check(what);
    rec.id = store_->insertVocabulary(rec, histograms, true);
  }
  lap("store");
  // Committed: from here on nothing may leave the served state behind the database.
  VocabularyRecord stored = rec;
  stored.active = true;
  try {
    stored = store_->getVocabulary(rec.id);
  } catch (const std::exception& e) {
    std::cerr << "warning: vocabulary " << rec.id << " is stored but could not be read back ("
              << e.what() << ")\n";
  }
  state.active = stored;
  const auto computed = std::move(state.computed);
  installState(std::move(state));  // frees the state it replaced
  std::vector<std::pair<int64_t, Eigen::VectorXd>>().swap(histograms);
  saveNeighboursQuietly(rec.id, computed);
  saveIndexQuietly();
  releaseFreeHeap();  // the old state, the features trained on and the index file's buffers
  lap("index");
  return stored;
}

FsgShape Collection::fsgOf(int64_t id, const FsgOptions& options, int eigenpairs,
                           const Cancellation& cancel) {
  if (eigenpairs < 3 || eigenpairs > 1000)
    throw Error(ErrorCode::kInvalidArgument, "eigenpairs must be 3..1000");
  const ShapeRecord r = store_->getShape(id, true);
  PrepareOptions prepare;  // no decimation: vertex numbers stay those of the file
  PreparedMesh mesh = loadMeshFromBytes(r.mesh, r.format, prepare, readLimitsOf(limits()));
  cancel.check("reading the mesh");
  return fsgShape(std::move(mesh), options, eigenpairs, cancel);
}

CollectionStats Collection::stats() {
  CollectionStats s;
  s.shapes = store_->countShapes();
  s.labelled = store_->countLabelled();
  s.vocabularies = store_->countVocabularies();
  s.database_bytes = store_->fileBytes();
  s.schema_version = store_->schemaVersion();
  s.defaults = describeAllOptions(options_.pipeline);
  s.features = describeFeatureOptions(options_.pipeline);
  std::shared_lock<std::shared_mutex> lock(state_);
  s.active = active_;
  if (s.active) s.active->histograms = static_cast<int>(entries_.size());
  s.index = index_ ? index_->name() : "none";
  s.index_opened = index_opened_;
  s.index_open_seconds = index_open_seconds_;
  s.indexed = index_ ? index_->size() : 0;
  s.resolution = resolution();
  return s;
}

CollectionEvaluation Collection::evaluate(const Cancellation& cancel) {
  Stopwatch watch;
  std::shared_lock<std::shared_mutex> lock(state_);
  if (!active_)
    throw Error(ErrorCode::kNotTrained,
                "no vocabulary is trained yet: call TrainVocabulary (shape-client train) first");
  std::vector<Eigen::VectorXd> pyramids;
  std::vector<int64_t> ids;
  std::vector<int> labels;
  std::vector<std::string> classes;
  std::map<std::string, int> class_index;
  for (const auto& [id, e] : entries_) {
    if (e.label.empty()) continue;
    auto it = class_index.find(e.label);
    if (it == class_index.end()) {
      it = class_index.emplace(e.label, static_cast<int>(classes.size())).first;
      classes.push_back(e.label);
    }
    pyramids.push_back(*index_->pyramid(id));
    ids.push_back(id);
    labels.push_back(it->second);
  }
  if (pyramids.size() < 2)
    throw Error(ErrorCode::kFailedPrecondition,
                "evaluation needs at least two labelled shapes; ingest them with labels");
  if (pyramids.size() > static_cast<size_t>(kMaxEvaluatedShapes))
    throw Error(ErrorCode::kResourceExhausted,
                "evaluation ranks every labelled shape against every other (an N x N distance "
                "matrix): " +
                    std::to_string(pyramids.size()) +
                    " labelled shapes is above the "
                    "limit of " +
                    std::to_string(kMaxEvaluatedShapes) +
                    "; evaluate a labelled subset in a collection of its own");
  cancel.check("the evaluation");
  CollectionEvaluation out;
  Eigen::MatrixXd S;
  Eigen::MatrixXd plain =
      distanceMatrix(pyramids, active_->vocabulary.size(), active_->pyramid, cancel, &S);
  if (scales_.k() > 0) {
    // As queries rank: each shape's scale from the whole collection, not only the labelled.
    Eigen::VectorXd scales(plain.rows());
    for (Eigen::Index i = 0; i < scales.size(); ++i) scales[i] = scales_.scale(ids[i]);
    plain = locallyScaledMatrix(histogramPart(plain, S), S, scales, scales_.mean());
  }
  cancel.check("the evaluation");
  const Eigen::MatrixXd D =
      diffuseQueries(expandQueries(plain, options_.pipeline.query_expansion, cancel), plain,
                     options_.pipeline.diffusion, cancel);
  cancel.check("the evaluation");
  out.report = evaluateRetrieval(D, labels, classes);
  out.shapes = static_cast<int>(pyramids.size());
  out.vocabulary_id = active_->id;
  out.seconds = watch.lap();
  return out;
}

}  // namespace shape
