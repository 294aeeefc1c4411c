// Pyramids over a vocabulary of several descriptor channels (late fusion): each channel's
// codes make a pyramid of their own, multiplied by the channel's weight, and the channels sit
// side by side within every partition (so a φ_2 orientation flip moves all of them).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "bof/pyramid.h"
#include "bof/vocabulary.h"
#include "util/cancel.h"

namespace shape {

// The pyramid vector of one shape from its #V by d descriptor, φ_2 and (optionally) the
// vertex weights: codes, then one pyramid per channel, weighted and interleaved per
// partition. A one-channel vocabulary gives buildPyramid() of the codes.
Eigen::VectorXd fusedPyramid(const Eigen::MatrixXd& descriptor, const Eigen::VectorXd& phi2,
                             const Eigen::VectorXd* weights, const Vocabulary& vocabulary,
                             Coding coding, int levels);

// One shape's inputs to a pyramid.
struct PyramidInput {
  const Eigen::MatrixXd* descriptor = nullptr;
  const Eigen::VectorXd* phi2 = nullptr;
  const Eigen::VectorXd* weights = nullptr;      // nullptr = unweighted
  const Eigen::VectorXd* eigenvalues = nullptr;  // for the spectrum channel
  const Eigen::VectorXd* geodesic = nullptr;     // for the geodesic channel (magnitudes)
};

// Sets each channel's weight to (mean over channels of the mean distance) / (this channel's
// mean distance), the mean distances taken over the pairs of the first 200 shapes given, with
// every channel's pyramid alone at weight 1; with pyramid.spectrum > 0, sets the spectrum
// channel's weight so that its mean distance is pyramid.global_weight times that same mean,
// and with pyramid.geodesic > 0 the geodesic channel's the same way (a shape without
// geodesic magnitudes has none of its terms). Does nothing for one channel and no global
// channel. Throws Error(kInvalidArgument) for a shape whose φ_2 does not fit its descriptor
// or that lacks eigenvalues the spectrum channel needs, Error(kCancelled) once `cancel` fires.
void calibrateChannelWeights(Vocabulary& vocabulary, const std::vector<PyramidInput>& shapes,
                             Coding coding, const PyramidOptions& pyramid,
                             const Cancellation& cancel = {});

}  // namespace shape
