// Bag of features, ISPM, the SHREC measures, data sets and the whole evaluation.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <sstream>

#include "bof/fused_pyramid.h"
#include "bof/kmeans.h"
#include "bof/pyramid.h"
#include "bof/spectrum_channel.h"
#include "bof/vocabulary.h"
#include "mesh/prepare_mesh.h"
#include "mesh/primitives.h"
#include "mesh/read_mesh.h"
#include "mesh/write_mesh.h"
#include "retrieval/dataset.h"
#include "retrieval/diffusion.h"
#include "retrieval/evaluate_dataset.h"
#include "retrieval/features.h"
#include "retrieval/measures.h"
#include "retrieval/options.h"
#include "retrieval/query_expansion.h"
#include "retrieval/training.h"
#include "test_util.h"
#include "util/cancel.h"
#include "util/error.h"

namespace shape {
namespace {

using test::fired;
using test::thrownCode;

TEST(Measures, PerfectRankingScoresOne) {
  const Scores s = scoreRanking({true, true, true, false, false, false}, 3);
  EXPECT_DOUBLE_EQ(s.nn, 1);
  EXPECT_DOUBLE_EQ(s.ft, 1);
  EXPECT_DOUBLE_EQ(s.st, 1);
  EXPECT_DOUBLE_EQ(s.dcg, 1);
  EXPECT_DOUBLE_EQ(s.e, 2.0 * 3 / (3 + 32));
  for (double p : precisionAtRecall({true, true, true, false}, 3)) EXPECT_DOUBLE_EQ(p, 1);
  // With 20 shapes per class the E-measure's maximum is 2·19/(19+32) = 0.745.
  std::vector<bool> rel(599, false);
  for (int i = 0; i < 19; ++i) rel[i] = true;
  EXPECT_NEAR(scoreRanking(rel, 19).e, 0.745, 5e-4);
}

TEST(Measures, KnownPermutation) {
  // Relevant at ranks 2, 4, 5 of 6, c = 3:
  // NN = 0; FT = 1/3 (one hit in the top 3); ST = 3/3;
  // DCG = (1/log2 2 + 1/log2 4 + 1/log2 5) / (1 + 1/log2 2 + 1/log2 3)
  //     = (1 + 0.5 + 0.4306766) / (2 + 0.6309298) = 1.9306766 / 2.6309298 = 0.7338381.
  // Precision at recall 1/3 (one hit) = 1/2, at 2/3 = 2/4, at 1 = 3/5.
  const std::vector<bool> rel = {false, true, false, true, true, false};
  const Scores s = scoreRanking(rel, 3);
  EXPECT_DOUBLE_EQ(s.nn, 0);
  EXPECT_NEAR(s.ft, 1.0 / 3, 1e-12);
  EXPECT_NEAR(s.st, 1.0, 1e-12);
  EXPECT_NEAR(s.dcg, 0.7338381, 1e-6);
  const auto pr = precisionAtRecall(rel, 3);
  EXPECT_NEAR(pr[0], 0.5, 1e-12);   // recall 0.05 needs 1 hit
  EXPECT_NEAR(pr[12], 0.5, 1e-12);  // recall 0.65 needs 2 hits: rank 4
  EXPECT_NEAR(pr[19], 0.6, 1e-12);  // recall 1.0: rank 5
}

TEST(Measures, RankingExcludesQueryAndBreaksTiesByIndex) {
  Eigen::MatrixXd D(4, 4);
  D << 0, 1, 1, 0.5, 1, 0, 2, 2, 1, 2, 0, 2, 0.5, 2, 2, 0;
  EXPECT_EQ(rankQuery(D, 0), (std::vector<int>{3, 1, 2}));
  // Two classes {0,3} and {1,2}: query 0 finds 3 first; query 1 ranks 0 (d=1) before 2 (d=2).
  const RetrievalReport r = evaluateRetrieval(D, {0, 1, 1, 0}, {"a", "b"});
  EXPECT_DOUBLE_EQ(r.per_query[0].nn, 1);
  EXPECT_DOUBLE_EQ(r.per_query[1].nn, 0);
  EXPECT_DOUBLE_EQ(r.per_class.at("a").nn, 1);
  EXPECT_DOUBLE_EQ(r.per_class.at("b").nn, 0);
  EXPECT_DOUBLE_EQ(r.overall.nn, 0.5);
}

Eigen::MatrixXd randomCodes(int n, int K, unsigned seed) {
  std::srand(seed);
  return (Eigen::MatrixXd::Random(n, K).array() + 1.0).matrix();
}

TEST(Pyramid, FlippingPhi2LeavesEveryDistanceUnchanged) {
  const int n = 251, K = 7, L = 4;  // n odd: partitions split vertices fractionally
  const Eigen::MatrixXd ca = randomCodes(n, K, 1), cb = randomCodes(n, K, 2);
  const Eigen::VectorXd pa = Eigen::VectorXd::Random(n), pb = Eigen::VectorXd::Random(n);
  const Eigen::VectorXd A = buildPyramid(ca, pa, L), B = buildPyramid(cb, pb, L),
                        Bf = buildPyramid(cb, -pb, L);
  EXPECT_GT((B - Bf).norm(), 1e-3);  // the flip does change the vector itself
  for (HistogramDistance m :
       {HistogramDistance::kL1, HistogramDistance::kL2, HistogramDistance::kChi2}) {
    PyramidOptions o;
    o.levels = L;
    o.distance = m;
    const auto d1 = levelDistances(A, B, K, o), d2 = levelDistances(A, Bf, K, o);
    for (int l = 0; l <= L; ++l) EXPECT_NEAR(d1[l], d2[l], 1e-12) << "level " << l;
    for (Combine c : {Combine::kSingle, Combine::kSum, Combine::kSpm}) {
      o.combine = c;
      EXPECT_NEAR(pyramidDistance(A, B, K, o), pyramidDistance(A, Bf, K, o), 1e-12);
    }
  }
}

TEST(Pyramid, Chi2IsTheSumOverEntriesWithMassAndNeedsEqualLengths) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0, 1);
  for (int n : {0, 1, 7, 8, 9, 64, 257, 768}) {
    Eigen::VectorXd a(n), b(n);
    for (int i = 0; i < n; ++i) {
      a[i] = i % 4 == 0 ? 0 : u(rng);  // every fourth entry empty on both sides
      b[i] = i % 4 == 0 ? 0 : u(rng);
    }
    if (n > 2) b[1] = 0;  // mass on one side only
    double expected = 0;
    for (int i = 0; i < n; ++i)
      if (a[i] + b[i] > 0) expected += (a[i] - b[i]) * (a[i] - b[i]) / (a[i] + b[i]);
    EXPECT_NEAR(vectorDistance(a, b, HistogramDistance::kChi2), expected, 1e-12 * (1 + expected))
        << n;
    EXPECT_EQ(vectorDistance(a, a, HistogramDistance::kChi2), 0.0) << n;
  }
  try {
    vectorDistance(Eigen::VectorXd::Ones(5), Eigen::VectorXd::Ones(6), HistogramDistance::kChi2);
    FAIL() << "vectors of different lengths were compared";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
  }
}

// The global channels' blocks after the partitions, spectrum first, each a count and its terms.
TEST(Pyramid, GlobalBlocksFollowThePartitionsInTheVectorsOrder) {
  PyramidOptions p;
  p.levels = 1;  // 3 partitions of 8 words: 24 entries
  p.spectrum = 5;
  p.geodesic = 3;
  auto blocks = globalBlocks(8, p);
  ASSERT_EQ(blocks.size(), 2u);
  EXPECT_EQ(blocks[0].start, 24);
  EXPECT_EQ(blocks[0].terms, 5);
  EXPECT_EQ(blocks[1].start, 30);
  EXPECT_EQ(blocks[1].terms, 3);
  EXPECT_EQ(blocks[1].start + 1 + blocks[1].terms, vectorLength(8, p));
  p.spectrum = 0;
  blocks = globalBlocks(8, p);
  ASSERT_EQ(blocks.size(), 1u);
  EXPECT_EQ(blocks[0].start, 24);
  EXPECT_EQ(blocks[0].terms, 3);
  p.geodesic = 0;
  EXPECT_TRUE(globalBlocks(8, p).empty());
}

