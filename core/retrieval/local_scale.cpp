#include "retrieval/local_scale.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace shape {
namespace {

constexpr double kSmallestScale = 1e-12;

}  // namespace

double kthSmallest(std::vector<double>& values, int k) {
  if (values.empty()) return 0;
  const size_t at = std::min(values.size(), static_cast<size_t>(std::max(k, 1))) - 1;
  std::nth_element(values.begin(), values.begin() + static_cast<long>(at), values.end());
  return values[at];
}

double locallyScaled(double histograms, double spectrum, double scale_a, double scale_b,
                     double mean_scale) {
  // A shape with no scale (or whose k-th nearest is an exact copy) counts at the mean scale.
  const double a = std::max(scale_a > 0 ? scale_a : mean_scale, kSmallestScale);
  const double b = std::max(scale_b > 0 ? scale_b : mean_scale, kSmallestScale);
  return std::max(histograms, 0.0) * mean_scale / std::sqrt(a * b) + spectrum;
}

double histogramBound(double bound, double spectrum, double scale_a, double scale_b,
                      double mean_scale) {
  if (!std::isfinite(bound)) return std::numeric_limits<double>::infinity();
  const double a = std::max(scale_a > 0 ? scale_a : mean_scale, kSmallestScale);
  const double b = std::max(scale_b > 0 ? scale_b : mean_scale, kSmallestScale);
  // Rounding moves the scaled sum by a few ulps of `bound`; 1e-9 of it is ample.
  const double room = bound - spectrum + 1e-9 * std::abs(bound);
  if (room < 0) return -1;
  return room * std::sqrt(a * b) / mean_scale * (1 + 1e-9);
}

double meanScale(const Eigen::VectorXd& scales) {
  double sum = 0;
  int n = 0;
  for (double s : scales)
    if (s > 0) sum += s, ++n;
  return n > 0 ? sum / n : 1.0;
}

Eigen::VectorXd localScales(const Eigen::MatrixXd& H, int k) {
  const Eigen::Index N = H.rows();
  Eigen::VectorXd scales(N);
  std::vector<double> row;
  for (Eigen::Index i = 0; i < N; ++i) {
    row.clear();
    for (Eigen::Index j = 0; j < N; ++j)
      if (j != i) row.push_back(H(i, j));
    scales[i] = kthSmallest(row, k);
  }
  return scales;
}

Eigen::MatrixXd locallyScaledMatrix(const Eigen::MatrixXd& H, const Eigen::MatrixXd& S, int k,
                                    const Cancellation& cancel) {
  if (k <= 0) return H + S;
  const Eigen::VectorXd scales = localScales(H, k);
  cancel.check("the local scaling");
  return locallyScaledMatrix(H, S, scales, meanScale(scales));
}

Eigen::MatrixXd locallyScaledMatrix(const Eigen::MatrixXd& H, const Eigen::MatrixXd& S,
                                    const Eigen::VectorXd& scales, double mean_scale) {
  const Eigen::Index N = H.rows();
  Eigen::MatrixXd D(N, N);
  for (Eigen::Index i = 0; i < N; ++i)
    for (Eigen::Index j = 0; j < N; ++j)
      D(i, j) = i == j ? 0 : locallyScaled(H(i, j), S(i, j), scales[i], scales[j], mean_scale);
  return D;
}

Eigen::MatrixXd histogramPart(const Eigen::MatrixXd& D, const Eigen::MatrixXd& S) {
  return (D - S).cwiseMax(0.0);
}

namespace {

bool nearer(const std::pair<int64_t, double>& a, const std::pair<int64_t, double>& b) {
  return a.second < b.second || (a.second == b.second && a.first < b.first);
}

const Neighbours kNone;

}  // namespace

double NeighbourScales::scale(int64_t id) const {
  auto it = lists_.find(id);
  if (it == lists_.end() || it->second.empty()) return 0;
  const Neighbours& l = it->second;
  return l[std::min(l.size(), static_cast<size_t>(std::max(k_, 1))) - 1].second;
}

