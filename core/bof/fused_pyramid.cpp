#include "bof/fused_pyramid.h"

#include <algorithm>

#include "bof/spectrum_channel.h"
#include "util/error.h"
#include "util/parallel.h"

namespace shape {
namespace {

// Each channel's own pyramid (unweighted) from a fused vocabulary's codes.
std::vector<Eigen::VectorXd> channelPyramids(const Eigen::MatrixXd& codes,
                                             const Eigen::VectorXd& phi2,
                                             const Eigen::VectorXd* weights,
                                             const Vocabulary& vocabulary, int levels) {
  std::vector<Eigen::VectorXd> out;
  int r0 = 0;
  for (const VocabularyChannel& ch : vocabulary.channels) {
    out.push_back(buildPyramid(codes.middleCols(r0, ch.words), phi2, levels, weights));
    r0 += ch.words;
  }
  return out;
}

}  // namespace

Eigen::VectorXd fusedPyramid(const Eigen::MatrixXd& descriptor, const Eigen::VectorXd& phi2,
                             const Eigen::VectorXd* weights, const Vocabulary& vocabulary,
                             Coding coding, int levels) {
  const Eigen::MatrixXd codes = encode(descriptor, vocabulary, coding);
  if (vocabulary.channels.size() < 2) return buildPyramid(codes, phi2, levels, weights);
  const int words = vocabulary.size(), partitions = (1 << (levels + 1)) - 1;
  const std::vector<Eigen::VectorXd> parts =
      channelPyramids(codes, phi2, weights, vocabulary, levels);
  Eigen::VectorXd out(static_cast<Eigen::Index>(words) * partitions);
  int r0 = 0;
  for (size_t c = 0; c < parts.size(); ++c) {
    const VocabularyChannel& ch = vocabulary.channels[c];
    for (int q = 0; q < partitions; ++q)
      out.segment(static_cast<Eigen::Index>(q) * words + r0, ch.words) =
          ch.weight * parts[c].segment(static_cast<Eigen::Index>(q) * ch.words, ch.words);
    r0 += ch.words;
  }
  return out;
}

void calibrateChannelWeights(Vocabulary& v, const std::vector<PyramidInput>& shapes, Coding coding,
                             const PyramidOptions& pyramid, const Cancellation& cancel) {
  const bool fused = v.channels.size() >= 2, spectrum = pyramid.spectrum > 0,
             geodesic = pyramid.geodesic > 0;
  if (!fused && !spectrum && !geodesic) return;
  constexpr size_t kCalibrationShapes = 200;
  const size_t S = std::min(shapes.size(), kCalibrationShapes);
  const int C = fused ? static_cast<int>(v.channels.size()) : 1;
  std::vector<std::vector<Eigen::VectorXd>> pyr(C, std::vector<Eigen::VectorXd>(S));
  std::vector<Eigen::VectorXd> spec(spectrum ? S : 0), geo(geodesic ? S : 0);
  ParallelErrors errors;  // a malformed shape (φ_2 of the wrong size), an allocation, a cancel
#pragma omp parallel for schedule(dynamic, 4)
  for (int i = 0; i < static_cast<int>(S); ++i) {
    errors.run([&] {
      cancel.check("training the vocabulary");
      const PyramidInput& t = shapes[i];
      const Eigen::MatrixXd codes = encode(*t.descriptor, v, coding);
      if (fused) {
        std::vector<Eigen::VectorXd> parts =
            channelPyramids(codes, *t.phi2, t.weights, v, pyramid.levels);
        for (int c = 0; c < C; ++c) pyr[c][i] = std::move(parts[c]);
      } else {
        pyr[0][i] = buildPyramid(codes, *t.phi2, pyramid.levels, t.weights);
      }
      if (spectrum) {
        if (!t.eigenvalues)
          throw Error(ErrorCode::kInvalidArgument, "the spectrum channel needs eigenvalues");
        spec[i] = spectrumEntries(*t.eigenvalues, pyramid.spectrum, 1.0);
      }
      if (geodesic)
        geo[i] =
            geodesicEntries(t.geodesic ? *t.geodesic : Eigen::VectorXd(), pyramid.geodesic, 1.0);
    });
  }
  errors.rethrow();
  const double pairs = S > 1 ? static_cast<double>(S) * (S - 1) / 2 : 0.0;
  PyramidOptions alone = pyramid;  // the partitions only
  alone.spectrum = 0;
  alone.geodesic = 0;
  std::vector<double> mean(C, 0.0);
  for (int c = 0; c < C; ++c) {
    const Eigen::MatrixXd D =
        distanceMatrix(pyr[c], fused ? v.channels[c].words : v.size(), alone, cancel);
    mean[c] = pairs > 0 ? D.sum() / (2 * pairs) : 0.0;
  }
  double overall = 0;
  for (double m : mean) overall += m / C;
  if (fused)
    for (int c = 0; c < C; ++c)
      v.channels[c].weight = mean[c] > 0 && overall > 0 ? overall / mean[c] : 1.0;
  // A global channel's weight: its mean distance becomes global_weight × `overall`.
  auto calibrated = [&](const std::vector<Eigen::VectorXd>& entries) {
    double sum = 0;
    for (size_t i = 0; i < S; ++i)
      for (size_t j = i + 1; j < S; ++j) sum += spectrumDistance(entries[i], entries[j]);
    const double m = pairs > 0 ? sum / pairs : 0.0;
    return m > 0 && overall > 0 ? pyramid.global_weight * overall / m : 1.0;
  };
  if (spectrum) v.spectrum_weight = calibrated(spec);
  if (geodesic) v.geodesic_weight = calibrated(geo);
}

}  // namespace shape
