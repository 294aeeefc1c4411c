// The one error type of the numeric core.
//
// Two kinds of failure are kept apart (as in FAISS): a broken internal invariant is a bug and
// aborts through assert(); everything a user can cause or fix (a bad mesh, an unknown id, a
// query before a vocabulary exists, a solver that did not converge, a file that cannot be
// read) is thrown as shape::Error with a code and a message that says what to do.
// server/ maps the codes to gRPC status codes in one function; no Error crosses the service
// boundary.
#pragma once

#include <stdexcept>
#include <string>

namespace shape {

enum class ErrorCode {
  kInvalidArgument,     // a parameter or request is malformed (bad option value, bad flag)
  kInvalidMesh,         // the mesh cannot be used: no faces, NaN coordinates, bad indices, ...
  kNotFound,            // an id, file or name does not exist
  kNotTrained,          // an operation needs a vocabulary (or other trained state) first
  kNumericalFailure,    // a solver did not converge or produced an unusable result
  kIo,                  // reading or writing a file or database failed
  kResourceExhausted,   // a request or input is larger than the configured limit
  kFailedPrecondition,  // the state does not allow it yet (e.g. training an empty collection)
  kCancelled,           // the caller cancelled or its deadline passed; nothing was changed
  kUnavailable,         // the service is shutting down and takes no new work
  kInternal,            // anything else; a bug if it happens
};

// Stable lower-case name of a code ("invalid_mesh"), for logs and JSON output.
const char* errorCodeName(ErrorCode code);

class Error : public std::runtime_error {
 public:
  Error(ErrorCode code, const std::string& message) : std::runtime_error(message), code_(code) {}
  ErrorCode code() const { return code_; }

 private:
  ErrorCode code_;
};

}  // namespace shape
