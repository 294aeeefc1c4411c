// Local scaling of the histogram distances (a contextual dissimilarity measure: Jégou, Harzallah
// and Schmid 2007, "A contextual dissimilarity measure for accurate and efficient image
// search"; the same σ as Zelnik-Manor and Perona's self-tuning affinities). Not in the paper
// (docs/design.md "Local scaling").
//
// Some classes sit in dense parts of the histogram space and others in sparse ones, so a fixed
// distance says "near" at different values for different shapes: a shape whose histograms are
// far from everything (a sparse class, a mesh with a defect) draws no neighbours of its own
// class in time, and a dense class's members crowd other queries' lists. Each shape x gets a
// local scale σ_x, the histogram distance to its k-th nearest other shape in the collection,
// and the histogram part of a distance is read in those units:
//
//   d'(a, b) = H(a, b) · σ̄ / √(σ_a σ_b) + S(a, b)
//
// with H the histogram part of the pyramid distance, S the spectrum channel's part (left as it
// is: it compares whole spectra, not a collection's density) and σ̄ the mean σ, which keeps the
// histogram part's overall size and so the channels' balance. The ranking (and the diffusion
// after it) uses d'. The evaluation and the service compute σ and d' through these functions.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cstdint>
#include <unordered_map>
#include <utility>
#include <vector>

#include "util/cancel.h"

namespace shape {

// The k-th smallest of `values` (k ≥ 1; the largest when there are fewer than k), or 0 for
// none. `values` is reordered.
double kthSmallest(std::vector<double>& values, int k);

// σ_a / σ_b given, the scaled distance. A σ of 0 (no scale known, or a k-th nearest that is an
// exact copy) is read as the mean scale, and every σ is at least 1e-12.
double locallyScaled(double histograms, double spectrum, double scale_a, double scale_b,
                     double mean_scale);

// A bound on the histogram part for a bound on the scaled distance: whenever
// locallyScaled(h, spectrum, scale_a, scale_b, mean_scale) ≤ bound, h ≤ the result (with a
// margin for rounding), so a pair whose h is larger is farther than `bound`. scale_a = scale_b
// = mean_scale gives the bound of the plain sum h + spectrum. −1 when no h fits (the spectrum
// part alone is past the bound); +∞ for an infinite bound.
double histogramBound(double bound, double spectrum, double scale_a, double scale_b,
                      double mean_scale);

// The mean of the positive scales (1 when there is none).
double meanScale(const Eigen::VectorXd& scales);

// Each row's σ: the k-th smallest H(i, j) over j ≠ i.
Eigen::VectorXd localScales(const Eigen::MatrixXd& H, int k);

// d' of every pair from the all-pairs histogram part H and spectrum part S (both symmetric,
// zero diagonal); k = 0 returns H + S. Throws Error(kCancelled) once `cancel` fires.
Eigen::MatrixXd locallyScaledMatrix(const Eigen::MatrixXd& H, const Eigen::MatrixXd& S, int k,
                                    const Cancellation& cancel = {});

// d' of every pair from H and S with given scales (one per row) and mean scale.
Eigen::MatrixXd locallyScaledMatrix(const Eigen::MatrixXd& H, const Eigen::MatrixXd& S,
                                    const Eigen::VectorXd& scales, double mean_scale);

// H from pyramid distances D and their spectrum parts S (distanceMatrix with spectrum_part):
// D − S, at least 0. The service takes H the same way, a candidate's distance less its
// spectrum part, so that both rank on the same numbers.
Eigen::MatrixXd histogramPart(const Eigen::MatrixXd& D, const Eigen::MatrixXd& S);

// A shape's nearest others by histogram distance: (id, distance), nearest first (ties by id).
using Neighbours = std::vector<std::pair<int64_t, double>>;

// The service's local scales: every stored shape's nearest others, kept up to date as shapes
// come and go, so that σ_x (the k-th distance, or the largest one while the collection has no
// more than k others) is what localScales() gives over the same collection, as long as each
// new shape's list comes from an exact search (approximate searches may miss a neighbour).
//
// A list keeps up to `capacity` ≥ k nearest (the shape's true nearest as far as they go), so a
// delete only shortens the lists that held the shape; a list needs a new search only once it
// is down to fewer than k. With capacity 2k that is one search per k + 1 deletes among its
// nearest, not one per delete.
class NeighbourScales {
 public:
  explicit NeighbourScales(int k = 0, int capacity = 0) : k_(k), capacity_(std::max(k, capacity)) {}
  int k() const { return k_; }
  int capacity() const { return capacity_; }
  bool has(int64_t id) const { return lists_.count(id) > 0; }
  // σ of a shape (its k-th entry, or its last while it has fewer); 0 when it has no list (or an
  // empty one).
  double scale(int64_t id) const;
  // The mean σ over the shapes with σ > 0 (1 when there is none).
  double mean() const { return count_ > 0 ? sum_ / count_ : 1.0; }
  // A shape's list, nearest first: up to `capacity` entries, of which the first k (or fewer)
  // are its k nearest.
  const Neighbours& list(int64_t id) const;
  // How many of list(id)'s entries are its k nearest: min(k, its length).
  size_t nearestCount(int64_t id) const;
  // The `capacity` nearest of `scored` (distances to `id`'s others; `id` itself is skipped).
  Neighbours nearestOf(int64_t id, const Neighbours& scored) const;
  // Sets a shape's list (sorted and cut to `capacity` here).
  void set(int64_t id, Neighbours list);
  // A new shape and its distances to (some of) the others: its own list from them, and every
  // other whose list it joins (it is nearer than the list's last, or the list holds every
  // other shape and has room). Returns the ids whose lists changed, `id` first.
  std::vector<int64_t> insert(int64_t id, const Neighbours& scored);
  // Forgets a shape. Returns the others whose lists held it, in increasing id: each lost that
  // entry. Those of them left with fewer than k entries are also put in *to_search (in
  // increasing id): the caller recomputes them (set()); the rest keep a σ as exact as their lists
  // were. Costs the size of those lists, not of the collection (each shape knows whose lists hold
  // it).
  std::vector<int64_t> erase(int64_t id, std::vector<int64_t>* to_search = nullptr);

 private:
  void account(double scale, int sign);
  void link(int64_t held, int64_t holder);    // holder's list now holds `held`
  void unlink(int64_t held, int64_t holder);  // no longer
  int k_;
  int capacity_;
  std::unordered_map<int64_t, Neighbours> lists_;
  std::unordered_map<int64_t, std::vector<int64_t>> holders_;  // id → shapes whose lists hold it
  double sum_ = 0;
  int64_t count_ = 0;
};

}  // namespace shape
