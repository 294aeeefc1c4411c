// Whole files as bytes, with an error a user can act on.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "util/error.h"

namespace shape {

// The bytes of the file at `path`. Throws Error(`code`, "cannot open the <what> '<path>'")
// when it cannot be opened and Error(kIo) when reading it fails.
std::string readFileBytes(const std::string& path, const std::string& what = "file",
                          ErrorCode code = ErrorCode::kIo);

// Replaces the file at `path` with `bytes` so that a crash at any moment leaves either the
// old file or the new one, whole: writes a temporary file beside it, fsyncs it, renames it
// over `path` and fsyncs the folder. Throws Error(kIo) naming the step that failed (the
// temporary file is then removed).
void writeFileDurably(const std::string& path, const std::string& bytes);
// The same with the file's bytes given as parts, in order (no copy of them joined).
void writeFileDurably(const std::string& path, const std::vector<std::string_view>& parts);

}  // namespace shape
