// χ² for FLANN's float vectors (the approximate indexes' metric when the pyramid's is χ²).
#pragma once

#include <cstddef>

#include "bof/chi2_sum.h"

namespace shape {

// χ² as FLANN's ChiSquareDistance defines it (terms with a + b > 0), for float vectors. FLANN's
// own sums one term at a time and tests the bound after every term, which no compiler can
// vectorise; this one is chi2Sum (sixteen lanes, the bound tested every 64 terms). Below the
// bound the answer is the whole sum (up to the order of additions); a sum stopped early
// returns what it has, already above the bound, as FLANN's does.
struct Chi2Distance {
  typedef bool is_kdtree_distance;
  typedef float ElementType;
  typedef float ResultType;

  template <typename Iterator1, typename Iterator2>
  ResultType operator()(Iterator1 a, Iterator2 b, size_t size, ResultType worst = -1) const {
    return chi2Sum<16>(a, b, size, worst);
  }

  // One coordinate's share (the kd-tree's partial distance).
  template <typename U, typename V>
  ResultType accum_dist(const U& a, const V& b, int) const {
    return chi2Term(static_cast<float>(a), static_cast<float>(b));
  }
};

}  // namespace shape
