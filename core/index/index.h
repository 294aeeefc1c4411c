// Candidate search over pyramid vectors (every FLANN call is in flann_index.cpp).
//
// One small interface (as FAISS's): add, remove, search, save, load; a brute-force
// implementation that is both the fallback for small collections and the ground truth the
// approximate ones are measured against. The index only proposes candidates: the caller
// re-ranks them with the exact flip-aware pyramid distance (SPEC §4).
//
// The ISPM distance takes, at each level, the smaller of the two orientations of φ_2. An
// index over plain vectors cannot express that minimum, so each shape enters twice: as it
// is and with every level's partitions reversed. For one level (the default) the smaller of
// the two point distances is then exactly the combined distance; for more levels it is an
// upper bound that the re-rank corrects.
#pragma once

#include <Eigen/Core>
#include <cstdint>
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
  double distance;  // the index's distance (not the exact pyramid distance)
};

// The vector each shape enters the index as, in the chosen orientation: per-level weights
// of the combination applied (so the metric adds up like the combined distance).
Eigen::VectorXf indexVector(const Eigen::VectorXd& pyramid, int words, const PyramidOptions& p,
                            bool flipped);

class PyramidIndex {
 public:
  virtual ~PyramidIndex() = default;
  virtual void add(int64_t id, const Eigen::VectorXd& pyramid) = 0;
  virtual void remove(int64_t id) = 0;
  // Up to n distinct shape ids, nearest first.
  virtual std::vector<Candidate> search(const Eigen::VectorXd& pyramid, int n) const = 0;
  virtual int64_t size() const = 0;  // shapes (not points)
  virtual std::string name() const = 0;
  // Writes the index structure atomically to `path` with a header naming `tag` (the
  // database state it was built from). Brute force writes nothing.
  virtual void save(const std::string& path, const std::string& tag) const = 0;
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