TEST(Pyramid, HistogramsSumAsSpecified) {
  const int n = 100, K = 5;
  const Eigen::MatrixXd c = randomCodes(n, K, 3);
  const Eigen::VectorXd phi = Eigen::VectorXd::LinSpaced(n, -1, 1);
  const Eigen::VectorXd h0 = buildPyramid(c, phi, 0);
  EXPECT_NEAR(h0.sum(), 1.0, 1e-12);  // levels = 0: the L1-normalized bag of features
  const int L = 3;
  const Eigen::VectorXd h = buildPyramid(c, phi, L);
  EXPECT_EQ(h.size(), pyramidLength(K, L));
  EXPECT_NEAR(h.norm(), 1.0, 1e-12);  // levels >= 1: L2-normalized as a whole
  const int parts = (1 << (L + 1)) - 1;
  const double first = h.segment(0, K).sum();
  for (int p = 1; p < parts; ++p) EXPECT_NEAR(h.segment(p * K, K).sum(), first, 1e-12);
  // Level 1's two halves are the codes of the lower and upper 50 vertices by φ_2.
  const Eigen::VectorXd lower = c.topRows(50).colwise().sum().transpose();
  EXPECT_LT((h.segment(K, K) / first - lower / lower.sum()).norm(), 1e-12);
}

TEST(KMeans, DeterministicForASeedAndFindsSeparatedClusters) {
  Eigen::MatrixXd X(300, 2);
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0, 0.05);
  const double cx[3] = {0, 5, 0}, cy[3] = {0, 0, 5};
  for (int i = 0; i < 300; ++i) X.row(i) << cx[i % 3] + noise(rng), cy[i % 3] + noise(rng);
  KMeansOptions o;
  o.k = 3;
  const KMeansResult a = kmeans(X, o), b = kmeans(X, o);
  EXPECT_EQ(a.centers, b.centers);
  EXPECT_EQ(a.labels, b.labels);
  for (int i = 3; i < 300; ++i) EXPECT_EQ(a.labels[i], a.labels[i % 3]);
  EXPECT_LT(a.inertia, 300 * 4 * 0.05 * 0.05);
  o.k = 301;
  EXPECT_THROW(kmeans(X, o), Error);
}

TEST(Vocabulary, SavesAndLoadsEveryOptionAndRejectsCorruptFiles) {
  std::vector<Eigen::MatrixXd> desc = {randomCodes(200, 4, 7), randomCodes(150, 4, 8)};
  VocabularyOptions o;
  o.size = 6;
  o.seed = 11;
  Vocabulary v = trainVocabulary(desc, o);
  EXPECT_GT(v.s, 0);
  EXPECT_EQ(v.samples, 350);
  v.spectrum_weight = 0.0123456789012345;
  test::TempDir dir("vocab");
  saveVocabulary(dir.file("v.txt"), v);
  const Vocabulary w = loadVocabulary(dir.file("v.txt"));
  EXPECT_EQ(w.spectrum_weight, v.spectrum_weight);
  EXPECT_EQ(w.options.size, 6);
  EXPECT_EQ(w.options.seed, 11u);
  EXPECT_DOUBLE_EQ(w.s, v.s);
  EXPECT_EQ(w.words, v.words);
  const Eigen::MatrixXd hard = encode(desc[0], w, Coding::kHard);
  EXPECT_TRUE((hard.rowwise().sum().array() == 1).all());
  const Eigen::MatrixXd unc = encode(desc[0], w, Coding::kUncertainty);
  EXPECT_LT((unc.rowwise().sum().array() - 1).abs().maxCoeff(), 1e-12);
  test::writeText(dir.file("bad.txt"), "shape-vocabulary 1\nsize 6\ns 0.5\nwords 6 4\n1 2 3\n");
  EXPECT_THROW(loadVocabulary(dir.file("bad.txt")), Error);
  test::writeText(dir.file("bad2.txt"), "not a vocabulary\n");
  EXPECT_THROW(loadVocabulary(dir.file("bad2.txt")), Error);
}

TEST(Vocabulary, FusedChannelsAreTrainedAndCodedOnTheirOwnColumns) {
  // Channel 0 (3 columns) and channel 1 (2 columns) with different scales.
  std::vector<Eigen::MatrixXd> desc;
  for (unsigned s = 0; s < 3; ++s) {
    Eigen::MatrixXd D(120, 5);
    D.leftCols(3) = randomCodes(120, 3, 20 + s);
    D.rightCols(2) = 50 * randomCodes(120, 2, 30 + s);
    desc.push_back(D);
  }
  VocabularyOptions o;
  o.size = 4;
  const Vocabulary v = trainVocabulary(desc, o, {3, 2});
  ASSERT_EQ(v.channels.size(), 2u);
  EXPECT_EQ(v.size(), 8);
  EXPECT_EQ(v.dimension(), 5);
  EXPECT_EQ(v.words.block(0, 3, 4, 2).norm(), 0);  // block diagonal
  EXPECT_EQ(v.words.block(4, 0, 4, 3).norm(), 0);
  // Each channel is the vocabulary its columns alone would give, codes included.
  std::vector<Eigen::MatrixXd> right;
  for (const auto& D : desc) right.push_back(D.rightCols(2));
  const Vocabulary alone = trainVocabulary(right, o);
  EXPECT_EQ(v.words.block(4, 3, 4, 2), alone.words);
  EXPECT_DOUBLE_EQ(v.channels[1].s, alone.s);
  const Eigen::MatrixXd codes = encode(desc[0], v, Coding::kSoft);
  EXPECT_LT((codes.rightCols(4) - encode(desc[0].rightCols(2), alone, Coding::kSoft)).norm(),
            1e-12);
  EXPECT_THROW(trainVocabulary(desc, o, {3, 3}), Error);  // channels wider than the descriptor
  // Channels survive the file and their text form; malformed text is refused.
  Vocabulary w = v;
  w.channels[1].weight = 0.3125;
  test::TempDir dir("fused");
  saveVocabulary(dir.file("v.txt"), w);
  const Vocabulary back = loadVocabulary(dir.file("v.txt"));
  ASSERT_EQ(back.channels.size(), 2u);
  EXPECT_EQ(back.channels[1].weight, 0.3125);
  EXPECT_EQ(back.channels[1].s, w.channels[1].s);
  EXPECT_EQ(channelsFromString(channelsToString(w.channels))[0].dimension, 3);
  EXPECT_TRUE(channelsFromString("").empty());
  EXPECT_THROW(channelsFromString("4:3:0.5"), Error);
  EXPECT_THROW(channelsFromString("4:3:0.5:-1"), Error);
}

