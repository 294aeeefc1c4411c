// The FLANN-backed indexes (internal to core/index; the rest of the code sees index.h).
#pragma once

#include "index/index.h"

namespace shape {

std::unique_ptr<PyramidIndex> buildFlannIndex(
    IndexKind kind, const std::vector<std::pair<int64_t, Eigen::VectorXd>>& pyramids, int words,
    const PyramidOptions& pyramid, const IndexOptions& options);

std::unique_ptr<PyramidIndex> loadFlannIndex(
    IndexKind kind, const std::string& path, const std::string& tag,
    const std::vector<std::pair<int64_t, Eigen::VectorXd>>& pyramids, int words,
    const PyramidOptions& pyramid, const IndexOptions& options, std::string* reason);

}  // namespace shape
