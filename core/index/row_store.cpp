#include "index/row_store.h"

#include <algorithm>
#include <cstring>

#include "util/huge_pages.h"

namespace shape {

namespace {
// Blocks double from 64 KiB (small collections and tests stay small) up to 64 MiB; from
// 2 MiB on each is its own mapping in huge pages.
constexpr size_t kFirstBlockBytes = size_t{64} << 10;
constexpr size_t kLargestBlockBytes = size_t{64} << 20;
}  // namespace

RowStore::RowStore(Eigen::Index length)
    : length_(std::max<Eigen::Index>(length, 0)),
      stride_(static_cast<size_t>(std::max<Eigen::Index>(length, 1))) {}

RowStore::~RowStore() {
  for (const Block& b : blocks_) freeBulk(b.data, b.rows * stride_ * sizeof(double));
}

size_t RowStore::bytes() const {
  size_t total = 0;
  for (const Block& b : blocks_) total += b.rows * stride_ * sizeof(double);
  return total;
}

const double* RowStore::put(const double* values) {
  double* row;
  if (!free_.empty()) {
    row = free_.back();
    free_.pop_back();
  } else {
    if (blocks_.empty() || used_ == blocks_.back().rows) {
      const size_t row_bytes = stride_ * sizeof(double);
      const size_t last = blocks_.empty() ? kFirstBlockBytes / 2 : blocks_.back().rows * row_bytes;
      const size_t target = std::min(kLargestBlockBytes, std::max(kFirstBlockBytes, 2 * last));
      const size_t rows = std::max<size_t>(1, target / row_bytes);
      blocks_.push_back({static_cast<double*>(allocateBulk(rows * row_bytes)), rows});
      used_ = 0;
    }
    row = blocks_.back().data + used_ * stride_;
    ++used_;
    ++handed_;
  }
  if (length_ > 0) std::memcpy(row, values, static_cast<size_t>(length_) * sizeof(double));
  return row;
}

void RowStore::release(const double* row) { free_.push_back(const_cast<double*>(row)); }

}  // namespace shape