TEST(Pyramid, FusedChannelsAddTheirWeightedDistancesAndFlipTogether) {
  const int n = 131, K0 = 5, K1 = 3, L = 2;
  const Eigen::VectorXd pa = Eigen::VectorXd::Random(n), pb = Eigen::VectorXd::Random(n);
  Vocabulary v;  // codes are taken as given: a vocabulary whose descriptors are its codes
  v.words = Eigen::MatrixXd::Identity(K0 + K1, K0 + K1);
  v.options.normalize_rows = false;
  v.channels = {{K0, K0, 1.0, 0.7}, {K1, K1, 1.0, 1.9}};
  const Eigen::MatrixXd da = randomCodes(n, K0 + K1, 41), db = randomCodes(n, K0 + K1, 42);
  PyramidOptions o;
  o.levels = L;
  o.distance = HistogramDistance::kChi2;
  o.combine = Combine::kSum;
  const Eigen::VectorXd A = fusedPyramid(da, pa, nullptr, v, Coding::kHard, L),
                        B = fusedPyramid(db, pb, nullptr, v, Coding::kHard, L),
                        Bf = fusedPyramid(db, -pb, nullptr, v, Coding::kHard, L);
  EXPECT_EQ(A.size(), pyramidLength(K0 + K1, L));
  EXPECT_NEAR(pyramidDistance(A, B, K0 + K1, o), pyramidDistance(A, Bf, K0 + K1, o), 1e-12);
  // Level 0 (no flip): χ² of the fused vector = Σ_c weight_c χ²_c of each channel's own.
  const Eigen::MatrixXd ca = encode(da, v, Coding::kHard), cb = encode(db, v, Coding::kHard);
  double expected = 0;
  int c0 = 0;
  for (const VocabularyChannel& ch : v.channels) {
    const Eigen::VectorXd a = buildPyramid(ca.middleCols(c0, ch.words), pa, 0),
                          b = buildPyramid(cb.middleCols(c0, ch.words), pb, 0);
    expected += ch.weight * vectorDistance(a, b, HistogramDistance::kChi2);
    c0 += ch.words;
  }
  o.levels = 0;
  const Eigen::VectorXd A0 = fusedPyramid(da, pa, nullptr, v, Coding::kHard, 0),
                        B0 = fusedPyramid(db, pb, nullptr, v, Coding::kHard, 0);
  EXPECT_NEAR(pyramidDistance(A0, B0, K0 + K1, o), expected, 1e-12);
}

TEST(SpectrumChannel, EntriesAreWeightedLogEigenvaluesOverTheirIndex) {
  const double e = std::exp(1.0);
  Eigen::VectorXd lambda(4);
  lambda << 0.0, e, e * e, std::pow(e, 6);
  // terms 5 but three non-constant eigenvalues: n = 3, then zeros.
  const Eigen::VectorXd s = spectrumEntries(lambda, 5, 2.0);
  ASSERT_EQ(s.size(), spectrumLength(5));
  EXPECT_EQ(s[0], 3);
  EXPECT_NEAR(s[1], 2.0 * 1 / 1, 1e-12);
  EXPECT_NEAR(s[2], 2.0 * 2 / 2, 1e-12);
  EXPECT_NEAR(s[3], 2.0 * 6 / 3, 1e-12);
  EXPECT_EQ(s[4], 0);
  EXPECT_EQ(s[5], 0);
  // Fewer terms than eigenvalues: the lowest ones.
  const Eigen::VectorXd t = spectrumEntries(lambda, 2, 1.0);
  ASSERT_EQ(t.size(), 3);
  EXPECT_EQ(t[0], 2);
  // A surface in two pieces has two zeros; both are left out, and the terms are those of
  // the nonzero eigenvalues as on one piece.
  Eigen::VectorXd pieces(5);
  pieces << -1e-13, 1e-13, e, e * e, std::pow(e, 6);
  const Eigen::VectorXd p = spectrumEntries(pieces, 5, 2.0);
  EXPECT_TRUE(p.allFinite());
  EXPECT_EQ((p - s).cwiseAbs().maxCoeff(), 0);
  EXPECT_EQ(spectrumLength(0), 0);
}

TEST(SpectrumChannel, DistanceComparesTheTermsBothShapesHave) {
  Eigen::VectorXd a(4), b(4), c(4);
  a << 3, 1.0, 2.0, 5.0;
  b << 2, 1.5, 1.0, 0.0;  // a shape with two terms: a's third is not compared
  c << 3, 1.0, 2.0, 4.0;
  EXPECT_NEAR(spectrumDistance(a, b), 0.5 + 1.0, 1e-12);
  EXPECT_NEAR(spectrumDistance(b, a), 0.5 + 1.0, 1e-12);
  EXPECT_NEAR(spectrumDistance(a, c), 1.0, 1e-12);
  EXPECT_EQ(spectrumDistance(a, a), 0);
  // Scaling every eigenvalue by c shifts term i by log(c)/i.
  Eigen::VectorXd lambda = Eigen::VectorXd::LinSpaced(11, 0.0, 20.0);
  const Eigen::VectorXd s = spectrumEntries(lambda, 10, 1.0),
                        t = spectrumEntries(3.0 * lambda, 10, 1.0);
  double expected = 0;
  for (int i = 1; i <= 10; ++i) expected += std::log(3.0) / i;
  EXPECT_NEAR(spectrumDistance(s, t), expected, 1e-12);
}

TEST(SpectrumChannel, PyramidDistanceAddsItAndTheFlipLeavesItAlone) {
  const int n = 97, K = 6, L = 1, terms = 4;
  const Eigen::MatrixXd ca = randomCodes(n, K, 61), cb = randomCodes(n, K, 62);
  const Eigen::VectorXd pa = Eigen::VectorXd::Random(n), pb = Eigen::VectorXd::Random(n);
  Eigen::VectorXd la(6), lb(6);
  la << 0, 2, 3, 5, 8, 9;
  lb << 0, 2.5, 3, 4, 9, 9;
  auto vec = [&](const Eigen::MatrixXd& codes, const Eigen::VectorXd& phi2,
                 const Eigen::VectorXd& lambda) {
    const Eigen::VectorXd p = buildPyramid(codes, phi2, L), s = spectrumEntries(lambda, terms, 0.5);
    Eigen::VectorXd out(p.size() + s.size());
    out << p, s;
    return out;
  };
  PyramidOptions o;
  o.levels = L;
  o.distance = HistogramDistance::kChi2;
  o.combine = Combine::kSum;
  o.spectrum = terms;
  const Eigen::VectorXd A = vec(ca, pa, la), B = vec(cb, pb, lb), Bf = vec(cb, -pb, lb);
  ASSERT_EQ(A.size(), vectorLength(K, o));
  double histograms = 0;
  for (double b : levelDistances(A, B, K, o)) histograms += b;
  const double spectrum = spectrumPartDistance(A, B, K, o);
  EXPECT_NEAR(spectrum,
              spectrumDistance(spectrumEntries(la, terms, 0.5), spectrumEntries(lb, terms, 0.5)),
              1e-12);
  EXPECT_GT(spectrum, 0);
  EXPECT_NEAR(pyramidDistance(A, B, K, o), histograms + spectrum, 1e-12);
  EXPECT_NEAR(pyramidDistance(A, Bf, K, o), pyramidDistance(A, B, K, o), 1e-12);
  // The layout includes the channel: a pyramid without it does not fit.
  const Eigen::VectorXd plain = buildPyramid(ca, pa, L);
  EXPECT_EQ(thrownCode([&] { pyramidDistance(plain, plain, K, o); }), "invalid_argument");
}

