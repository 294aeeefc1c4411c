// The first terms of every shape's global channels (the spectrum channel's, the geodesic
// channel's) side by side, scanned in full to propose the shapes nearest by them. An
// approximate index's trees hold the partitions only (the channels are L1 terms in a χ²
// space), so without this a shape near the query by its global channels but not by its
// partitions never reaches the exact re-rank.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <unordered_map>
#include <vector>

namespace shape {

class SpectrumProbe {
 public:
  // Terms kept per shape and channel: the spectrum channel weighs term i by 1/i, and the
  // geodesic channel's magnitudes fall off fast, so the first ones carry most of each
  // distance (docs/design.md).
  static constexpr int kTermsPerChannel = 16;
  static constexpr int kChannels = 2;
  static constexpr int kTerms = kTermsPerChannel * kChannels;

  // `offsets`: where each channel (a count, then the terms) starts in a shape's vector (at
  // most kChannels; the probe's distance is the sum of their L1 distances).
  explicit SpectrumProbe(std::vector<Eigen::Index> offsets);
  explicit SpectrumProbe(Eigen::Index offset) : SpectrumProbe(std::vector<Eigen::Index>{offset}) {}

  // Adds a shape's terms, or replaces the ones it has; the terms past its count are 0.
  void put(int64_t id, const Eigen::Ref<const Eigen::VectorXd>& vector);
  void erase(int64_t id);
  size_t size() const { return ids_.size(); }

  // Up to n ids nearest to `query` by the L1 distance of the kept terms, `exclude` left out,
  // nearest first (ties by id).
  std::vector<int64_t> nearest(const Eigen::Ref<const Eigen::VectorXd>& query, int n,
                               int64_t exclude) const;

 private:
  std::array<float, kTerms> terms(const Eigen::Ref<const Eigen::VectorXd>& vector) const;

  std::vector<Eigen::Index> offsets_;
  // Term i of every slot's shape, slot by slot: the scan adds one term of all shapes at a
  // time, in a loop the compiler vectorises.
  std::array<std::vector<float>, kTerms> columns_;
  std::vector<int64_t> ids_;  // slot -> shape
  std::unordered_map<int64_t, size_t> slot_;
};

}  // namespace shape
