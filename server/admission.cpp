#include "admission.h"

#include <chrono>

namespace shape {

Admission::Ticket& Admission::Ticket::operator=(Ticket&& other) noexcept {
  if (this != &other) {
    release();
    owner_ = other.owner_;
    other.owner_ = nullptr;
  }
  return *this;
}

void Admission::Ticket::release() {
  if (owner_) owner_->leave();
  owner_ = nullptr;
}

Admission::Admission(int slots, int queue)
    : slots_(slots < 1 ? 1 : slots), queue_(queue < 0 ? 0 : queue) {}

Admission::Ticket Admission::enter(const Cancellation& cancel, Outcome* outcome) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (shutting_down_) {
    *outcome = Outcome::kShuttingDown;
    return Ticket();
  }
  if (running_ < slots_ && waiting_ == 0) {
    ++running_;
    *outcome = Outcome::kAdmitted;
    return Ticket(this);
  }
  if (waiting_ >= queue_) {
    ++refused_;
    *outcome = Outcome::kQueueFull;
    return Ticket();
  }
  ++waiting_;
  // Wake at least every 50 ms to notice a caller that went away.
  while (!shutting_down_ && running_ >= slots_) {
    if (cancel.requested()) break;
    freed_.wait_for(lock, std::chrono::milliseconds(50));
  }
  --waiting_;
  if (shutting_down_) {
    *outcome = Outcome::kShuttingDown;
    freed_.notify_all();
    return Ticket();
  }
  if (running_ >= slots_ || cancel.requested()) {
    *outcome = Outcome::kCancelled;
    freed_.notify_one();  // a slot may be free for the next waiter
    return Ticket();
  }
  ++running_;
  *outcome = Outcome::kAdmitted;
  return Ticket(this);
}

void Admission::leave() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    --running_;
  }
  freed_.notify_one();
}

void Admission::shutdown() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    shutting_down_ = true;
  }
  freed_.notify_all();
}

int Admission::running() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return running_;
}

int Admission::waiting() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return waiting_;
}

int64_t Admission::refused() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return refused_;
}

}  // namespace shape
