// Geodesic distances on a triangle mesh by Dijkstra's algorithm on the edge graph (edge
// lengths in the mesh's own units). The edge graph over-estimates the surface distance: on a
// regular triangulation by up to ~8% in the worst directions, less on irregular ones; it never
// under-estimates it. Used to score correspondences (map_evaluation.h), where that bias makes
// an error look larger, never smaller.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "mesh/mesh.h"

namespace shape {

// The edge graph of a mesh in compressed form: the neighbours of vertex v are
// target[offset[v] .. offset[v+1]) at distances length[...].
struct EdgeGraph {
  std::vector<int> offset;  // #V + 1
  std::vector<int> target;
  std::vector<double> length;
};

EdgeGraph edgeGraph(const Mesh& mesh);

// #V distances from `source` (infinity where unreachable). Throws Error(kInvalidArgument)
// when source is out of range.
Eigen::VectorXd dijkstraDistances(const EdgeGraph& graph, int source);

// #V by #sources: column s holds the distances from sources[s] (OpenMP over sources).
Eigen::MatrixXd dijkstraDistances(const EdgeGraph& graph, const std::vector<int>& sources);

}  // namespace shape
