// Dense and sparse maps between two prepared shapes, in the input files' vertex numbering:
// what `shape-client correspond` prints and the server's Correspond call returns.
#pragma once

#include <vector>

#include "correspondence/dense_map.h"
#include "fsg/fsg_apps.h"
#include "mesh/prepare_mesh.h"
#include "util/cancel.h"

namespace shape {

struct ShapeDenseMap {
  DenseMap prepared;     // on the prepared meshes
  std::vector<int> map;  // input vertex of A -> input vertex of B; -1 where repair removed it
};

ShapeDenseMap shapeDenseMap(const FsgShape& a, const FsgShape& b,
                            const DenseMapOptions& options = {}, const Cancellation& cancel = {});

// The sparse correspondence read off the dense map: the `points` farthest-point samples of A
// (as shapeCorrespondence chooses them), each with its image under the map and, as
// `distance`, the FSG descriptor distance of the two when both shapes carry a descriptor
// (else 0). So sparse and dense output agree point for point.
ShapeCorrespondence sparseFromDense(const FsgShape& a, const FsgShape& b, const DenseMap& map,
                                    int points);

}  // namespace shape
