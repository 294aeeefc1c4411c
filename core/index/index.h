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
#include <vector>

#include "bof/pyramid.h"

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
  int checks = 1024;       // leaves FLANN visits per search (more = higher recall, slower)
  unsigned seed = 1;       // FLANN's random choices
};

IndexKind parseIndexKind(const std::string& name);  // auto, exact, kdtree, kmeans
const char* indexKindName(IndexKind kind);

struct Candidate {
  int64_t id;
  double distance;                 // the exact pyramid distance (SPEC §4)
  const Eigen::VectorXd* pyramid;  // the index's copy, valid until the index next changes
};

struct SearchParams {
  int sorted = 10;      // the nearest this many come first, in order (ties by id)
  int pool = 200;       // an approximate kind proposes this many shapes, re-ranked exactly
  int64_t exclude = 0;  // a shape left out (the query's own id); 0 = none
  bool exact = false;   // score every shape, whatever the kind
};

// The vector each shape enters an approximate index as, in the chosen orientation: per-level
// weights of the combination applied (so the metric adds up like the combined distance).
Eigen::VectorXf indexVector(const Eigen::VectorXd& pyramid, int words, const PyramidOptions& p,
                            bool flipped);

// The index owns the collection's pyramids and ranks them: every kind answers with exact
// distances, the approximate ones over the candidates their structure proposes.
class PyramidIndex {
 public:
  PyramidIndex(int words, const PyramidOptions& pyramid) : words_(words), pyramid_(pyramid) {}
  virtual ~PyramidIndex() = default;
  virtual IndexKind kind() const = 0;
  const char* name() const { return indexKindName(kind()); }

  // Adds a shape's pyramid, or replaces the one it has.
  void add(int64_t id, const Eigen::VectorXd& pyramid);
  void remove(int64_t id);
  int64_t size() const { return static_cast<int64_t>(pyramids_.size()); }
  // A shape's pyramid, nullptr when the index does not hold it.
  const Eigen::VectorXd* pyramid(int64_t id) const;
  // Every pyramid, by id.
  const std::map<int64_t, Eigen::VectorXd>& pyramids() const { return pyramids_; }
  int words() const { return words_; }
  const PyramidOptions& pyramidOptions() const { return pyramid_; }

  // The shapes scored against `query` by the exact flip-aware pyramid distance, `exclude`
  // left out; the nearest params.sorted first, in order (ties by id), the rest after them in
  // no particular order. An exact search (the exact kind, params.exact, or no more shapes than
  // params.pool) scores every shape; an approximate kind scores the params.pool shapes its
  // structure proposes. Throws Error(kInvalidArgument) for a query that does not fit the
  // layout.
  std::vector<Candidate> search(const Eigen::VectorXd& query, const SearchParams& params) const;

  // Writes the index structure atomically to `path` with a header naming `tag` (the
  // database state it was built from). Brute force writes nothing.
  virtual void save(const std::string& path, const std::string& tag) const = 0;

 protected:
  // Approximate kinds: up to n distinct shape ids near `query` by the structure's own
  // distance. Never called for the exact kind.
  virtual std::vector<int64_t> propose(const Eigen::VectorXd& query, int n) const = 0;
  // The structure's part of add and remove (after the pyramid is stored, before it goes).
  virtual void addPoints(int64_t id, const Eigen::VectorXd& pyramid) = 0;
  virtual void removePoints(int64_t id) = 0;
  // Stores a pyramid without touching the structure (a build fills both at once).
  void keep(int64_t id, const Eigen::VectorXd& pyramid) { pyramids_[id] = pyramid; }

 private:
  int words_;
  PyramidOptions pyramid_;
  std::map<int64_t, Eigen::VectorXd> pyramids_;
};

// Builds an index over (id, pyramid) pairs.
std::unique_ptr<PyramidIndex> buildIndex(
    const std::vector<std::pair<int64_t, Eigen::VectorXd>>& pyramids, int words,
    const PyramidOptions& pyramid, const IndexOptions& options);

// Loads an index saved with `tag` over the same pyramids. Returns nullptr (and says why in
// *reason) when the file is missing, written for another tag, or corrupt: then build anew.
std::unique_ptr<PyramidIndex> loadIndex(
    const std::string& path, const std::string& tag,
    const std::vector<std::pair<int64_t, Eigen::VectorXd>>& pyramids, int words,
    const PyramidOptions& pyramid, const IndexOptions& options, std::string* reason);

// The kind buildIndex picks for n shapes.
IndexKind chooseIndexKind(int64_t n, const IndexOptions& options);

}  // namespace shape
