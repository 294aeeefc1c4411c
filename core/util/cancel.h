// Cooperative cancellation of long computations (eigen-solves, k-means, histograms, data-set
// evaluation, FSG). A caller that can go away (a gRPC call whose client cancelled or whose
// deadline passed, a server shutting down) hands a Cancellation to the core; the core's loops
// call check() often enough that a cancelled call stops within about a second, and throw
// Error(kCancelled) so that nothing is stored.
//
// Thread safety: check() and requested() may be called from any thread, including inside
// OpenMP regions (see util/parallel.h). The poll function given by the caller runs on one
// thread at a time, at most once per `interval`, so it may be as costly as a system call.
#pragma once

#include <chrono>
#include <functional>
#include <memory>
#include <string>

namespace shape {

class Cancellation {
 public:
  // Never fires.
  Cancellation() = default;
  // Fires once `poll` returns true (it is then not called again).
  explicit Cancellation(std::function<bool()> poll,
                        std::chrono::milliseconds interval = std::chrono::milliseconds(20));
  // Fires once `deadline` passes, or earlier when `poll` (if given) returns true.
  static Cancellation until(std::chrono::steady_clock::time_point deadline,
                            std::function<bool()> poll = {});

  // True once the caller has gone. Cheap: reads an atomic flag, polls at most per interval.
  bool requested() const;
  // Throws Error(kCancelled, "<what> was cancelled; nothing was stored") once requested().
  void check(const char* what = "the computation") const;
  // Makes every copy fire (e.g. at shutdown).
  void cancel() const;
  // Whether this can ever fire (false for a default-constructed one).
  bool active() const { return state_ != nullptr; }

 private:
  struct State;
  std::shared_ptr<State> state_;
};

}  // namespace shape
