// χ² for FLANN's float vectors (the approximate indexes' metric when the pyramid's is χ²).
#pragma once

#include <cstddef>

namespace shape {

// χ² as FLANN's ChiSquareDistance defines it (terms with a + b > 0), for float vectors. FLANN's
// own sums one term at a time and tests the bound after every term, which no compiler can
// vectorise; this one keeps kLanes partial sums and tests the bound every kBlock terms. Below
// the bound the answer is the whole sum (up to the order of additions); a sum stopped early
// returns what it has, already above the bound, as FLANN's does.
struct Chi2Distance {
  typedef bool is_kdtree_distance;
  typedef float ElementType;
  typedef float ResultType;

  template <typename Iterator1, typename Iterator2>
  ResultType operator()(Iterator1 a, Iterator2 b, size_t size, ResultType worst = -1) const {
    constexpr size_t kLanes = 16, kBlock = 64;
    float lane[kLanes] = {};
    size_t i = 0;
    while (i + kBlock <= size) {
      for (const size_t end = i + kBlock; i < end; i += kLanes)
        for (size_t j = 0; j < kLanes; ++j) lane[j] += term(a[i + j], b[i + j]);
      if (worst > 0) {
        float partial = 0;
        for (float v : lane) partial += v;
        if (partial > worst) return partial;
      }
    }
    float total = 0;
    for (; i < size; ++i) total += term(a[i], b[i]);
    for (float v : lane) total += v;
    return total;
  }

  // One coordinate's share (the kd-tree's partial distance).
  template <typename U, typename V>
  ResultType accum_dist(const U& a, const V& b, int) const {
    return term(static_cast<float>(a), static_cast<float>(b));
  }

 private:
  static float term(float a, float b) {
    const float s = a + b, d = a - b;
    return s > 0 ? d * d / s : 0.0f;
  }
};

}  // namespace shape
