// What every gRPC service of shape-server does around a handler, whichever role serves it
// (the primary's ShapeRetrieval, a worker's ShapeExtraction): the token check, admission of
// heavy calls, a Cancellation per heavy call (client cancel, deadline, the server's
// --max-call-seconds, shutdown) with a watchdog that cancels overdue calls, and the one
// mapping of the core's errors to gRPC status codes, so that no exception leaves a handler.
#pragma once

#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <new>
#include <stdexcept>
#include <string>
#include <thread>

#include "admission.h"
#include "request_checks.h"
#include "util/cancel.h"
#include "util/error.h"

namespace shape {

// The one mapping from the core's error codes to gRPC status codes.
grpc::StatusCode statusCodeOf(ErrorCode code);
grpc::Status toStatus(const Error& error);

enum class AuthMode {
  kWrites,  // the token guards every call that changes the collection or makes the server
            // compute on a client's input (Ingest, IngestBatch, Delete, TrainVocabulary,
            // Query by mesh, Evaluate, Register, Correspond, Segment, Extract)
  kAll,     // the token guards every call (health checks excepted)
};
AuthMode parseAuthMode(const std::string& name);  // "writes" or "all"

struct ServiceOptions {
  std::string token;  // "" = no authentication (loopback development only)
  AuthMode auth = AuthMode::kWrites;
  RequestLimits limits;
  int heavy_slots = 2;                  // heavy calls computing at once
  int heavy_queue = 8;                  // heavy calls waiting for a slot; more: RESOURCE_EXHAUSTED
  std::chrono::seconds max_call{3600};  // a heavy call running longer is cancelled
  // With extraction workers (--workers): ingests admitted at once (they wait on workers,
  // not on this machine's cores) and shapes of one IngestBatch stream in flight at once.
  // 0 = no workers: ingests are heavy calls like the others and a batch runs one shape at
  // a time.
  int remote_ingests = 0;
  // Once no heavy call has run for this long, the heap's free pages go back to the system
  // (releaseFreeHeap): the allocator keeps up to 512 MiB of freed heap for the next shape's
  // matrices (util/allocator.h), which a server that has gone quiet should not hold. 0 = keep.
  std::chrono::milliseconds release_heap_after{2000};
};

// Runs a handler body; every exception becomes a Status (none crosses the boundary).
// A kCancelled error goes to on_cancel when given.
template <class F>
grpc::Status guarded(F&& body, const std::function<grpc::Status(const std::string&)>& on_cancel) {
  try {
    return body();
  } catch (const Error& e) {
    if (e.code() == ErrorCode::kCancelled && on_cancel) return on_cancel(e.what());
    return toStatus(e);
  } catch (const std::bad_alloc&) {
    return grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                        "the server ran out of memory for this request");
  } catch (const std::length_error&) {
    return grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                        "the request needs more memory than allowed");
  } catch (const std::exception& e) {
    std::cerr << "internal error: " << e.what() << "\n";
    return grpc::Status(grpc::StatusCode::INTERNAL, std::string("internal error: ") + e.what());
  } catch (...) {
    std::cerr << "internal error: unknown exception\n";
    return grpc::Status(grpc::StatusCode::INTERNAL, "internal error");
  }
}

class CallGuard {
 public:
  enum class Access { kRead, kWrite };

  // One heavy call: its Cancellation and its entry in the watchdog's table.
  class HeavyCall {
   public:
    HeavyCall(CallGuard& guard, grpc::ServerContext* context);
    ~HeavyCall();
    HeavyCall(const HeavyCall&) = delete;
    HeavyCall& operator=(const HeavyCall&) = delete;
    const Cancellation& cancel() const { return cancel_; }
    // Exactly now (not rate-limited like cancel()): whether the client has gone. A stream's
    // Read() also returns false when the call is cancelled; its bytes are then incomplete.
    bool gone() const;
    // The status of a call stopped early: CANCELLED, DEADLINE_EXCEEDED or UNAVAILABLE
    // (shutdown), with `detail`.
    grpc::Status cancelled(const std::string& detail) const;

   private:
    enum class Stop { kClient, kDeadline, kServerLimit, kShutdown };
    Stop why() const;
    CallGuard& guard_;
    grpc::ServerContext* context_;
    std::chrono::steady_clock::time_point deadline_;
    bool client_deadline_ = false;
    Cancellation cancel_;
  };

  explicit CallGuard(const ServiceOptions& options);
  ~CallGuard();
  CallGuard(const CallGuard&) = delete;
  CallGuard& operator=(const CallGuard&) = delete;

  // Refuses new heavy calls (UNAVAILABLE) from now on, in every admission.
  void beginShutdown();
  // Cancels every heavy call still running (after --grace).
  void cancelAll();
  const ServiceOptions& options() const { return options_; }
  Admission& admission() { return admission_; }
  const Admission& admission() const { return admission_; }
  // Ingests with extraction workers: ServiceOptions::remote_ingests slots (or the heavy
  // admission when there are no workers).
  Admission& ingestAdmission() { return remote_ ? *remote_ : admission_; }

  grpc::Status authorize(grpc::ServerContext* context, Access access) const;

  // Times the free heap was given back after heavy calls went quiet (release_heap_after).
  int64_t heapReleases() const;

  // Authorises, validates (before any work), admits through `admission` and runs a heavy
  // call's body with its HeavyCall.
  template <class V, class F>
  grpc::Status heavy(grpc::ServerContext* context, Admission& admission, V&& validate, F&& body) {
    if (grpc::Status s = authorize(context, Access::kWrite); !s.ok()) return s;
    if (grpc::Status s = guarded(
            [&] {
              validate();
              return grpc::Status::OK;
            },
            {});
        !s.ok())
      return s;
    HeavyCall call(*this, context);
    Admission::Outcome outcome;
    Admission::Ticket ticket = admission.enter(call.cancel(), &outcome);
    if (outcome != Admission::Outcome::kAdmitted) return refusal(admission, outcome, call);
    return guarded([&] { return body(call); },
                   [&](const std::string& what) { return call.cancelled(what); });
  }
  // Authorises and runs a cheap call's body.
  template <class F>
  grpc::Status cheap(grpc::ServerContext* context, Access access, F&& body) {
    if (grpc::Status s = authorize(context, access); !s.ok()) return s;
    return guarded([&] { return body(); }, {});
  }

 private:
  grpc::Status refusal(const Admission& admission, Admission::Outcome outcome,
                       const HeavyCall& call) const;
  void watchdog();

  ServiceOptions options_;
  Admission admission_;
  std::unique_ptr<Admission> remote_;
  Cancellation shutdown_;  // fired by cancelAll()
  // Heavy calls in flight and when each must end; the watchdog cancels the overdue ones
  // (also those blocked reading a stream, which no Cancellation check reaches).
  mutable std::mutex calls_mutex_;
  std::condition_variable calls_changed_;
  std::map<grpc::ServerContext*, std::chrono::steady_clock::time_point> calls_;
  // When the last heavy call ended, and whether the heap has been given back since.
  std::chrono::steady_clock::time_point quiet_since_;
  bool heap_released_ = true;
  int64_t heap_releases_ = 0;
  bool stop_watchdog_ = false;
  std::thread watchdog_;
};

}  // namespace shape
