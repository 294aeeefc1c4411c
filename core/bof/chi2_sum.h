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

// Lanes interleaved partial sums over entries [i, end) (end - i a multiple of Lanes).
template <int Lanes, class T, class A, class B>
inline void chi2Lanes(const A& a, const B& b, size_t i, size_t end, T* lane) {
  for (; i < end; i += Lanes)
    for (int j = 0; j < Lanes; ++j)
      lane[j] += chi2Term(static_cast<T>(a[i + j]), static_cast<T>(b[i + j]));
}

// Summed in Lanes interleaved partial sums: one running sum would chain every addition to
// the one before (the compiler may not reorder floating-point additions); independent lanes
// become one vector register. With bound > 0 the lanes are added up every 64 entries and a
// sum above the bound is returned as it is (it can only grow): what FLANN's distances do.
// A sum that finishes is the same, bit for bit, with or without a bound.
template <int Lanes, class T, class A, class B>
T chi2Sum(const A& a, const B& b, size_t n, T bound = -1) {
  constexpr size_t kBlock = 64;  // entries between bound tests
  static_assert(kBlock % Lanes == 0, "a block holds whole lane groups");
  T lane[Lanes] = {};
  size_t i = 0;
  if (bound > 0)
    for (; i + kBlock <= n; i += kBlock) {
      chi2Lanes<Lanes>(a, b, i, i + kBlock, lane);
      T partial = 0;
      for (T v : lane) partial += v;
      if (partial > bound) return partial;
    }
  const size_t groups_end = i + (n - i) / Lanes * Lanes;
  chi2Lanes<Lanes>(a, b, i, groups_end, lane);
  T total = 0;
  for (i = groups_end; i < n; ++i) total += chi2Term(static_cast<T>(a[i]), static_cast<T>(b[i]));
  for (T v : lane) total += v;
  return total;
}

}  // namespace shape
