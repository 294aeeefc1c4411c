#include "call_guard.h"

#include "util/allocator.h"

namespace shape {

using grpc::Status;
using grpc::StatusCode;

StatusCode statusCodeOf(ErrorCode code) {
  switch (code) {
    case ErrorCode::kInvalidArgument:
    case ErrorCode::kInvalidMesh:
    case ErrorCode::kNumericalFailure:
      return StatusCode::INVALID_ARGUMENT;
    case ErrorCode::kNotFound:
      return StatusCode::NOT_FOUND;
    case ErrorCode::kNotTrained:
    case ErrorCode::kFailedPrecondition:
      return StatusCode::FAILED_PRECONDITION;
    case ErrorCode::kResourceExhausted:
      return StatusCode::RESOURCE_EXHAUSTED;
    case ErrorCode::kCancelled:
      return StatusCode::CANCELLED;
    case ErrorCode::kUnavailable:
    case ErrorCode::kIo:
      return StatusCode::UNAVAILABLE;
    case ErrorCode::kInternal:
      return StatusCode::INTERNAL;
  }
  return StatusCode::INTERNAL;
}

Status toStatus(const Error& error) {
  std::string message = error.what();
  if (error.code() == ErrorCode::kNumericalFailure) message = "numerical failure: " + message;
  if (error.code() == ErrorCode::kIo) message = "storage error: " + message;
  return Status(statusCodeOf(error.code()), message);
}

AuthMode parseAuthMode(const std::string& name) {
  if (name == "writes") return AuthMode::kWrites;
  if (name == "all") return AuthMode::kAll;
  throw Error(ErrorCode::kInvalidArgument, "unknown --auth '" + name + "' (use writes or all)");
}

CallGuard::HeavyCall::HeavyCall(CallGuard& guard, grpc::ServerContext* context)
    : guard_(guard), context_(context) {
  const auto now_sys = std::chrono::system_clock::now();
  const auto now = std::chrono::steady_clock::now();
  deadline_ = now + guard.options_.max_call;
  const auto client = context->deadline();
  if (client < now_sys + guard.options_.max_call) {
    deadline_ =
        now + std::chrono::duration_cast<std::chrono::steady_clock::duration>(client - now_sys);
    client_deadline_ = true;
  }
  Cancellation shutdown = guard.shutdown_;
  cancel_ = Cancellation::until(
      deadline_, [context, shutdown] { return context->IsCancelled() || shutdown.requested(); });
  std::lock_guard<std::mutex> lock(guard.calls_mutex_);
  // The watchdog enforces only the server's own limit: a client's deadline is gRPC's to
  // enforce (it cancels the call, which wakes a blocked Read(), and tells the client
  // DEADLINE_EXCEEDED), while a TryCancel() from here would reach the client as CANCELLED.
  guard.calls_[context] = now + guard.options_.max_call;
  guard.calls_changed_.notify_all();
}

CallGuard::HeavyCall::~HeavyCall() {
  std::lock_guard<std::mutex> lock(guard_.calls_mutex_);
  guard_.calls_.erase(context_);
  if (guard_.calls_.empty()) {
    guard_.quiet_since_ = std::chrono::steady_clock::now();
    guard_.heap_released_ = false;
  }
}

bool CallGuard::HeavyCall::gone() const {
  return context_->IsCancelled() || std::chrono::steady_clock::now() >= deadline_ ||
         guard_.shutdown_.requested();
}

CallGuard::HeavyCall::Stop CallGuard::HeavyCall::why() const {
  if (guard_.shutdown_.requested()) return Stop::kShutdown;
  if (std::chrono::steady_clock::now() >= deadline_)
    return client_deadline_ ? Stop::kDeadline : Stop::kServerLimit;
  // gRPC cancels a call itself when the client's deadline passes, and its clock may run a
  // little ahead of deadline_ (converted from the system clock when the call began): a call
  // cancelled at (or within 10 ms of) the client's own deadline ran out of time; it was not
  // abandoned.
  if (client_deadline_ &&
      std::chrono::system_clock::now() + std::chrono::milliseconds(10) >= context_->deadline())
    return Stop::kDeadline;
  return Stop::kClient;
}

Status CallGuard::HeavyCall::cancelled(const std::string& detail) const {
  switch (why()) {
    case Stop::kShutdown:
      return Status(StatusCode::UNAVAILABLE,
                    "the server is shutting down; the call was stopped (" + detail + ")");
    case Stop::kDeadline:
      return Status(StatusCode::DEADLINE_EXCEEDED, detail);
    case Stop::kServerLimit:
      return Status(StatusCode::DEADLINE_EXCEEDED,
                    "the call ran longer than the server's limit of " +
                        std::to_string(guard_.options_.max_call.count()) +
                        " s (--max-call-seconds): " + detail);
    default:
      return Status(StatusCode::CANCELLED, detail);
  }
}

CallGuard::CallGuard(const ServiceOptions& options)
    : options_(options),
      admission_(options_.heavy_slots, options_.heavy_queue),
      shutdown_([] { return false; }) {
  if (options_.remote_ingests > 0)
    remote_ = std::make_unique<Admission>(options_.remote_ingests, 4 * options_.remote_ingests);
  watchdog_ = std::thread([this] { watchdog(); });
}

CallGuard::~CallGuard() {
  {
    std::lock_guard<std::mutex> lock(calls_mutex_);
    stop_watchdog_ = true;
  }
  calls_changed_.notify_all();
  watchdog_.join();
}

void CallGuard::beginShutdown() {
  admission_.shutdown();
  if (remote_) remote_->shutdown();
}

void CallGuard::cancelAll() {
  shutdown_.cancel();
  std::lock_guard<std::mutex> lock(calls_mutex_);
  for (auto& [context, deadline] : calls_) context->TryCancel();
}

void CallGuard::watchdog() {
  const auto quiet = options_.release_heap_after;
  std::unique_lock<std::mutex> lock(calls_mutex_);
  while (!stop_watchdog_) {
    const auto now = std::chrono::steady_clock::now();
    for (auto& [context, deadline] : calls_)
      if (deadline <= now) context->TryCancel();  // also wakes a handler blocked in Read()
    if (quiet.count() > 0 && !heap_released_ && calls_.empty() && now - quiet_since_ >= quiet) {
      heap_released_ = true;
      ++heap_releases_;
      lock.unlock();  // heavy calls may begin meanwhile; the pages they need come back
      releaseFreeHeap();
      lock.lock();
      continue;
    }
    calls_changed_.wait_for(lock, std::chrono::milliseconds(200));
  }
}

int64_t CallGuard::heapReleases() const {
  std::lock_guard<std::mutex> lock(calls_mutex_);
  return heap_releases_;
}

Status CallGuard::authorize(grpc::ServerContext* context, Access access) const {
  if (options_.token.empty()) return Status::OK;
  if (access == Access::kRead && options_.auth != AuthMode::kAll) return Status::OK;
  const auto& md = context->client_metadata();
  auto it = md.find("authorization");
  if (it == md.end())
    return Status(StatusCode::UNAUTHENTICATED,
                  access == Access::kRead
                      ? "this server needs its token for every call (metadata "
                        "'authorization: Bearer <token>'; shape-client --token)"
                      : "this call changes the collection or sends work to the server and "
                        "needs the server's token (metadata 'authorization: Bearer <token>'; "
                        "shape-client --token)");
  const std::string given(it->second.data(), it->second.size());
  const std::string want = "Bearer " + options_.token;
  unsigned diff = given.size() != want.size();
  for (size_t i = 0; i < std::min(given.size(), want.size()); ++i) diff |= given[i] ^ want[i];
  if (diff) return Status(StatusCode::UNAUTHENTICATED, "wrong token");
  return Status::OK;
}

Status CallGuard::refusal(const Admission& admission, Admission::Outcome outcome,
                          const HeavyCall& call) const {
  switch (outcome) {
    case Admission::Outcome::kQueueFull:
      return Status(
          StatusCode::RESOURCE_EXHAUSTED,
          "the server is busy: " + std::to_string(admission.slots()) +
              " heavy calls are running and " + std::to_string(admission.queue()) +
              " are waiting (" +
              (&admission == remote_.get() ? "--worker-calls" : "--heavy-calls, --heavy-queue") +
              "); retry later");
    case Admission::Outcome::kShuttingDown:
      return Status(StatusCode::UNAVAILABLE, "the server is shutting down and takes no new work");
    case Admission::Outcome::kCancelled:
      return call.cancelled("the call ended while it waited for a slot");
    case Admission::Outcome::kAdmitted:
      break;
  }
  return Status::OK;
}

}  // namespace shape
