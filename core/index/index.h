// Candidate search over pyramid vectors (every FLANN call is in flann_index.cpp).
//
// One small interface (as FAISS's): add, remove, search, save, load. The index holds the
// pyramids and ranks by the exact flip-aware pyramid distance (SPEC §4); brute force is one
// kind, both the one used for small collections and the ground truth the approximate kinds
// (FLANN trees, which only propose candidates to re-rank) are measured against.
//
// The ISPM distance takes, at each level, the smaller of the two orientations of φ_2. An
// index over plain vectors cannot express that minimum, so each shape enters twice: as it
// is and with every level's partitions reversed. For one level (the default) the smaller of
// the two point distances is then exactly the combined distance; for more levels it is an
// upper bound that the re-rank corrects.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "bof/pyramid.h"
#include "index/row_store.h"
#include "index/spectrum_probe.h"

namespace shape {

enum class IndexKind {
  kAuto,    // exact below IndexOptions::exact_below shapes, else the k-means tree
  kExact,   // brute force
  kKdTree,  // FLANN randomized kd-tree forest
  kKMeans,  // FLANN hierarchical k-means tree
};

struct IndexOptions {
  IndexKind kind = IndexKind::kAuto;
  int exact_below = 5000;  // kAuto: brute force for collections smaller than this
  int trees = 4;           // kd-tree forest size
  int branching = 32;      // k-means tree branching factor
  int iterations = 5;      // k-means iterations per tree node (build time vs. quality)
  int checks = 512;        // points FLANN visits per search (more = higher recall, slower)
  unsigned seed = 1;       // FLANN's random choices
};

IndexKind parseIndexKind(const std::string& name);  // auto, exact, kdtree, kmeans
const char* indexKindName(IndexKind kind);

// A shape's vector as the index keeps it (a row of its RowStore).
using PyramidView = Eigen::Map<const Eigen::VectorXd>;

struct Candidate {
  int64_t id;
  double distance;             // the exact pyramid distance (SPEC §4)
  const PyramidView* pyramid;  // the index's copy, valid until the index next changes
  double spectrum = 0;         // the spectrum channel's part of `distance`
};

struct SearchParams {
  int sorted = 10;      // the nearest this many come first, in order (ties by id)
  int pool = 200;       // an approximate kind proposes this many shapes, re-ranked exactly
  int64_t exclude = 0;  // a shape left out (the query's own id); 0 = none
  bool exact = false;   // score every shape, whatever the kind
};

// The vector each shape enters an approximate index as, in the chosen orientation: per-level
// weights of the combination applied (so the metric adds up like the combined distance).
Eigen::VectorXf indexVector(const PyramidRef& pyramid, int words, const PyramidOptions& p,
                            bool flipped);

// The index owns the collection's pyramids and ranks them: every kind answers with exact
// distances, the approximate ones over the candidates their structure proposes.
class PyramidIndex {
 public:
  PyramidIndex(int words, const PyramidOptions& pyramid);
  virtual ~PyramidIndex() = default;
  virtual IndexKind kind() const = 0;
  const char* name() const { return indexKindName(kind()); }

  // Adds a shape's pyramid, or replaces the one it has. Throws Error(kInvalidArgument) for a
  // vector that does not fit the layout (vectorLength of the words and options).
  void add(int64_t id, const PyramidRef& pyramid);
  void remove(int64_t id);
  int64_t size() const { return static_cast<int64_t>(pyramids_.size()); }
  // A shape's pyramid, nullptr when the index does not hold it.
  const PyramidView* pyramid(int64_t id) const;
  // Every pyramid, by id.
  const std::map<int64_t, PyramidView>& pyramids() const { return pyramids_; }
  int words() const { return words_; }
  const PyramidOptions& pyramidOptions() const { return pyramid_; }

