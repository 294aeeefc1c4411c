// Whole files as bytes, with an error a user can act on.
#pragma once

#include <string>

#include "util/error.h"

namespace shape {

// The bytes of the file at `path`. Throws Error(`code`, "cannot open the <what> '<path>'")
// when it cannot be opened and Error(kIo) when reading it fails.
std::string readFileBytes(const std::string& path, const std::string& what = "file",
                          ErrorCode code = ErrorCode::kIo);

}  // namespace shape
