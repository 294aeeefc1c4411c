// The visual vocabulary of the bag of features (SPEC §3): k-means words over descriptors
// sampled evenly from the training shapes, the kernel-codebook scale s, and the codings.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "util/cancel.h"

namespace shape {

enum class Coding {
  kHard,         // 1 for the nearest word
  kSoft,         // kernel codebook: exp(-‖x - w‖² / 2s²) for every word (authors' default)
  kUncertainty,  // the kernel codebook divided by its sum over the words
};

struct VocabularyOptions {
  int size = 48;               // number of words (paper 32, authors' code 48)
  int restarts = 5;            // k-means restarts, lowest inertia kept
  int max_iterations = 100;    // Lloyd iterations per restart
  int max_samples = 100000;    // descriptors sampled for training (evenly per shape)
  unsigned seed = 1;           // k-means++ seed
  bool normalize_rows = true;  // L2-normalize each descriptor before training and coding
                               // (SPEC §3); false keeps the signature's magnitude
};

// One descriptor channel of a fused vocabulary: its own words over its own columns of the
// descriptor, its own kernel-codebook scale, and the weight of its histograms.
struct VocabularyChannel {
  int words = 0;      // words of this channel (options.size)
  int dimension = 0;  // descriptor columns of this channel
  double s = 0;       // its kernel-codebook scale
  double weight = 1;  // its histograms are multiplied by this (see pipeline's calibration)
};

struct Vocabulary {
  Eigen::MatrixXd words;      // size by d, in the space of row-L2-normalized descriptors
  double s = 0;               // kernel-codebook scale: 2 x median distance to the nearest word
  VocabularyOptions options;  // what made it
  std::string descriptor;     // description of the descriptor it was trained on (free text)
  int samples = 0;            // descriptors it was trained on
  double inertia = 0;         // k-means inertia of the winning run
  // Empty for one descriptor. With several (descriptor columns side by side), one entry
  // each: `words` is then block-diagonal (channel c's words over channel c's columns),
  // `s` is channel 0's, and codes come out channel after channel.
  std::vector<VocabularyChannel> channels;
  // The spectrum channel's entries (bof/spectrum_channel.h) are multiplied by this, set by
  // calibrateChannelWeights so that the channel weighs pyramid.global_weight of one
  // descriptor channel; the geodesic channel's by geodesic_weight, the same way.
  double spectrum_weight = 1;
  double geodesic_weight = 1;

  int size() const { return static_cast<int>(words.rows()); }
  int dimension() const { return static_cast<int>(words.cols()); }
};

// Each row divided by its L2 norm (rows of norm 0 stay 0). SPEC §3: before coding.
Eigen::MatrixXd normalizeRows(const Eigen::MatrixXd& X);

// Trains on the rows of each shape's descriptor matrix (all of the same width); rows are
// L2-normalized here when options.normalize_rows. `channel_dimensions` (two or more, summing
// to the width) trains one vocabulary of options.size words per column block, each
// normalized on its own. Throws Error(kInvalidArgument) for empty input or mismatched widths,
// and Error(kCancelled) once `cancel` fires (checked per shape and in k-means).
Vocabulary trainVocabulary(const std::vector<Eigen::MatrixXd>& descriptors,
                           const VocabularyOptions& options = {},
                           const std::vector<int>& channel_dimensions = {},
                           const Cancellation& cancel = {});

// "words:dimension:s:weight;..." at full precision, and back (empty for one channel).
std::string channelsToString(const std::vector<VocabularyChannel>& channels);
std::vector<VocabularyChannel> channelsFromString(const std::string& text);

// #V by size codes of a shape's raw descriptors (normalized here as the vocabulary was;
// per channel, each channel's codes in its own block of columns). A few matrix products
// (milliseconds at 50,000 vertices), so it takes no cancellation.
Eigen::MatrixXd encode(const Eigen::MatrixXd& descriptors, const Vocabulary& vocabulary,
                       Coding coding);

// "hard", "soft", "uncertainty"; throws Error(kInvalidArgument) otherwise.
Coding parseCoding(const std::string& name);
const char* codingName(Coding coding);

// A text file with every option, s and the words at full precision. save throws Error(kIo);
// load throws Error(kIo) or Error(kInvalidArgument) for a malformed file.
void saveVocabulary(const std::string& path, const Vocabulary& vocabulary);
Vocabulary loadVocabulary(const std::string& path);

}  // namespace shape
