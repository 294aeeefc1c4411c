// The χ² sum Σ (a-b)²/(a+b) over the entries with a + b > 0, for the pyramid distance (double)
// and the index trees (float).
#pragma once

#include <cstddef>

namespace shape {

// One entry's share; 0 where a + b ≤ 0.
template <class T>
inline T chi2Term(T a, T b) {
  const T s = a + b, d = a - b;
  return s > 0 ? d * d / s : T(0);
}

// Summed in Lanes interleaved partial sums: one running sum would chain every addition to
// the one before (the compiler may not reorder floating-point additions); independent lanes
// become one vector register. With bound > 0 the lanes are added up every 64 entries and a
// sum above the bound is returned as it is (it can only grow): what FLANN's distances do.
template <int Lanes, class T, class A, class B>
T chi2Sum(const A& a, const B& b, size_t n, T bound = -1) {
  constexpr size_t kCheckEvery = 64 / Lanes;  // lane groups between bound tests
  T lane[Lanes] = {};
  size_t i = 0;
  for (size_t group = 1; i + Lanes <= n; i += Lanes, ++group) {
    for (int j = 0; j < Lanes; ++j)
      lane[j] += chi2Term(static_cast<T>(a[i + j]), static_cast<T>(b[i + j]));
    if (bound > 0 && group % kCheckEvery == 0) {
      T partial = 0;
      for (T v : lane) partial += v;
      if (partial > bound) return partial;
    }
  }
  T total = 0;
  for (; i < n; ++i) total += chi2Term(static_cast<T>(a[i]), static_cast<T>(b[i]));
  for (T v : lane) total += v;
  return total;
}

}  // namespace shape
