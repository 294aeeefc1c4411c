// What a user does with the FSG descriptor (Xia & Hao §3): multi-scale registration, sparse
// correspondence and segmentation. Inputs are descriptor matrices from fsgDescriptor().
#pragma once

#include <Eigen/Core>
#include <map>
#include <string>
#include <vector>

#include "fsg/fsg_descriptor.h"
#include "mesh/prepare_mesh.h"
#include "util/cancel.h"

namespace shape {

// A prepared mesh with its eigenbasis and FSG descriptor, and the way back to the input
// file's vertex numbering.
struct FsgShape {
  PreparedMesh mesh;
  Eigenbasis basis;
  Eigen::MatrixXd descriptor;
  std::vector<int> input_of;              // prepared vertex -> an input vertex
  std::map<std::string, double> seconds;  // spectrum, descriptor

  // The prepared vertex of an input vertex; Error(kInvalidArgument) when it is out of
  // range or was removed by repair.
  int preparedVertex(int input_vertex) const;
};

// An FsgShape with its eigenbasis (k = eigenpairs, capped at #V - 1) and the map back to
// the input's vertex numbers, but no FSG descriptor (`descriptor` left empty): all a dense
// map needs. Throws what computeEigenbasis throws.
FsgShape shapeWithBasis(PreparedMesh mesh, int eigenpairs, const Cancellation& cancel = {});

// shapeWithBasis and the FSG descriptor of a prepared mesh. Throws
// Error(kCancelled) once `cancel` fires (checked inside both stages).
FsgShape fsgShape(PreparedMesh mesh, const FsgOptions& options, int eigenpairs = 100,
                  const Cancellation& cancel = {});

// #V by #scales: the Euclidean descriptor distance of every vertex to vertex v at each scale
// (one pass over the descriptor, so it takes no cancellation).
Eigen::MatrixXd registrationDistances(const Eigen::MatrixXd& descriptor, const Eigenbasis& basis,
                                      const FsgOptions& options, int v);

// `count` well-spread vertices by farthest-point sampling of the rows of `points` (3D
// positions), starting from the row farthest from their centroid (so the choice does not
// depend on vertex order or on a rigid motion).
std::vector<int> farthestPoints(const Eigen::MatrixXd& points, int count);

struct PointMatch {
  int a = 0, b = 0;     // vertices of the two shapes
  double distance = 0;  // their descriptor distance
};

// Each chosen vertex of A matched to the vertex of B with the nearest descriptor. Throws
// Error(kCancelled) once `cancel` fires (checked per point).
std::vector<PointMatch> correspond(const Eigen::MatrixXd& descriptor_a,
                                   const Eigen::MatrixXd& descriptor_b,
                                   const std::vector<int>& points_a,
                                   const Cancellation& cancel = {});

struct SegmentOptions {
  int k = 7;                       // segments (the paper's 7)
  double coordinate_weight = 1.0;  // weight of the unit-area coordinates against the descriptor
  unsigned seed = 1;               // k-means++ seed
  int restarts = 5;
};

// k-means labels (0..k-1) of [descriptor | weight · positions], positions of the unit-area mesh.
// Throws Error(kCancelled) once `cancel` fires (checked at every k-means iteration).
Eigen::VectorXi segment(const Eigen::MatrixXd& descriptor, const Eigen::MatrixXd& positions,
                        const SegmentOptions& options = {}, const Cancellation& cancel = {});

// The three uses on an FsgShape, shaped as they are reported: in the input file's vertex
// numbering. The local commands print these and the server's Register, Correspond and
// Segment calls copy them into their replies.

struct VertexDistance {
  int vertex = 0;       // an input vertex
  double distance = 0;  // its descriptor distance
};

struct ScaleRegistration {
  double scale = 0;
  std::vector<double> distances;             // per input vertex; NaN where repair removed it
  std::vector<VertexDistance> most_similar;  // the `top` nearest, nearest first
};

struct ShapeRegistration {
  Eigen::MatrixXd distances;  // prepared vertex by scale (registrationDistances)
  std::vector<ScaleRegistration> scales;
};

// The descriptor distance of every vertex to the prepared vertex `v` at each scale, with the
// `top` most similar vertices per scale (ties: the lower prepared vertex first).
ShapeRegistration shapeRegistration(const FsgShape& shape, const FsgOptions& options, int v,
                                    int top);

struct ShapeCorrespondence {
  std::vector<int> chosen;           // the farthest-point samples of A (prepared vertices)
  std::vector<PointMatch> prepared;  // their matches on B (prepared vertices)
  std::vector<PointMatch> matches;   // the same in the input files' vertex numbering
};

// `points` farthest-point samples of A, each matched to the vertex of B with the nearest
// descriptor. Throws Error(kCancelled) once `cancel` fires.
ShapeCorrespondence shapeCorrespondence(const FsgShape& a, const FsgShape& b, int points,
                                        const Cancellation& cancel = {});

struct ShapeSegmentation {
  Eigen::VectorXi labels;         // per prepared vertex, 0..k-1
  std::vector<int> input_labels;  // per input vertex; -1 where repair removed it
  std::vector<int> sizes;         // prepared vertices per segment
};

// k-means segments of the shape (segment()). Throws Error(kNumericalFailure) when the
// labels do not cover the vertices with 0..k-1, Error(kCancelled) once `cancel` fires.
ShapeSegmentation shapeSegmentation(const FsgShape& shape, const SegmentOptions& options,
                                    const Cancellation& cancel = {});

}  // namespace shape
