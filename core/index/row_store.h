// Rows of one fixed length that never move once written: an index's pyramids, one row per
// shape, in bulk blocks (util/huge_pages.h) instead of one heap block each.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <vector>

namespace shape {

class RowStore {
 public:
  explicit RowStore(Eigen::Index length);
  ~RowStore();
  RowStore(const RowStore&) = delete;
  RowStore& operator=(const RowStore&) = delete;

  Eigen::Index length() const { return length_; }
  // Copies length() values into a free row (one released earlier, else a new one) and
  // returns it; it stays at that address until released.
  const double* put(const double* values);
  // Gives back a row of put(); a later put may reuse it.
  void release(const double* row);
  // Rows handed out and not released.
  size_t rows() const { return handed_ - free_.size(); }
  // Bytes of the blocks held (rows in use, free ones and the unused end of the last block).
  size_t bytes() const;

 private:
  struct Block {
    double* data;
    size_t rows;
  };
  Eigen::Index length_;
  size_t stride_;  // doubles from one row to the next (at least 1)
  std::vector<Block> blocks_;
  size_t used_ = 0;    // rows of the last block handed out
  size_t handed_ = 0;  // rows ever handed out (in use or free)
  std::vector<double*> free_;
};

}  // namespace shape