TEST(SpectrumChannel, CalibrationGivesEachGlobalChannelItsShareOfOneDescriptorChannel) {
  RetrievalOptions o;
  o.vocabulary.size = 4;
  o.vocabulary.restarts = 1;
  ASSERT_GT(o.pyramid.spectrum, 0);  // on by default
  ASSERT_GT(o.pyramid.geodesic, 0);
  ASSERT_EQ(o.pyramid.global_weight, 0.7);
  // One level of partitions: no φ_2 flips, whose minimum over both channels at once is not
  // the sum of each channel's own.
  o.pyramid.levels = 0;
  setDescriptorChannels(o, "sgws+sihks");
  const std::vector<int> dims = channelDimensions(o);
  ASSERT_EQ(dims.size(), 2u);
  const int S = 7;
  std::vector<ShapeFeatures> f(S);
  std::vector<TrainingShape> shapes(S);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> jitter(0.8, 1.25);
  for (int i = 0; i < S; ++i) {
    f[i].descriptor = randomCodes(70, dims[0] + dims[1], 90 + i);
    f[i].phi2 = Eigen::VectorXd::LinSpaced(70, -1, 1);
    f[i].eigenvalues = Eigen::VectorXd::LinSpaced(40, 0.0, 100.0);
    for (int j = 1; j < 40; ++j) f[i].eigenvalues[j] *= jitter(rng);
    f[i].geodesic = Eigen::VectorXd::LinSpaced(90, 1.0, 0.01);
    for (int j = 0; j < 90; ++j) f[i].geodesic[j] *= jitter(rng);
    shapes[i] = trainingShape(f[i], "h" + std::to_string(i));
  }
  // Over the shapes' pairs, the global part's mean distance against the histograms' (two
  // descriptor channels, equalised by the calibration): each global channel 0.7 of one.
  auto globalShare = [&](const RetrievalOptions& options, Vocabulary* out) {
    const Vocabulary v = trainInHashOrder(shapes, options);
    EXPECT_EQ(v.channels.size(), 2u);
    double global = 0, total = 0;
    std::vector<Eigen::VectorXd> x(S);
    for (int i = 0; i < S; ++i)
      x[i] = shapePyramid(f[i], v, options.coding, options.pyramid, false);
    for (int i = 0; i < S; ++i)
      for (int j = i + 1; j < S; ++j) {
        global += spectrumPartDistance(x[i], x[j], v.size(), options.pyramid);
        total += pyramidDistance(x[i], x[j], v.size(), options.pyramid);
      }
    *out = v;
    return global / ((total - global) / 2);  // in units of one descriptor channel
  };
  Vocabulary v;
  EXPECT_NEAR(globalShare(o, &v), 2 * 0.7, 1e-9);
  EXPECT_GT(v.spectrum_weight, 0);
  EXPECT_GT(v.geodesic_weight, 0);
  EXPECT_NE(v.geodesic_weight, v.spectrum_weight);
  RetrievalOptions spectrum_alone = o;
  spectrum_alone.pyramid.geodesic = 0;
  spectrum_alone.pyramid.global_weight = 1;
  EXPECT_NEAR(globalShare(spectrum_alone, &v), 1.0, 1e-9);
  RetrievalOptions geodesic_alone = o;
  geodesic_alone.pyramid.spectrum = 0;
  EXPECT_NEAR(globalShare(geodesic_alone, &v), 0.7, 1e-9);
  // Shapes without geodesic magnitudes have none of the channel's terms: 0 between them.
  RetrievalOptions only_geodesic = geodesic_alone;
  for (ShapeFeatures& g : f) g.geodesic.resize(0);
  EXPECT_NEAR(globalShare(only_geodesic, &v), 0.0, 1e-12);
  EXPECT_EQ(v.geodesic_weight, 1);
  // Without eigenvalues the channel cannot be calibrated.
  for (TrainingShape& t : shapes) t.eigenvalues = nullptr;
  std::string message;
  EXPECT_EQ(thrownCode([&] { trainInHashOrder(shapes, o); }, &message), "invalid_argument");
  EXPECT_NE(message.find("eigenvalues"), std::string::npos) << message;
}

TEST(SpectrumChannel, PosesOfOneShapeAreNearerThanOtherShapes) {
  // Bent capsules (tests/test_util.h's articulated set): bending is nearly isometric, so
  // the spectrum barely moves; other proportions move it a lot.
  RetrievalOptions o;
  o.eigen.k = 40;
  o.pyramid.spectrum = 30;
  auto entries = [&](double radius, double length, double bend, int a, int b) {
    PreparedMesh p =
        prepareMesh(bendMesh(capsule(radius, length, a, b), length / 2, bend, 0.6), o.prepare);
    return spectrumEntries(computeShapeSpectrum(p.mesh, o).values, o.pyramid.spectrum, 1.0);
  };
  const Eigen::VectorXd straight = entries(0.45, 1.2, 0.0, 20, 48),
                        bent = entries(0.45, 1.2, 1.0, 24, 40),
                        thin = entries(0.2, 3.0, 0.0, 20, 48);
  EXPECT_LT(spectrumDistance(straight, bent), 0.5 * spectrumDistance(straight, thin));
  EXPECT_LT(spectrumDistance(straight, bent), 0.5 * spectrumDistance(bent, thin));
}

// A sphere of this radius at the origin: debris to put beside a shape (test::disjointUnion).
Mesh speck(double radius) {
  return test::rigidScaled(icosphere(1), Eigen::Matrix3d::Identity(), radius,
                           Eigen::RowVector3d::Zero());
}

TEST(SpectrumChannel, DebrisBesideAShapeLeavesItsTermsAsTheyWere) {
  // A speck (a sphere 0.03 across) beside a capsule: the union's spectrum is the capsule's,
  // with a second zero and the speck's own eigenvalues far above the 30 terms compared.
  RetrievalOptions o;
  o.eigen.k = 40;
  o.pyramid.spectrum = 30;
  auto entries = [&](const Mesh& m) {
    PreparedMesh p = prepareMesh(m, o.prepare);
    return spectrumEntries(computeShapeSpectrum(p.mesh, o).values, o.pyramid.spectrum, 1.0);
  };
  const Mesh body = capsule(0.45, 1.2, 20, 48);
  const Eigen::VectorXd alone = entries(body),
                        with_speck = entries(test::disjointUnion({body, speck(0.015)})),
                        thin = entries(capsule(0.2, 3.0, 20, 48));
  EXPECT_EQ(with_speck[0], alone[0]);
  EXPECT_LT(spectrumDistance(alone, with_speck), 0.05 * spectrumDistance(alone, thin));
}

// The eigenpairs a mesh resolves: wavelength 2π/√λ of at least s mean edges. Spheres of
// 162, 642 and 2,562 vertices: the cut falls exactly where a full solve crosses the bound,
// the count follows Weyl's law (π A / (s h)²) and grows with the vertices up to the cap.
TEST(EigenpairRule, KeepsWhatTheMeshResolvesAndGrowsWithResolutionAsWeylSays) {
  RetrievalOptions o;
  o.k_fraction = 0;
  o.edges_per_wavelength = 4.5;
  RetrievalOptions all = o;
  all.edges_per_wavelength = 0;
  std::vector<int> kept;
  for (int subdivisions : {2, 3, 4}) {
    const PreparedMesh p = prepareMesh(icosphere(subdivisions), o.prepare);
    const Eigenbasis basis = computeShapeSpectrum(p.mesh, o);
    const Eigenbasis full = computeShapeSpectrum(p.mesh, all);
    ASSERT_EQ(full.size(), std::min(o.eigen.k, p.mesh.numVertices() - 1));
    const int k = basis.size();
    kept.push_back(k);
    ASSERT_EQ(basis.vectors.cols(), k);
    const double h = meanEdgeLength(p.mesh);
    const double bound = std::pow(2 * M_PI / (o.edges_per_wavelength * h), 2);
    // Every kept eigenvalue is a full solve's, below the bound; the next one is above.
    for (int l = 0; l < k; ++l) {
      EXPECT_NEAR(basis.values[l], full.values[l], 1e-7 * (1 + full.values[l]));
      EXPECT_LE(basis.values[l], bound);
    }
    if (k < full.size()) {
      EXPECT_GT(full.values[k], bound) << subdivisions;
    }
    const double weyl = surfaceArea(p.mesh) * bound / (4 * M_PI);
    if (k < o.eigen.k) {
      EXPECT_GT(k, 0.6 * weyl) << subdivisions;
      EXPECT_LT(k, 1.5 * weyl) << subdivisions;
    }
  }
  EXPECT_GT(kept[1], 2.5 * kept[0]);  // four times the vertices
  EXPECT_EQ(kept[2], o.eigen.k);      // 2,562 vertices resolve more than the cap
}

// The wavelength rule is off by default and absent from the description then, so the
// descriptions stored before the rule existed still match; the rule, when on, is part of it.
// So is the geodesic channel's mesh size, on by default.
TEST(EigenpairRule, DescriptionsCarryTheRuleOnlyWhenItIsOn) {
  RetrievalOptions o;
  EXPECT_EQ(describeFeatureOptions(o),
            "faces=0 k=150 k_fraction=0.12 geodesic_faces=1000 mass=barycentric descriptor=sgws "
            "R=3 scales=paper dedup=0");
  RetrievalOptions before = o;
  before.geodesic_faces = 0;
  EXPECT_EQ(describeFeatureOptions(before),
            "faces=0 k=150 k_fraction=0.12 mass=barycentric descriptor=sgws R=3 "
            "scales=paper dedup=0");
  const PreparedMesh p = prepareMesh(icosphere(3), o.prepare);  // 642 vertices
  EXPECT_EQ(computeShapeSpectrum(p.mesh, o).size(), 77);        // 12 % of them
  o.edges_per_wavelength = 5;
  EXPECT_NE(describeFeatureOptions(o).find(" edges_per_wavelength=5 "), std::string::npos);
}

