#include "util/error.h"

namespace shape {

const char* errorCodeName(ErrorCode code) {
  switch (code) {
    case ErrorCode::kInvalidArgument:
      return "invalid_argument";
    case ErrorCode::kInvalidMesh:
      return "invalid_mesh";
    case ErrorCode::kNotFound:
      return "not_found";
    case ErrorCode::kNotTrained:
      return "not_trained";
    case ErrorCode::kNumericalFailure:
      return "numerical_failure";
    case ErrorCode::kIo:
      return "io";
    case ErrorCode::kResourceExhausted:
      return "resource_exhausted";
    case ErrorCode::kFailedPrecondition:
      return "failed_precondition";
    case ErrorCode::kCancelled:
      return "cancelled";
    case ErrorCode::kUnavailable:
      return "unavailable";
    case ErrorCode::kInternal:
      return "internal";
  }
  return "internal";
}

}  // namespace shape
