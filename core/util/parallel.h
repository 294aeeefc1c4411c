// Exceptions and OpenMP. An exception that leaves an OpenMP region calls std::terminate, so
// every region whose body can throw (Error, std::bad_alloc, a Cancellation) runs it through
// ParallelErrors: the first exception is captured, the remaining iterations are skipped, and
// the exception is rethrown on the calling thread after the region.
//
//   ParallelErrors errors;
//   #pragma omp parallel for
//   for (int i = 0; i < n; ++i) errors.run([&] { work(i); });
//   errors.rethrow();
#pragma once

#include <atomic>
#include <exception>
#include <mutex>

namespace shape {

class ParallelErrors {
 public:
  // Runs body() unless an earlier iteration failed; captures what it throws.
  template <class F>
  void run(F&& body) noexcept {
    if (failed_.load(std::memory_order_relaxed)) return;
    try {
      body();
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!first_) first_ = std::current_exception();
      failed_ = true;
    }
  }
  bool failed() const { return failed_.load(std::memory_order_relaxed); }
  // Rethrows the first captured exception, if any (call after the region, on one thread).
  void rethrow() {
    if (first_) {
      std::exception_ptr e = first_;
      first_ = nullptr;
      failed_ = false;
      std::rethrow_exception(e);
    }
  }

 private:
  std::atomic<bool> failed_{false};
  std::mutex mutex_;
  std::exception_ptr first_;
};

}  // namespace shape