// A database's feature description reads back into the options that made it, whatever they
// are, so a server opened on it computes new shapes' features the same way.
TEST(FeatureOptions, ADescriptionReadsBackIntoTheOptionsThatMadeIt) {
  std::vector<RetrievalOptions> cases(5);
  setDescriptorChannels(cases[1], "sgws+sihks");
  cases[1].k_fraction = 0.2;
  cases[2].edges_per_wavelength = 5;
  cases[2].prepare.target_faces = 2000;
  cases[2].eigen.k = 100;
  setDescriptorChannels(cases[3], "hks+wks");
  cases[3].eigen.mass = MassType::kMixedVoronoi;
  cases[4].descriptor.sgws.resolution = 2;
  cases[4].descriptor.sgws.scales = SgwsScales::kAuthors;
  cases[4].descriptor.sgws.drop_duplicates = true;
  cases[3].geodesic_faces = 0;  // a database made before the geodesic channel
  cases[4].geodesic_faces = 500;
  for (const RetrievalOptions& o : cases) {
    const std::string d = describeFeatureOptions(o);
    const RetrievalOptions r = withFeatureOptions(RetrievalOptions{}, d);
    EXPECT_EQ(describeFeatureOptions(r), d);
    EXPECT_EQ(descriptorChannelsName(r), descriptorChannelsName(o)) << d;
    EXPECT_EQ(r.k_fraction, o.k_fraction) << d;
    EXPECT_EQ(r.edges_per_wavelength, o.edges_per_wavelength) << d;
    EXPECT_EQ(r.prepare.target_faces, o.prepare.target_faces) << d;
    EXPECT_EQ(r.eigen.k, o.eigen.k) << d;
    EXPECT_EQ(r.eigen.mass, o.eigen.mass) << d;
    EXPECT_EQ(r.descriptor.sgws.resolution, o.descriptor.sgws.resolution) << d;
    EXPECT_EQ(r.descriptor.sgws.scales, o.descriptor.sgws.scales) << d;
    EXPECT_EQ(r.descriptor.sgws.drop_duplicates, o.descriptor.sgws.drop_duplicates) << d;
    EXPECT_EQ(r.geodesic_faces, o.geodesic_faces) << d;
  }
  // A rule that is off in the description is off in the result, whatever the base says.
  RetrievalOptions base;
  base.edges_per_wavelength = 5;
  EXPECT_EQ(
      withFeatureOptions(base, describeFeatureOptions(RetrievalOptions{})).edges_per_wavelength, 0);
  const std::string good = describeFeatureOptions(RetrievalOptions{});
  for (
      const std::string& bad : std::vector<std::string>{
          "faces=0 k=150", good + " colour=red", "faces=x" + good.substr(7),
          "faces=0 k=1e9 k_fraction=0.12 mass=barycentric descriptor=sgws R=3 scales=paper dedup=0",
          "faces=0 k=150 k_fraction=0.12 mass=barycentric descriptor=sgwz R=3 scales=paper dedup=0",
          "faces=0 k=150 k_fraction=0.12 mass=barycentric descriptor=fsg",
          "faces=0 k=150 k_fraction=0.12 geodesic_faces=2 mass=barycentric descriptor=sgws R=3 "
          "scales=paper dedup=0",
          std::string("nonsense")})
    EXPECT_EQ(thrownCode([&] { withFeatureOptions(RetrievalOptions{}, bad); }), "invalid_argument")
        << bad;
}

TEST(Retrieval, QueryExpansionAveragesTheNearestNeighboursRows) {
  // Four shapes; 0's nearest is 1, 1's is 0, 2's is 3, 3's is 2 (D(2,3) = 1 < D(2,1) = 4).
  Eigen::MatrixXd D(4, 4);
  D << 0, 1, 5, 6, 1, 0, 4, 7, 5, 4, 0, 1, 6, 7, 1, 0;
  EXPECT_EQ(expandQueries(D, 0), D);
  const Eigen::MatrixXd E = expandQueries(D, 1);
  // Row 0: (D(0,·) + D(1,·)) / 2 = (0.5, 0.5, 4.5, 6.5), diagonal 0.
  EXPECT_DOUBLE_EQ(E(0, 1), 0.5);
  EXPECT_DOUBLE_EQ(E(0, 2), 4.5);
  EXPECT_DOUBLE_EQ(E(0, 3), 6.5);
  EXPECT_DOUBLE_EQ(E(0, 0), 0);
  // Row 2: (D(2,·) + D(3,·)) / 2 = (5.5, 5.5, 0.5, 0.5).
  EXPECT_DOUBLE_EQ(E(2, 0), 5.5);
  EXPECT_DOUBLE_EQ(E(2, 1), 5.5);
  EXPECT_DOUBLE_EQ(E(2, 3), 0.5);
  // m = 2 for query 0: its two nearest are 1 and 2: (0+1+5, 1+0+4, 5+4+0, 6+7+1) / 3.
  const Eigen::MatrixXd F = expandQueries(D, 2);
  EXPECT_DOUBLE_EQ(F(0, 1), 5.0 / 3);
  EXPECT_DOUBLE_EQ(F(0, 3), 14.0 / 3);
}

// Two chains of points in the plane: the query (0,0) starts chain A along the x axis, chain B
// rises from (0, 2.6). By raw distance B's first point (2.6) comes before A's third (3);
// diffusion along 2-nearest-neighbour edges ranks all of A before any of B.
TEST(Retrieval, DiffusionFollowsTheQuerysChain) {
  const std::vector<Eigen::Vector2d> pts = {{0, 0}, {1, 0},   {2, 0},     {3, 0},
                                            {4, 0}, {0, 2.6}, {0.6, 3.4}, {1.2, 4.2}};
  const int n = static_cast<int>(pts.size());
  Eigen::MatrixXd D(n, n);
  for (int a = 0; a < n; ++a)
    for (int b = 0; b < n; ++b) D(a, b) = (pts[a] - pts[b]).norm();
  std::vector<double> d;
  for (int x = 1; x < n; ++x) d.push_back(D(0, x));
  const auto between = [&](int a, int b) { return D(a + 1, b + 1); };
  DiffusionOptions o{2, 0.5, 200};
  EXPECT_EQ(diffuseScores(d, DiffusionOptions{0, 0.5, 200}, between), d);
  const std::vector<double> s = diffuseScores(d, o, between);
  ASSERT_EQ(s.size(), d.size());
  EXPECT_GT(d[3 - 1], d[5 - 1]);  // raw: B's first point before A's third
  for (int a : {1, 2, 3, 4})
    for (int b : {5, 6, 7}) EXPECT_LT(s[a - 1], s[b - 1]) << a << " vs " << b;
  for (int a = 1; a < 4; ++a) EXPECT_LT(s[a - 1], s[a]);  // A in chain order
  // A pool of the 3 nearest (A1, A2, B1): the other four follow in distance order.
  o.pool = 3;
  const std::vector<double> t = diffuseScores(d, o, between);
  const double pool_worst = std::max({t[0], t[1], t[4]});
  for (int x : {3, 4, 6, 7}) EXPECT_GT(t[x - 1], pool_worst);
  EXPECT_LT(t[3 - 1], t[6 - 1]);
  EXPECT_LT(t[6 - 1], t[4 - 1]);
  // An exact match (distance 0) stays first at 0 whatever the graph says; the best of the
  // others shows the smallest positive distance.
  std::vector<double> d0 = d;
  d0[6] = 0;
  const std::vector<double> s0 = diffuseScores(d0, DiffusionOptions{2, 0.5, 200}, between);
  EXPECT_EQ(s0[6], 0);
  for (int x = 0; x < 6; ++x) EXPECT_GT(s0[x], 0);
  EXPECT_DOUBLE_EQ(*std::min_element(s.begin(), s.end()), 1.0);  // d(q, A1) = 1
  // The matrix path gives row 0 the same scores, the diagonal 0.
  o.pool = 200;
  const Eigen::MatrixXd R = diffuseQueries(D, D, o);
  EXPECT_EQ(R(0, 0), 0);
  for (int x = 1; x < n; ++x) EXPECT_DOUBLE_EQ(R(0, x), s[x - 1]);
  EXPECT_EQ(diffuseQueries(D, D, DiffusionOptions{0, 0.5, 200}), D);
  EXPECT_EQ(thrownCode([&] { diffuseQueries(D, D, o, fired()); }), "cancelled");
}