size_t NeighbourScales::nearestCount(int64_t id) const {
  return std::min(list(id).size(), static_cast<size_t>(std::max(k_, 0)));
}

const Neighbours& NeighbourScales::list(int64_t id) const {
  auto it = lists_.find(id);
  return it == lists_.end() ? kNone : it->second;
}

void NeighbourScales::account(double scale, int sign) {
  if (scale > 0) sum_ += sign * scale, count_ += sign;
  if (count_ == 0) sum_ = 0;  // no drift once empty
}

Neighbours NeighbourScales::nearestOf(int64_t id, const Neighbours& scored) const {
  Neighbours out;
  out.reserve(scored.size());
  for (const auto& e : scored)
    if (e.first != id) out.push_back(e);
  const size_t keep = std::min(out.size(), static_cast<size_t>(std::max(capacity_, 0)));
  std::partial_sort(out.begin(), out.begin() + static_cast<long>(keep), out.end(), nearer);
  out.resize(keep);
  return out;
}

void NeighbourScales::link(int64_t held, int64_t holder) { holders_[held].push_back(holder); }

void NeighbourScales::unlink(int64_t held, int64_t holder) {
  auto it = holders_.find(held);
  if (it == holders_.end()) return;
  std::vector<int64_t>& h = it->second;
  auto at = std::find(h.begin(), h.end(), holder);
  if (at == h.end()) return;
  *at = h.back();
  h.pop_back();
  if (h.empty()) holders_.erase(it);
}

void NeighbourScales::set(int64_t id, Neighbours list) {
  list = nearestOf(id, list);
  account(scale(id), -1);
  Neighbours& slot = lists_[id];
  for (const auto& e : slot) unlink(e.first, id);
  slot = std::move(list);
  for (const auto& e : slot) link(e.first, id);
  account(scale(id), +1);
}

std::vector<int64_t> NeighbourScales::insert(int64_t id, const Neighbours& scored) {
  std::vector<int64_t> changed{id};
  set(id, scored);
  for (const auto& [other, d] : scored) {
    if (other == id) continue;
    auto it = lists_.find(other);
    if (it == lists_.end()) continue;
    Neighbours& l = it->second;
    const std::pair<int64_t, double> entry{id, d};
    // A list holds its shape's true nearest as far as it goes, so a shape farther than its
    // last joins only a list of every other shape (`id` and `other` aside) that has room.
    const bool every_other = l.size() + 2 >= lists_.size();
    const bool nearer_than_last = l.empty() || nearer(entry, l.back());
    if (!nearer_than_last && !(every_other && static_cast<int>(l.size()) < capacity_)) continue;
    account(scale(other), -1);
    l.insert(std::upper_bound(l.begin(), l.end(), entry, nearer), entry);
    link(id, other);
    if (static_cast<int>(l.size()) > capacity_) {
      unlink(l.back().first, other);
      l.pop_back();
    }
    account(scale(other), +1);
    changed.push_back(other);
  }
  return changed;
}

std::vector<int64_t> NeighbourScales::erase(int64_t id, std::vector<int64_t>* to_search) {
  auto it = lists_.find(id);
  if (it != lists_.end()) {
    account(scale(id), -1);
    for (const auto& e : it->second) unlink(e.first, id);
    lists_.erase(it);
  }
  std::vector<int64_t> affected;
  if (auto h = holders_.find(id); h != holders_.end()) {
    affected = std::move(h->second);
    holders_.erase(h);
  }
  std::sort(affected.begin(), affected.end());
  affected.erase(std::unique(affected.begin(), affected.end()), affected.end());
  for (int64_t other : affected) {
    auto held = lists_.find(other);
    if (held == lists_.end()) continue;  // not reached: a holder has a list
    Neighbours& l = held->second;
    account(scale(other), -1);
    l.erase(std::remove_if(l.begin(), l.end(), [id](const auto& e) { return e.first == id; }),
            l.end());
    account(scale(other), +1);
    if (to_search && static_cast<int>(l.size()) < k_) to_search->push_back(other);
  }
  return affected;
}

}  // namespace shape
