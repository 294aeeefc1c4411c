#include "util/cancel.h"

#include <atomic>
#include <mutex>

#include "util/error.h"

namespace shape {

struct Cancellation::State {
  std::function<bool()> poll;
  std::chrono::steady_clock::duration interval;
  bool has_deadline = false;
  std::chrono::steady_clock::time_point deadline;
  std::atomic<bool> fired{false};
  std::atomic<std::chrono::steady_clock::rep> next_poll{0};
  std::mutex poll_mutex;  // the caller's poll runs on one thread at a time
};

Cancellation::Cancellation(std::function<bool()> poll, std::chrono::milliseconds interval)
    : state_(std::make_shared<State>()) {
  state_->poll = std::move(poll);
  state_->interval = interval;
}

Cancellation Cancellation::until(std::chrono::steady_clock::time_point deadline,
                                 std::function<bool()> poll) {
  Cancellation c(std::move(poll));
  c.state_->has_deadline = true;
  c.state_->deadline = deadline;
  return c;
}

bool Cancellation::requested() const {
  if (!state_) return false;
  State& s = *state_;
  if (s.fired.load(std::memory_order_relaxed)) return true;
  const auto now = std::chrono::steady_clock::now();
  if (s.has_deadline && now >= s.deadline) {
    s.fired = true;
    return true;
  }
  if (!s.poll || now.time_since_epoch().count() < s.next_poll.load(std::memory_order_relaxed))
    return false;
  std::unique_lock<std::mutex> lock(s.poll_mutex, std::try_to_lock);
  if (!lock.owns_lock()) return s.fired.load();
  s.next_poll = (now + s.interval).time_since_epoch().count();
  if (s.poll()) s.fired = true;
  return s.fired.load();
}

void Cancellation::check(const char* what) const {
  if (requested())
    throw Error(ErrorCode::kCancelled, std::string(what) + " was cancelled; nothing was stored");
}

void Cancellation::cancel() const {
  if (state_) state_->fired = true;
}

}  // namespace shape