// A bounded `between` (one that gives up on pairs past its bound, as the service's χ² does)
// yields the very scores of the plain one, and it is asked to finish few of the pairs.
TEST(Retrieval, DiffusionWithABoundedDistanceGivesTheSameScores) {
  std::mt19937 rng(7);
  std::normal_distribution<double> g;
  const int n = 120, dim = 6;
  std::vector<Eigen::VectorXd> pts(n + 1);
  for (int p = 0; p <= n; ++p) {  // four clusters along the first axis
    pts[p] = Eigen::VectorXd(dim);
    for (int i = 0; i < dim; ++i) pts[p][i] = g(rng) + (i == 0 ? 3.0 * (p % 4) : 0);
  }
  std::vector<double> d;
  for (int x = 1; x <= n; ++x) d.push_back((pts[0] - pts[x]).norm());
  const auto between = [&](int a, int b) { return (pts[a + 1] - pts[b + 1]).norm(); };
  int finished = 0, asked = 0;
  const auto bounded = [&](int a, int b, double bound) {
    ++asked;
    const double v = between(a, b);
    if (v > bound) return std::numeric_limits<double>::infinity();
    ++finished;
    return v;
  };
  for (int k : {1, 5, 10}) {
    const DiffusionOptions o{k, 0.5, 100};
    finished = asked = 0;
    const std::vector<double> plain = diffuseScores(d, o, between);
    const std::vector<double> cut = diffuseScores(d, o, bounded);
    ASSERT_EQ(plain.size(), cut.size());
    for (int x = 0; x < n; ++x) EXPECT_EQ(plain[x], cut[x]) << "k " << k << ", candidate " << x;
    EXPECT_EQ(asked, 100 * 99 / 2);
    const int unhinted = finished;
    // Hinted with each candidate's 2k nearest among all n (as the service's stored lists):
    // the same scores again, every pair still asked once, and fewer finished.
    std::vector<std::pair<int, int>> first;
    for (int a = 0; a < n; ++a) {
      std::vector<int> others;
      for (int b = 0; b < n; ++b)
        if (b != a) others.push_back(b);
      std::partial_sort(others.begin(), others.begin() + 2 * k, others.end(),
                        [&](int x, int y) { return between(a, x) < between(a, y); });
      for (int r = 0; r < 2 * k; ++r) first.emplace_back(a, others[r]);
    }
    first.emplace_back(-1, 3);  // ignored: not a candidate
    finished = asked = 0;
    const std::vector<double> hinted = diffuseScores(d, o, bounded, first);
    for (int x = 0; x < n; ++x) EXPECT_EQ(plain[x], hinted[x]) << "k " << k << ", candidate " << x;
    EXPECT_EQ(asked, 100 * 99 / 2);
    EXPECT_LT(finished, unhinted) << "k " << k;
    EXPECT_LT(finished, asked / 3) << "k " << k;
  }
}

// histogramDistance with a bound: exactly the unbounded value (bit for bit) when that is at
// most the bound, a value above the bound otherwise; other metrics and spm ignore it.
TEST(Pyramid, ABoundedHistogramDistanceIsExactUpToItsBound) {
  const int n = 301, K = 256;  // χ² checks its bound every 64 entries
  for (int L : {0, 1, 2}) {
    for (int seed = 0; seed < 6; ++seed) {
      const Eigen::MatrixXd ca = randomCodes(n, K, 10 + seed), cb = randomCodes(n, K, 20 + seed);
      const Eigen::VectorXd pa = Eigen::VectorXd::Random(n), pb = Eigen::VectorXd::Random(n);
      const Eigen::VectorXd A = buildPyramid(ca, pa, L), B = buildPyramid(cb, pb, L);
      for (Combine c : {Combine::kSingle, Combine::kSum, Combine::kSpm}) {
        for (HistogramDistance m : {HistogramDistance::kChi2, HistogramDistance::kL1}) {
          PyramidOptions o;
          o.levels = L;
          o.combine = c;
          o.distance = m;
          const double exact = histogramDistance(A, B, K, o);
          ASSERT_EQ(exact, pyramidParts(A, B, K, o).histograms);
          ASSERT_GT(exact, 0);
          bool stopped_early = false;
          for (double f : {0.0, 0.1, 0.5, 0.9, 0.999999, 1.0, 1.5}) {
            const double bound = f * exact, v = histogramDistance(A, B, K, o, bound);
            if (exact <= bound) {
              EXPECT_EQ(v, exact) << L << " " << f;
            } else {
              EXPECT_GT(v, bound) << L << " " << f;
              EXPECT_LE(v, exact) << L << " " << f;  // a partial sum, never more
            }
            stopped_early |= v < exact;
            if (m != HistogramDistance::kChi2 || c == Combine::kSpm) {
              EXPECT_EQ(v, exact);
            }
          }
          if (m == HistogramDistance::kChi2 && c != Combine::kSpm) {
            EXPECT_TRUE(stopped_early) << "levels " << L;
          }
        }
      }
    }
  }
}

TEST(Retrieval, DescriptorChannelsParse) {
  RetrievalOptions o;
  EXPECT_EQ(descriptorChannelsName(o), "sgws");  // the default: SGWS alone
  EXPECT_EQ(o.vocabulary.size, 256);
  setDescriptorChannels(o, "wks");
  EXPECT_EQ(o.descriptor.type, DescriptorType::kWks);
  EXPECT_TRUE(o.fused.empty());
  setDescriptorChannels(o, "hks+sgws+wks");
  EXPECT_EQ(descriptorChannelsName(o), "hks+sgws+wks");
  o.descriptor.sgws.resolution = 2;
  EXPECT_EQ(channelDimensions(o), (std::vector<int>{100, 5, 100}));
  EXPECT_THROW(setDescriptorChannels(o, "sgws+sgws"), Error);
  EXPECT_THROW(setDescriptorChannels(o, "sgws+fsg"), Error);
  EXPECT_THROW(setDescriptorChannels(o, "sgws+"), Error);
}

TEST(Evaluation, SyntheticArticulatedSetIsRetrievedPerfectly) {
  test::TempDir dir("articulated");
  std::string labels, cla;
  test::writeArticulatedSet(dir, &labels, &cla);
  test::writeText(dir.file("labels.tsv"), labels);
  const Dataset ds = readDataset(dir.path().string());
  ASSERT_EQ(ds.items.size(), 12u);
  RetrievalOptions o;
  o.vocabulary.size = 16;
  const EvaluationResult r = evaluateDataset(ds, o, SpectrumCache(""));
  EXPECT_DOUBLE_EQ(r.report.overall.nn, 1.0);
  EXPECT_GT(r.report.overall.dcg, 0.9);
}

