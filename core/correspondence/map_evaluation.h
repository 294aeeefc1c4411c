// Scores of a vertex map against ground truth (Kim, Lipman & Funkhouser 2011): the error of a
// source vertex mapped to j whose true image is j* is the geodesic distance d_B(j, j*) divided
// by √area(B) (on the unit-area meshes used here, d_B itself). Geodesics are Dijkstra's on the
// edge graph (mesh/geodesic_distance.h).
#pragma once

#include <Eigen/Core>
#include <utility>
#include <vector>

namespace shape {

// The thresholds of the error curve: 0, 0.005, ..., 0.25 (51 values).
std::vector<double> errorCurveThresholds();

struct MapScore {
  double within_005 = 0, within_010 = 0, within_025 = 0;  // share of errors <= threshold
  double mean = 0;                                        // mean error
  std::vector<double> curve;                              // share <= each of errorCurveThresholds()
};

MapScore scoreErrors(const std::vector<double>& errors);

// Whether a map flips left and right: over mirror landmark pairs (l, r) (landmark vertices of
// the source, whose true images on the target are the same numbers), the pair counts as
// flipped when the image of l lies nearer the true place of r than of l, and the image of r
// nearer that of l than of r. `distance(x, y)` is the geodesic distance on the target between
// target vertex x and the true image of source vertex y. Returns the share of flipped pairs
// (0 when there are none); a map is a symmetric flip when more than half are.
template <class Distance>
double flippedShare(const std::vector<std::pair<int, int>>& mirror_pairs,
                    const std::vector<int>& image_of_landmark_l,
                    const std::vector<int>& image_of_landmark_r, Distance distance) {
  if (mirror_pairs.empty()) return 0;
  int flipped = 0;
  for (size_t p = 0; p < mirror_pairs.size(); ++p) {
    const auto [l, r] = mirror_pairs[p];
    const int il = image_of_landmark_l[p], ir = image_of_landmark_r[p];
    if (distance(il, r) < distance(il, l) && distance(ir, l) < distance(ir, r)) ++flipped;
  }
  return static_cast<double>(flipped) / static_cast<double>(mirror_pairs.size());
}

// Agreement between two labelings of the same vertices (labels 0..k-1, -1 ignored), each
// vertex weighted by `weights`: the weighted share of vertices whose labels agree under the
// best one-to-one matching of label values (exact for up to 16 labels per side, greedy
// beyond). Segment labels are arbitrary numbers, so the matching is part of the measure.
double labelAgreement(const std::vector<int>& labels_a, const std::vector<int>& labels_b,
                      const Eigen::VectorXd& weights);

}  // namespace shape
