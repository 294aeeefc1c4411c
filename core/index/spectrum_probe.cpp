#include "index/spectrum_probe.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
#include <utility>

namespace shape {

SpectrumProbe::SpectrumProbe(std::vector<Eigen::Index> offsets) : offsets_(std::move(offsets)) {
  if (offsets_.size() > static_cast<size_t>(kChannels)) offsets_.resize(kChannels);
}

std::array<float, SpectrumProbe::kTerms> SpectrumProbe::terms(
    const Eigen::Ref<const Eigen::VectorXd>& v) const {
  std::array<float, kTerms> out{};
  for (size_t c = 0; c < offsets_.size(); ++c) {
    const Eigen::Index offset = offsets_[c];
    const Eigen::Index available = std::max<Eigen::Index>(0, v.size() - offset - 1);
    const double count = v.size() > offset ? v[offset] : 0.0;
    const Eigen::Index n = std::min<Eigen::Index>(
        {kTermsPerChannel, available, count >= 0 ? static_cast<Eigen::Index>(count) : 0});
    for (Eigen::Index i = 0; i < n; ++i)
      out[c * kTermsPerChannel + i] = static_cast<float>(v[offset + 1 + i]);
  }
  return out;
}

void SpectrumProbe::put(int64_t id, const Eigen::Ref<const Eigen::VectorXd>& vector) {
  const std::array<float, kTerms> t = terms(vector);
  auto it = slot_.find(id);
  if (it != slot_.end()) {
    for (int i = 0; i < kTerms; ++i) columns_[i][it->second] = t[i];
    return;
  }
  slot_[id] = ids_.size();
  ids_.push_back(id);
  for (int i = 0; i < kTerms; ++i) columns_[i].push_back(t[i]);
}

void SpectrumProbe::erase(int64_t id) {
  auto it = slot_.find(id);
  if (it == slot_.end()) return;
  const size_t s = it->second, last = ids_.size() - 1;
  slot_.erase(it);
  if (s != last) {  // the last slot moves into the hole
    for (auto& c : columns_) c[s] = c[last];
    ids_[s] = ids_[last];
    slot_[ids_[s]] = s;
  }
  ids_.pop_back();
  for (auto& c : columns_) c.pop_back();
}

std::vector<int64_t> SpectrumProbe::nearest(const Eigen::Ref<const Eigen::VectorXd>& query, int n,
                                            int64_t exclude) const {
  std::vector<int64_t> out;
  const size_t N = ids_.size();
  if (n <= 0 || N == 0) return out;
  const std::array<float, kTerms> q = terms(query);
  thread_local std::vector<float> d;  // the scan's sums, kept for the thread's next query
  d.resize(N);
  constexpr size_t kBlock = 1024;  // slots whose sums stay in L1 while the terms are added
  for (size_t b = 0; b < N; b += kBlock) {
    const size_t e = std::min(N, b + kBlock);
    for (size_t s = b; s < e; ++s) d[s] = std::abs(columns_[0][s] - q[0]);
    for (int i = 1; i < kTerms; ++i) {
      const float* c = columns_[i].data();
      const float qi = q[i];
      for (size_t s = b; s < e; ++s) d[s] += std::abs(c[s] - qi);
    }
  }
  // The n nearest so far, the farthest of them on top.
  std::priority_queue<std::pair<float, int64_t>> best;
  float worst = std::numeric_limits<float>::infinity();  // the top's distance once full
  for (size_t s = 0; s < N; ++s) {
    if (d[s] > worst || ids_[s] == exclude) continue;
    const std::pair<float, int64_t> c{d[s], ids_[s]};
    if (static_cast<int>(best.size()) < n) {
      best.push(c);
    } else if (c < best.top()) {
      best.pop();
      best.push(c);
    } else {
      continue;
    }
    if (static_cast<int>(best.size()) == n) worst = best.top().first;
  }
  out.resize(best.size());
  for (size_t i = out.size(); i-- > 0; best.pop()) out[i] = best.top().second;
  return out;
}

}  // namespace shape