TEST(Evaluation, ShapesWithDebrisAreStillRetrievedPerfectly) {
  // One pose of each class gets a speck beside it (a sphere 0.04 across): a mesh in two
  // pieces, whose spectrum has a second zero.
  test::TempDir dir("debris");
  std::string labels, cla;
  test::writeArticulatedSet(dir, &labels, &cla);
  test::writeText(dir.file("labels.tsv"), labels);
  for (const char* name : {"T0.off", "T5.off", "T10.off"})
    writeMesh(dir.file(name), test::disjointUnion({readMesh(dir.file(name)), speck(0.02)}));
  const Dataset ds = readDataset(dir.path().string());
  RetrievalOptions o;
  o.vocabulary.size = 16;
  const EvaluationResult r = evaluateDataset(ds, o, SpectrumCache(""));
  EXPECT_DOUBLE_EQ(r.report.overall.nn, 1.0);
  EXPECT_GT(r.report.overall.dcg, 0.9);
}

TEST(Dataset, ClaAndTsvGiveTheSameResult) {
  test::TempDir a("cla"), b("tsv");
  std::string labels, cla;
  test::writeArticulatedSet(a, &labels, &cla);
  test::writeArticulatedSet(b, &labels, &cla);
  test::writeText(a.file("test.cla"), cla);
  test::writeText(b.file("labels.tsv"), labels);
  const Dataset da = readDataset(a.path().string()), db = readDataset(b.path().string());
  ASSERT_EQ(da.items.size(), db.items.size());
  for (size_t i = 0; i < da.items.size(); ++i) {
    EXPECT_EQ(da.items[i].name, db.items[i].name);
    EXPECT_EQ(da.classes[da.items[i].label], db.classes[db.items[i].label]);
  }
  RetrievalOptions o;
  o.vocabulary.size = 16;
  const EvaluationResult ra = evaluateDataset(da, o, SpectrumCache(""));
  const EvaluationResult rb = evaluateDataset(db, o, SpectrumCache(""));
  EXPECT_DOUBLE_EQ(ra.report.overall.dcg, rb.report.overall.dcg);
  EXPECT_EQ(ra.distances, rb.distances);
}

TEST(Cancellation, AFiredCancellationStopsKMeansTrainingAndDistances) {
  const Cancellation cancelled = fired();
  const Eigen::MatrixXd X = randomCodes(500, 3, 11);
  KMeansOptions ko;
  ko.k = 5;
  EXPECT_EQ(thrownCode([&] { kmeans(X, ko, cancelled); }), "cancelled");
  EXPECT_EQ(kmeans(X, ko, Cancellation()).centers, kmeans(X, ko).centers);  // never fires

  std::vector<Eigen::MatrixXd> desc = {randomCodes(200, 5, 12), randomCodes(150, 5, 13)};
  VocabularyOptions vo;
  vo.size = 4;
  EXPECT_EQ(thrownCode([&] { trainVocabulary(desc, vo, {}, cancelled); }), "cancelled");
  EXPECT_EQ(thrownCode([&] { trainVocabulary(desc, vo, {3, 2}, cancelled); }), "cancelled");

  RetrievalOptions o;
  o.vocabulary.size = 4;
  o.vocabulary.restarts = 1;
  o.pyramid.spectrum = 0;  // the histograms alone
  o.pyramid.geodesic = 0;
  setDescriptorChannels(o, "sgws+sihks");  // two channels, so the weights are calibrated
  const std::vector<int> dims = channelDimensions(o);
  ASSERT_EQ(dims.size(), 2u);
  const int width = dims[0] + dims[1];
  std::vector<Eigen::MatrixXd> d(6);
  std::vector<Eigen::VectorXd> phi2(6);
  std::vector<TrainingShape> shapes(6);
  for (int i = 0; i < 6; ++i) {
    d[i] = randomCodes(80, width, 50 + i);
    phi2[i] = Eigen::VectorXd::LinSpaced(80, -1, 1);
    shapes[i] = {&d[i], &phi2[i], nullptr, nullptr, "hash" + std::to_string(i)};
  }
  EXPECT_EQ(thrownCode([&] { trainInHashOrder(shapes, o, cancelled); }), "cancelled");
  const Vocabulary v = trainInHashOrder(shapes, o);
  EXPECT_EQ(v.channels.size(), 2u);

  std::vector<Eigen::VectorXd> pyramids;
  for (int i = 0; i < 6; ++i)
    pyramids.push_back(fusedPyramid(d[i], phi2[i], nullptr, v, o.coding, o.pyramid.levels));
  EXPECT_EQ(thrownCode([&] { distanceMatrix(pyramids, v.size(), o.pyramid, cancelled); }),
            "cancelled");
  const Eigen::MatrixXd D = distanceMatrix(pyramids, v.size(), o.pyramid);
  EXPECT_EQ(thrownCode([&] { expandQueries(D, 1, cancelled); }), "cancelled");
  EXPECT_EQ(expandQueries(D, 1, Cancellation()), expandQueries(D, 1));
}

TEST(Parallel, AnExceptionInsideAParallelLoopReachesTheCallerAsItself) {
  // Each of these throws inside an OpenMP region; escaping it would call std::terminate.
  PyramidOptions po;
  po.levels = 1;
  std::vector<Eigen::VectorXd> pyramids(40, Eigen::VectorXd::Ones(pyramidLength(4, 1)));
  pyramids[29] = Eigen::VectorXd::Ones(7);  // does not fit the layout
  std::string message;
  EXPECT_EQ(thrownCode([&] { distanceMatrix(pyramids, 4, po); }, &message), "invalid_argument");
  EXPECT_NE(message.find("layout"), std::string::npos) << message;

  // A φ_2 of the wrong size, met while calibrating the fused channels' weights.
  RetrievalOptions o;
  o.vocabulary.size = 4;
  o.vocabulary.restarts = 1;
  o.pyramid.spectrum = 0;  // the histograms alone
  setDescriptorChannels(o, "sgws+sihks");
  const std::vector<int> dims = channelDimensions(o);
  std::vector<Eigen::MatrixXd> d(8);
  std::vector<Eigen::VectorXd> phi2(8);
  std::vector<TrainingShape> shapes(8);
  for (int i = 0; i < 8; ++i) {
    d[i] = randomCodes(60, dims[0] + dims[1], 70 + i);
    phi2[i] = Eigen::VectorXd::LinSpaced(i == 5 ? 59 : 60, -1, 1);
    shapes[i] = {&d[i], &phi2[i], nullptr, nullptr, "h" + std::to_string(i)};
  }
  EXPECT_EQ(thrownCode([&] { trainInHashOrder(shapes, o); }, &message), "invalid_argument");
  EXPECT_NE(message.find("φ_2"), std::string::npos) << message;

  // Not only shape::Error: whatever the progress callback throws while the spectra are
  // computed in parallel comes out unchanged.
  test::TempDir dir("throwing");
  std::string labels, cla;
  test::writeArticulatedSet(dir, &labels, &cla);
  test::writeText(dir.file("labels.tsv"), labels);
  const Dataset ds = readDataset(dir.path().string());
  const ProgressFn throwing = [](const std::string&, int, int) {
    throw std::out_of_range("progress display closed");
  };
  EXPECT_THROW(
      {
        try {
          evaluateDataset(ds, o, SpectrumCache(""), throwing);
        } catch (const std::out_of_range& e) {
          EXPECT_STREQ(e.what(), "progress display closed");
          throw;
        }
      },
      std::out_of_range);
}

TEST(Evaluation, CancellationStopsEveryStage) {
  test::TempDir dir("cancelled");
  std::string labels, cla;
  test::writeArticulatedSet(dir, &labels, &cla);
  test::writeText(dir.file("labels.tsv"), labels);
  const Dataset ds = readDataset(dir.path().string());
  RetrievalOptions o;
  o.vocabulary.size = 16;
  EXPECT_EQ(thrownCode([&] { evaluateDataset(ds, o, SpectrumCache(""), {}, fired()); }),
            "cancelled");
  // Cancelled by the progress callback during the spectra (inside the parallel loop and its
  // eigen-solves), then once the descriptors are done (training, histograms, distances).
  for (const auto& [stage, nth] : {std::pair<std::string, int>{"spectra", 2}, {"descriptors", 1}}) {
    SCOPED_TRACE(stage);
    const Cancellation cancel([] { return false; });
    int calls = 0;
    const ProgressFn progress = [&, stage = stage, nth = nth](const std::string& s, int, int) {
      if (s == stage && ++calls == nth) cancel.cancel();
    };
    std::string message;
    EXPECT_EQ(
        thrownCode([&] { evaluateDataset(ds, o, SpectrumCache(""), progress, cancel); }, &message),
        "cancelled");
    EXPECT_NE(message.find("nothing was stored"), std::string::npos) << message;
  }
}

