// Admission control for heavy calls (ingest, query by mesh, train, evaluate, register,
// correspond, segment). At most `slots` run at once and at most `queue` more wait for a slot;
// a call beyond that is refused at once, so heavy calls can never hold every handler thread
// and cheap calls (health, Stats, Get, List, query by id) are always served. No gRPC here:
// the service maps the outcomes to status codes.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <mutex>

#include "util/cancel.h"

namespace shape {

class Admission {
 public:
  enum class Outcome {
    kAdmitted,
    kQueueFull,     // slots and queue are full: try again later
    kCancelled,     // the caller went away (or its deadline passed) while waiting
    kShuttingDown,  // the server takes no new heavy calls
  };

  // Holds a slot until destroyed.
  class Ticket {
   public:
    Ticket() = default;
    Ticket(Ticket&& other) noexcept : owner_(other.owner_) { other.owner_ = nullptr; }
    Ticket& operator=(Ticket&& other) noexcept;
    ~Ticket() { release(); }
    bool admitted() const { return owner_ != nullptr; }
    void release();

   private:
    friend class Admission;
    explicit Ticket(Admission* owner) : owner_(owner) {}
    Admission* owner_ = nullptr;
  };

  Admission(int slots, int queue);

  // Waits for a slot while `cancel` has not fired; *outcome says what happened. The ticket
  // is admitted() only for kAdmitted.
  Ticket enter(const Cancellation& cancel, Outcome* outcome);
  // Refuses every later enter() and wakes the waiting ones.
  void shutdown();

  int slots() const { return slots_; }
  int queue() const { return queue_; }
  int running() const;
  int waiting() const;
  int64_t refused() const;  // calls refused because the queue was full

 private:
  void leave();

  const int slots_, queue_;
  mutable std::mutex mutex_;
  std::condition_variable freed_;
  int running_ = 0, waiting_ = 0;
  int64_t refused_ = 0;
  bool shutting_down_ = false;
};

}  // namespace shape