  // The shapes scored against `query` by the exact flip-aware pyramid distance, `exclude`
  // left out; the nearest params.sorted first, in order (ties by id), the rest after them in
  // no particular order. An exact search (the exact kind, params.exact, or no more shapes than
  // params.pool) scores every shape; an approximate kind scores the params.pool shapes its
  // structure proposes and, with a spectrum channel, the params.pool nearest by that channel
  // (index/spectrum_probe.h). Throws Error(kInvalidArgument) for a query that does not fit
  // the layout.
  std::vector<Candidate> search(const PyramidRef& query, const SearchParams& params) const;

  // Writes the index structure atomically to `path` with a header naming `tag` (the
  // database state it was built from), removed shapes included (openIndex brings the file
  // up to date). Brute force writes nothing. Safe alongside searches.
  virtual void save(const std::string& path, const std::string& tag) const = 0;

  // Whether the structure has drifted far enough from a fresh build to rebuild it: the
  // approximate kinds once the shapes added since the build outnumber those it was built
  // over, or removed ones outnumber the live ones. Inserts and removals never rebuild by
  // themselves (the owner rebuilds off to the side and swaps the new index in).
  virtual bool wantsRebuild() const { return false; }

 protected:
  // Approximate kinds: up to n distinct shape ids near `query` by the structure's own
  // distance. Never called for the exact kind.
  virtual std::vector<int64_t> propose(const PyramidRef& query, int n) const = 0;
  // The structure's part of add and remove (after the pyramid is stored, before it goes).
  virtual void addPoints(int64_t id, const PyramidRef& pyramid) = 0;
  virtual void removePoints(int64_t id) = 0;
  // Stores a pyramid without touching the structure (a build fills both at once); throws as
  // add() does.
  void keep(int64_t id, const PyramidRef& pyramid);

 private:
  int words_;
  PyramidOptions pyramid_;
  // The pyramids in rows_ (bulk blocks in huge pages: util/huge_pages.h), by id.
  RowStore rows_;
  std::map<int64_t, PyramidView> pyramids_;
  // With a spectrum channel: the shapes an approximate search also scores exactly.
  std::unique_ptr<SpectrumProbe> probe_;
};

using Pyramids = std::vector<std::pair<int64_t, Eigen::VectorXd>>;

// Builds an index over (id, pyramid) pairs (moved in: the index keeps them).
std::unique_ptr<PyramidIndex> buildIndex(Pyramids pyramids, int words,
                                         const PyramidOptions& pyramid,
                                         const IndexOptions& options);

// What opening a saved index did.
struct IndexOpenReport {
  bool loaded = false;  // the file was used and brought up to date; false: built anew
  std::string reason;   // why the file was not used ("" when it was, or there is none)
  int64_t added = 0;    // shapes in `pyramids` the file did not hold
  int64_t removed = 0;  // shapes the file held that are no longer in `pyramids`
  int64_t saved = 0;    // live shapes in the file
};

// Opens the index over `pyramids` (moved in), the collection as it is now. A file saved
// with the same `tag` is loaded and brought up to date: the shapes it holds that are gone
// are removed, those it lacks are added, so it need not have been saved after the last
// change (a kill -9 or a delete since is fine). Shape ids must never be reused and a shape's
// pyramid must not change under one tag. Builds anew when the file is missing, written for
// another tag or layout, corrupt, or when more than half of its shapes changed since.
// Never throws for a bad file (it is only a cache).
std::unique_ptr<PyramidIndex> openIndex(const std::string& path, const std::string& tag,
                                        Pyramids pyramids, int words, const PyramidOptions& pyramid,
                                        const IndexOptions& options, IndexOpenReport* report);

// openIndex without the fallback: nullptr (and why in *reason) when the file cannot be used.
std::unique_ptr<PyramidIndex> loadIndex(const std::string& path, const std::string& tag,
                                        const Pyramids& pyramids, int words,
                                        const PyramidOptions& pyramid, const IndexOptions& options,
                                        std::string* reason, IndexOpenReport* report = nullptr);

// The kind buildIndex picks for n shapes.
IndexKind chooseIndexKind(int64_t n, const IndexOptions& options);

}  // namespace shape