TEST(Dataset, MissingOrUnknownFilesAreNamed) {
  test::TempDir dir("badset");
  writeMesh(dir.file("T0.off"), icosphere(1));
  writeMesh(dir.file("T1.off"), icosphere(1));
  auto expectMessage = [&](const std::string& needle) {
    try {
      readDataset(dir.path().string());
      ADD_FAILURE() << "accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expectMessage("neither labels.tsv nor");
  test::writeText(dir.file("labels.tsv"), "T0.off\ta\nT1.off\ta\nT7.off\tb\n");
  expectMessage("T7.off");
  test::writeText(dir.file("labels.tsv"), "T0.off\ta\n");
  expectMessage("T1.off");
  std::filesystem::remove(dir.file("labels.tsv"));
  test::writeText(dir.file("test.cla"), "PSB 1\n1 3\nx 0 3\n0\n1\n9\n");
  expectMessage("9");
}

TEST(SpectrumCache, RoundTripsAndIgnoresCorruptEntries) {
  test::TempDir dir("cache");
  const SpectrumCache cache(dir.path().string());
  Mesh m = icosphere(2);
  EigenOptions eo;
  eo.k = 10;
  const Eigenbasis b = computeEigenbasis(m, eo);
  const std::string key = SpectrumCache::key("bytes", PrepareOptions{}, eo);
  EXPECT_FALSE(cache.load(key).has_value());
  cache.store(key, b);
  const auto back = cache.load(key);
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(back->values, b.values);
  EXPECT_EQ(back->vectors, b.vectors);
  EigenOptions other = eo;
  other.k = 11;
  EXPECT_NE(SpectrumCache::key("bytes", PrepareOptions{}, other), key);
  EXPECT_EQ(SpectrumCache::key("bytes", PrepareOptions{}, eo, ""), key);
  EXPECT_NE(SpectrumCache::key("bytes", PrepareOptions{}, eo, "edges_per_wavelength=5"), key);
  test::writeText(dir.file(key + ".eig"), "SHPEIG01garbage");
  EXPECT_FALSE(cache.load(key).has_value());
  // Plain vectors (the geodesic channel's magnitudes) under the same key do not collide.
  EXPECT_FALSE(cache.loadVector(key).has_value());
  const Eigen::VectorXd g = Eigen::VectorXd::LinSpaced(100, 1.0, 0.01);
  cache.storeVector(key, g);
  ASSERT_TRUE(cache.loadVector(key).has_value());
  EXPECT_EQ(*cache.loadVector(key), g);
  cache.storeVector(key, Eigen::VectorXd());  // none (a mesh too small): stored as none
  ASSERT_TRUE(cache.loadVector(key).has_value());
  EXPECT_EQ(cache.loadVector(key)->size(), 0);
  test::writeText(dir.file(key + ".vec"), "SHPVEC01\x05");
  EXPECT_FALSE(cache.loadVector(key).has_value());
}

// A cold evaluation computes a shape's geodesic magnitudes on the mesh its spectrum was
// computed on (cachedShapeSpectrum hands it over on a miss): the same numbers as reading the
// bytes again, and the cache then serves both without it.
TEST(SpectrumCache, TheKernelOnTheSpectrumsPreparedMeshEqualsReadingTheBytesAgain) {
  test::TempDir dir("cache-prepared");
  const SpectrumCache cache(dir.path().string());
  const std::string bytes = test::offBytes(torus(1.0, 0.4, 24, 12));
  RetrievalOptions o;
  o.eigen.k = 20;
  o.geodesic_faces = 200;  // below the torus's 576 faces: the kernel's copy is simplified
  Mesh prepared;
  bool hit = true;
  const Eigenbasis b = cachedShapeSpectrum(bytes, "t.off", o, cache, &hit, {}, &prepared);
  EXPECT_FALSE(hit);
  const PreparedMesh again = loadMeshFromBytes(bytes, "off", o.prepare);
  ASSERT_EQ(prepared.numVertices(), again.mesh.numVertices());
  EXPECT_EQ(prepared.V, again.mesh.V);
  EXPECT_EQ(prepared.F, again.mesh.F);
  const Eigen::VectorXd shared = cachedGeodesicSpectrum(bytes, "t.off", o, cache, &prepared);
  ASSERT_GT(shared.size(), 10);
  EXPECT_EQ(shared, shapeGeodesicSpectrum(again.mesh, o));
  // Both now come from the cache: a hit leaves the mesh as it was.
  Mesh untouched;
  EXPECT_EQ(cachedShapeSpectrum(bytes, "t.off", o, cache, &hit, {}, &untouched).values, b.values);
  EXPECT_TRUE(hit);
  EXPECT_EQ(untouched.numVertices(), 0);
  EXPECT_EQ(cachedGeodesicSpectrum(bytes, "t.off", o, cache), shared);
}

// A query mesh is simplified to the collection's median face count when it has more than
// twice the faces of nine in ten stored shapes and its vertex count gives it more eigenpairs
// than the median shape; never when both reach the cap, or under one k for every mesh.
TEST(QueryResolution, FinerQueriesAreSimplifiedToTheCollectionsFaces) {
  const Mesh fine = icosphere(4);  // 2,562 vertices, 5,120 faces: 150 eigenpairs (the cap)
  ASSERT_EQ(fine.numFaces(), 5120);
  RetrievalOptions o;                                         // k = min(150, 12 % of the vertices)
  EXPECT_EQ(queryTargetFaces(fine, o, {162, 320}), 320);      // 19 eigenpairs there
  EXPECT_EQ(queryTargetFaces(fine, o, {1000, 2000}), 2000);   // 120 there
  EXPECT_EQ(queryTargetFaces(fine, o, {1300, 2600}), 0);      // not twice the faces
  EXPECT_EQ(queryTargetFaces(fine, o, {162, 320, 2600}), 0);  // nor of one in ten shapes
  EXPECT_EQ(queryTargetFaces(fine, o, {1250, 2500}), 0);      // 150 there too: the same k
  EXPECT_EQ(queryTargetFaces(fine, o, {}), 0);                // no shapes
  EXPECT_EQ(queryTargetFaces(icosphere(2), o, {162, 320}), 0);
  RetrievalOptions fixed = o;
  fixed.k_fraction = 0;  // one k for every mesh
  EXPECT_EQ(queryTargetFaces(fine, fixed, {162, 320}), 0);

  // The simplified query gets what an ingest under --faces 320 gets, bit for bit.
  const std::string bytes = test::offBytes(fine);
  const ShapeExtraction q = extractShape(bytes, "off", "q.off", o, {}, false, {}, {162, 320});
  EXPECT_EQ(q.simplified_from, 5120);
  EXPECT_LE(q.faces, 320);
  EXPECT_GE(q.faces, 300);
  RetrievalOptions faces = o;
  faces.prepare.target_faces = 320;
  const ShapeExtraction i = extractShape(bytes, "off", "q.off", faces, {}, false);
  EXPECT_EQ(i.simplified_from, 0);
  EXPECT_EQ(q.faces, i.faces);
  EXPECT_EQ(q.features.eigenvalues, i.features.eigenvalues);
  EXPECT_EQ(q.features.descriptor, i.features.descriptor);
  const ShapeExtraction as_sent = extractShape(bytes, "off", "q.off", o, {}, false);
  EXPECT_EQ(as_sent.simplified_from, 0);
  EXPECT_EQ(as_sent.faces, 5120);
  EXPECT_EQ(as_sent.features.eigenvalues.size(), 150);
}

}  // namespace
}  // namespace shape
