#include "retrieval/training.h"

#include <algorithm>

#include "bof/fused_pyramid.h"

namespace shape {

TrainingShape trainingShape(const ShapeFeatures& f, std::string content_hash) {
  TrainingShape t;
  t.descriptor = &f.descriptor;
  t.phi2 = &f.phi2;
  t.mass = &f.mass;
  t.eigenvalues = &f.eigenvalues;
  t.geodesic = &f.geodesic;
  t.content_hash = std::move(content_hash);
  return t;
}

Vocabulary trainInHashOrder(const std::vector<TrainingShape>& shapes,
                            const RetrievalOptions& options, const Cancellation& cancel) {
  std::vector<size_t> order(shapes.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return shapes[a].content_hash < shapes[b].content_hash;
  });
  std::vector<Eigen::MatrixXd> sorted;
  sorted.reserve(order.size());
  for (size_t i : order) sorted.push_back(*shapes[i].descriptor);
  Vocabulary v = trainVocabulary(sorted, options.vocabulary, channelDimensions(options), cancel);
  std::vector<PyramidInput> inputs;
  inputs.reserve(order.size());
  for (size_t i : order)
    inputs.push_back({shapes[i].descriptor, shapes[i].phi2,
                      options.area_weighted ? shapes[i].mass : nullptr, shapes[i].eigenvalues,
                      shapes[i].geodesic});
  calibrateChannelWeights(v, inputs, options.coding, options.pyramid, cancel);
  return v;
}

}  // namespace shape
