// The SQLite store and the candidate index: round trips, migrations, transactions, corrupt
// files, and the approximate index's recall against brute force.
#include "store/store.h"

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>

#include "index/chi2_distance.h"
#include "index/index.h"
#include "index/row_store.h"
#include "index/spectrum_probe.h"
#include "test_util.h"
#include "util/error.h"
#include "util/file.h"
#include "util/hash.h"
#include "util/huge_pages.h"

namespace shape {
namespace {

ShapeFeatures someFeatures(int n, int d, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  ShapeFeatures f;
  f.eigenvalues = Eigen::VectorXd::LinSpaced(8, 0, 7);
  f.phi2 = Eigen::VectorXd::NullaryExpr(n, [&] { return u(rng); });
  f.mass = Eigen::VectorXd::Constant(n, 1.0 / n);
  f.descriptor = Eigen::MatrixXd::NullaryExpr(n, d, [&] { return u(rng); });
  f.max_residual = 1e-12;
  return f;
}

ShapeRecord someShape(const std::string& name, const std::string& label) {
  ShapeRecord r;
  r.name = name;
  r.label = label;
  r.format = "off";
  r.metadata = {{"source", "test"}, {"odd=key", "line\nbreak"}};
  r.vertices = 10;
  r.faces = 16;
  r.repairs.duplicate_vertices = 2;
  r.repairs.components = 1;
  return r;
}

VocabularyRecord someVocabulary(int words, int d) {
  VocabularyRecord v;
  v.vocabulary.words = Eigen::MatrixXd::Random(words, d);
  v.vocabulary.s = 0.25;
  v.vocabulary.samples = 123;
  v.vocabulary.options.size = words;
  v.vocabulary.options.seed = 7;
  v.vocabulary.descriptor = "test";
  v.coding = Coding::kUncertainty;
  v.pyramid.levels = 2;
  v.pyramid.combine = Combine::kSpm;
  v.pyramid.distance = HistogramDistance::kL1;
  v.options = "every option";
  return v;
}

TEST(Store, ShapesRoundTripWithFeaturesPagingAndCascadingDelete) {
  test::TempDir dir("store");
  Store store(dir.file("s.db"));
  EXPECT_EQ(store.schemaVersion(), Store::kSchemaVersion);
  bool dup = true;
  ShapeFeatures f = someFeatures(10, 3, 1);
  f.geodesic = Eigen::VectorXd::LinSpaced(100, 0.5, 0.001);  // b has none
  const int64_t a = store.insertShape(someShape("a.off", "cat"), "mesh a", f, 0, nullptr, &dup);
  EXPECT_FALSE(dup);
  const int64_t b = store.insertShape(someShape("b.off", "dog"), "mesh b", someFeatures(10, 3, 2),
                                      0, nullptr, &dup);
  const int64_t again = store.insertShape(someShape("c.off", ""), "mesh a", f, 0, nullptr, &dup);
  EXPECT_TRUE(dup);
  EXPECT_EQ(again, a);
  EXPECT_EQ(store.countShapes(), 2);
  EXPECT_EQ(*store.findDuplicate("mesh b"), b);
  EXPECT_FALSE(store.findDuplicate("mesh c").has_value());

  const ShapeRecord r = store.getShape(a, true);
  EXPECT_EQ(r.name, "a.off");
  EXPECT_EQ(r.label, "cat");
  EXPECT_EQ(r.mesh, "mesh a");
  EXPECT_EQ(r.metadata.at("odd=key"), "line\nbreak");
  EXPECT_EQ(r.repairs.duplicate_vertices, 2);
  EXPECT_EQ(r.content_hash, contentHash("mesh a"));
  EXPECT_EQ(r.eigenpairs, 8);

  const auto features = store.loadFeatures();
  ASSERT_EQ(features.size(), 2u);
  EXPECT_EQ(features[0].first, a);
  EXPECT_EQ(features[0].second.descriptor, f.descriptor);
  EXPECT_EQ(features[0].second.phi2, f.phi2);
  EXPECT_EQ(features[0].second.geodesic, f.geodesic);
  EXPECT_EQ(features[1].second.geodesic.size(), 0);

  int64_t total = 0;
  auto page = store.listShapes(0, 1, "", &total);
  ASSERT_EQ(page.size(), 1u);
  EXPECT_EQ(total, 2);
  EXPECT_EQ(store.listShapes(page[0].id, 10, "", nullptr)[0].id, b);
  EXPECT_EQ(store.listShapes(0, 10, "dog", &total).size(), 1u);
  EXPECT_EQ(total, 1);

  const int64_t gen = store.generation();
  store.deleteShape(a);
  EXPECT_GT(store.generation(), gen);
  EXPECT_EQ(store.loadFeatures().size(), 1u);
  try {
    store.getShape(a, false);
    FAIL() << "a deleted shape was found";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kNotFound);
  }
  EXPECT_THROW(store.deleteShape(a), Error);
  EXPECT_EQ(store.integrityCheck(), "ok");
}

TEST(Store, VocabulariesAreVersionedAndAFailedWriteLeavesNothing) {
  test::TempDir dir("vocab");
  Store store(dir.file("s.db"));
  const int64_t a =
      store.insertShape(someShape("a.off", "x"), "A", someFeatures(5, 2, 1), 0, nullptr, nullptr);
  const VocabularyRecord v = someVocabulary(4, 2);
  const int64_t v1 = store.insertVocabulary(v, {{a, Eigen::VectorXd::Constant(28, 0.5)}}, true);
  const int64_t v2 = store.insertVocabulary(v, {}, true);
  EXPECT_EQ(store.activeVocabulary()->id, v2);
  EXPECT_EQ(store.shapesWithoutHistogram(v2), std::vector<int64_t>{a});
  store.activateVocabulary(v1, {});
  const VocabularyRecord back = *store.activeVocabulary();
  EXPECT_EQ(back.id, v1);
  EXPECT_EQ(back.vocabulary.words, v.vocabulary.words);
  EXPECT_EQ(back.vocabulary.s, 0.25);
  EXPECT_EQ(back.vocabulary.options.seed, 7u);
  EXPECT_EQ(back.coding, Coding::kUncertainty);
  EXPECT_EQ(back.pyramid.levels, 2);
  EXPECT_EQ(back.pyramid.combine, Combine::kSpm);
  EXPECT_EQ(back.pyramid.distance, HistogramDistance::kL1);
  EXPECT_EQ(back.histograms, 1);
  EXPECT_EQ(store.histograms(v1)[0].second, Eigen::VectorXd::Constant(28, 0.5));
  EXPECT_TRUE(back.vocabulary.channels.empty());
  EXPECT_EQ(back.pyramid.spectrum, 0);
  EXPECT_EQ(back.vocabulary.spectrum_weight, 1);
  EXPECT_EQ(back.pyramid.geodesic, 0);
  EXPECT_EQ(back.vocabulary.geodesic_weight, 1);

  // A fused vocabulary (2 channels of 2 words) keeps its channels and its per-channel size.
  VocabularyRecord f = someVocabulary(4, 3);
  f.vocabulary.options.size = 2;
  f.vocabulary.channels = {{2, 2, 0.25, 1.5}, {2, 1, 0.125, 0.5}};
  f.pyramid.spectrum = 80;  // and a spectrum channel with its weight
  f.vocabulary.spectrum_weight = 0.0123456789012345;
  f.pyramid.geodesic = 80;  // and a geodesic channel with its own
  f.vocabulary.geodesic_weight = 0.0234567890123456;
  const int64_t v3 = store.insertVocabulary(f, {}, false);
  const VocabularyRecord fb = store.getVocabulary(v3);
  EXPECT_EQ(fb.pyramid.spectrum, 80);
  EXPECT_EQ(fb.vocabulary.spectrum_weight, 0.0123456789012345);
  EXPECT_EQ(fb.pyramid.geodesic, 80);
  EXPECT_EQ(fb.vocabulary.geodesic_weight, 0.0234567890123456);
  ASSERT_EQ(fb.vocabulary.channels.size(), 2u);
  EXPECT_EQ(fb.vocabulary.channels[1].s, 0.125);
  EXPECT_EQ(fb.vocabulary.channels[0].weight, 1.5);
  EXPECT_EQ(fb.vocabulary.options.size, 2);
  EXPECT_EQ(fb.vocabulary.size(), 4);
  EXPECT_EQ(fb.vocabulary.words, f.vocabulary.words);

  // A histogram for a shape that does not exist breaks a foreign key: the whole
  // vocabulary insert rolls back.
  const int before = store.countVocabularies();
  EXPECT_THROW(store.insertVocabulary(
                   v, {{a, Eigen::VectorXd::Ones(3)}, {9999, Eigen::VectorXd::Ones(3)}}, true),
               Error);
  EXPECT_EQ(store.countVocabularies(), before);
  EXPECT_EQ(store.activeVocabulary()->id, v1);
  EXPECT_THROW(store.activateVocabulary(12345, {}), Error);
}

TEST(Store, MigratesOldSchemasAndRefusesNewerOnesAndGarbage) {
  test::TempDir dir("migrate");
  {
    // A version-1 database as the first release wrote it.
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(dir.file("old.db").c_str(), &db), SQLITE_OK);
    const char* v1 =
        "CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);"
        "CREATE TABLE shapes (id INTEGER PRIMARY KEY AUTOINCREMENT, name TEXT NOT NULL, label "
        "TEXT NOT NULL DEFAULT '', metadata TEXT NOT NULL DEFAULT '', format TEXT NOT NULL, "
        "content_hash TEXT NOT NULL, mesh BLOB NOT NULL, vertices INTEGER NOT NULL, faces "
        "INTEGER NOT NULL, repairs TEXT NOT NULL DEFAULT '', created_at TEXT NOT NULL);"
        "CREATE INDEX shapes_content_hash ON shapes(content_hash);"
        "CREATE TABLE spectra (shape_id INTEGER PRIMARY KEY REFERENCES shapes(id) ON DELETE "
        "CASCADE, k INTEGER NOT NULL, n INTEGER NOT NULL, eigenvalues BLOB NOT NULL, phi2 BLOB "
        "NOT NULL, mass BLOB NOT NULL, vectors BLOB, max_residual REAL NOT NULL);"
        "CREATE TABLE descriptors (shape_id INTEGER PRIMARY KEY REFERENCES shapes(id) ON DELETE "
        "CASCADE, rows INTEGER NOT NULL, cols INTEGER NOT NULL, data BLOB NOT NULL);"
        "CREATE TABLE vocabularies (id INTEGER PRIMARY KEY AUTOINCREMENT, created_at TEXT NOT "
        "NULL, size INTEGER NOT NULL, dim INTEGER NOT NULL, s REAL NOT NULL, samples INTEGER NOT "
        "NULL, inertia REAL NOT NULL, restarts INTEGER NOT NULL, max_iterations INTEGER NOT "
        "NULL, max_samples INTEGER NOT NULL, seed INTEGER NOT NULL, normalize_rows INTEGER NOT "
        "NULL, descriptor TEXT NOT NULL, words BLOB NOT NULL, active INTEGER NOT NULL DEFAULT 0);"
        "CREATE TABLE histograms (shape_id INTEGER NOT NULL REFERENCES shapes(id) ON DELETE "
        "CASCADE, vocabulary_id INTEGER NOT NULL REFERENCES vocabularies(id) ON DELETE CASCADE, "
        "data BLOB NOT NULL, PRIMARY KEY (shape_id, vocabulary_id));"
        "INSERT INTO shapes(name, format, content_hash, mesh, vertices, faces, created_at) "
        "VALUES('old.off', 'off', 'h', x'00', 3, 1, 'then');"
        "PRAGMA user_version=1;";
    ASSERT_EQ(sqlite3_exec(db, v1, nullptr, nullptr, nullptr), SQLITE_OK);
    sqlite3_close(db);
  }
  {
    Store store(dir.file("old.db"));
    EXPECT_EQ(store.schemaVersion(), Store::kSchemaVersion);
    EXPECT_EQ(store.countShapes(), 1);
    EXPECT_EQ(store.getShape(1, false).name, "old.off");
    const int64_t v = store.insertVocabulary(someVocabulary(3, 2), {}, true);
    EXPECT_EQ(store.getVocabulary(v).coding, Coding::kUncertainty);  // a version-2 column
    EXPECT_EQ(store.getVocabulary(v).pyramid.spectrum, 0);           // a version-4 column
  }
  {
    Store again(dir.file("old.db"));  // reopening migrates nothing and loses nothing
    EXPECT_EQ(again.countShapes(), 1);
    EXPECT_EQ(again.countVocabularies(), 1);
  }
  {
    sqlite3* db = nullptr;
    sqlite3_open(dir.file("new.db").c_str(), &db);
    sqlite3_exec(db, "PRAGMA user_version=99", nullptr, nullptr, nullptr);
    sqlite3_close(db);
    try {
      Store s(dir.file("new.db"));
      FAIL() << "a newer schema was accepted";
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::kIo);
      EXPECT_NE(std::string(e.what()).find("newer"), std::string::npos) << e.what();
    }
  }
  test::writeText(dir.file("garbage.db"), std::string(8192, 'x'));
  EXPECT_THROW(Store(dir.file("garbage.db")), Error);
  EXPECT_THROW(Store(dir.file("no/such/folder/x.db")), Error);
}

// Clustered pyramids like real ones: class centres plus noise, L1-normalized per partition.
std::vector<std::pair<int64_t, Eigen::VectorXd>> clusteredPyramids(int n, int words, int levels,
                                                                   unsigned seed) {
  std::mt19937 rng(seed);
  std::gamma_distribution<double> g(0.5, 1.0);
  std::normal_distribution<double> noise(0, 0.15);
  const int len = pyramidLength(words, levels);
  std::vector<Eigen::VectorXd> centres(40);
  for (auto& c : centres) c = Eigen::VectorXd::NullaryExpr(len, [&] { return g(rng); });
  std::vector<std::pair<int64_t, Eigen::VectorXd>> out;
  for (int i = 0; i < n; ++i) {
    Eigen::VectorXd v = centres[i % centres.size()];
    for (int j = 0; j < len; ++j) v[j] = std::max(0.0, v[j] * (1 + noise(rng)));
    for (int p = 0; p * words < len; ++p) {
      auto seg = v.segment(p * words, words);
      seg /= std::max(seg.sum(), 1e-12);
    }
    if (levels > 0) v /= v.norm();
    out.emplace_back(i + 1, v);
  }
  return out;
}

TEST(Index, OneLevelIndexDistanceIsTheFlipAwarePyramidDistance) {
  PyramidOptions p;
  p.levels = 1;
  p.combine = Combine::kSum;
  p.distance = HistogramDistance::kChi2;
  const auto v = clusteredPyramids(2, 8, 1, 3);
  const Eigen::VectorXf a = indexVector(v[0].second, 8, p, false);
  double best = 1e300;
  for (bool flip : {false, true}) {
    const Eigen::VectorXf b = indexVector(v[1].second, 8, p, flip);
    best = std::min(best,
                    vectorDistance(a.cast<double>(), b.cast<double>(), HistogramDistance::kChi2));
  }
  EXPECT_NEAR(best, pyramidDistance(v[0].second, v[1].second, 8, p), 1e-5);
}

TEST(Index, Chi2ForFlannIsTheWholeSumBelowTheBoundAndAboveItWhenStopped) {
  std::mt19937 rng(4);
  std::uniform_real_distribution<float> u(0, 1);
  const Chi2Distance chi2;
  for (size_t n : {0, 1, 15, 64, 65, 200, 771}) {
    std::vector<float> a(n), b(n);
    for (size_t i = 0; i < n; ++i) {
      // Every third pair is zero on both sides: skipped, as a + b = 0.
      a[i] = i % 3 == 0 ? 0 : u(rng);
      b[i] = i % 3 == 0 ? 0 : u(rng);
    }
    double expected = 0;
    for (size_t i = 0; i < n; ++i)
      if (a[i] + b[i] > 0) expected += double(a[i] - b[i]) * (a[i] - b[i]) / (a[i] + b[i]);
    const float whole = chi2(a.data(), b.data(), n);
    EXPECT_NEAR(whole, expected, 1e-5 * (1 + expected)) << n;
    EXPECT_FLOAT_EQ(chi2(a.data(), b.data(), n, static_cast<float>(2 * expected + 1)), whole);
    double by_terms = 0;
    for (size_t i = 0; i < n; ++i) by_terms += chi2.accum_dist(a[i], b[i], 0);
    EXPECT_NEAR(by_terms, expected, 1e-5 * (1 + expected)) << n;
    if (n >= 200) {
      // A bound a tenth of the sum stops it early, with a partial sum above the bound.
      const float bound = static_cast<float>(expected / 10);
      const float stopped = chi2(a.data(), b.data(), n, bound);
      EXPECT_GT(stopped, bound);
      EXPECT_LT(stopped, whole);
    }
  }
}

// A vector with the spectrum channel after `offset` numbers: the count, then the terms.
Eigen::VectorXd spectrumVector(Eigen::Index offset, const std::vector<double>& terms) {
  Eigen::VectorXd v = Eigen::VectorXd::Zero(offset + 1 + 20);
  v[offset] = static_cast<double>(terms.size());
  for (size_t i = 0; i < terms.size(); ++i) v[offset + 1 + static_cast<Eigen::Index>(i)] = terms[i];
  return v;
}

TEST(SpectrumProbe, NearestByTheFirstTermsAcrossPutsReplacementsAndErasures) {
  const Eigen::Index offset = 6;
  SpectrumProbe probe(offset);
  // Shape i's terms are all i/8, so its L1 distance to a query of all 2.5 is 2·|i - 20|
  // (terms past 16 are not kept; eighths are exact in float, so ties are exact).
  for (int i = 1; i <= 50; ++i)
    probe.put(i, spectrumVector(offset, std::vector<double>(20, i / 8.0)));
  EXPECT_EQ(probe.size(), 50u);
  const Eigen::VectorXd q = spectrumVector(offset, std::vector<double>(20, 2.5));  // = 20
  EXPECT_EQ(probe.nearest(q, 3, 0), (std::vector<int64_t>{20, 19, 21}));   // a tie goes by id
  EXPECT_EQ(probe.nearest(q, 3, 20), (std::vector<int64_t>{19, 21, 18}));  // 20 left out
  probe.erase(19);
  probe.erase(19);                                                      // twice is harmless
  probe.put(21, spectrumVector(offset, std::vector<double>(20, 6.0)));  // 21 moves to 56
  EXPECT_EQ(probe.size(), 49u);
  EXPECT_EQ(probe.nearest(q, 3, 0), (std::vector<int64_t>{20, 18, 22}));
  // Terms past a shape's count are 0: a shape with 2 terms of 2.5 is at 14·2.5 = 35 from q,
  // behind the 33 shapes at 2·|i - 20| < 35 (i = 3..37 but 19 and 21).
  probe.put(99, spectrumVector(offset, {2.5, 2.5}));
  const std::vector<int64_t> all = probe.nearest(q, 100, 0);
  ASSERT_EQ(all.size(), 50u);
  EXPECT_EQ(all.back(), 50);  // at 60, past 21's 56
  EXPECT_EQ(std::find(all.begin(), all.end(), 99) - all.begin(), 33);
  // Erase everything but one, out of order: the slots that move keep their own terms.
  for (int i = 50; i >= 1; --i)
    if (i != 30) probe.erase(i);
  probe.erase(99);
  EXPECT_EQ(probe.nearest(q, 5, 0), (std::vector<int64_t>{30}));
  EXPECT_TRUE(probe.nearest(q, 0, 0).empty());
}

// With both global channels the probe's distance is the sum of the two channels' L1 distances
// over their first 16 terms each: a shape close by both beats one exact by one channel alone.
TEST(SpectrumProbe, TwoChannelsAddTheirDistances) {
  const Eigen::Index first = 6, second = first + 21;  // each block: a count and 20 slots
  auto vector = [&](double a, double b) {
    Eigen::VectorXd v = Eigen::VectorXd::Zero(second + 21);
    v[first] = v[second] = 20;
    v.segment(first + 1, 20).setConstant(a);
    v.segment(second + 1, 20).setConstant(b);
    return v;
  };
  SpectrumProbe both({first, second}), one(first);
  const std::vector<std::pair<double, double>> shapes = {{1.0, 3.0}, {1.5, 1.0}, {2.0, 1.0}};
  for (size_t i = 0; i < shapes.size(); ++i) {
    both.put(static_cast<int64_t>(i + 1), vector(shapes[i].first, shapes[i].second));
    one.put(static_cast<int64_t>(i + 1), vector(shapes[i].first, shapes[i].second));
  }
  const Eigen::VectorXd q = vector(1.0, 1.0);  // distances 0 + 32, 8 + 0, 16 + 0
  EXPECT_EQ(both.nearest(q, 3, 0), (std::vector<int64_t>{2, 3, 1}));
  EXPECT_EQ(one.nearest(q, 3, 0), (std::vector<int64_t>{1, 2, 3}));
}

// A file written as parts holds the parts joined, replacing what was there; a hash continued
// over the parts is the hash of the joined bytes (the index file's checksum relies on both).
TEST(File, PartsAreWrittenJoinedAndTheirHashContinues) {
  test::TempDir dir("parts");
  const std::string path = dir.file("f");
  writeFileDurably(path, "old bytes, longer than the new ones");
  const std::string a = "header\n", b(100000, 'x'), c = "tail";
  writeFileDurably(path, {a, std::string_view(), b, c});
  EXPECT_EQ(readFileBytes(path), a + b + c);
  EXPECT_EQ(fnv1a64(c, fnv1a64(b, fnv1a64(a))), fnv1a64(a + b + c));
  EXPECT_NE(fnv1a64(c, fnv1a64(b)), fnv1a64(a + b + c));
  size_t files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir.path()))
    files += e.is_regular_file();
  EXPECT_EQ(files, 1u);  // no temporary file left beside it
}

// Rows keep their address and values while others come and go; a released row is the next
// one handed out, and the blocks grow past the first as rows are added.
TEST(RowStore, RowsStayPutAndReleasedOnesAreReused) {
  const Eigen::Index length = 773;  // an odd length: rows are not a power of two apart
  RowStore store(length);
  std::vector<const double*> rows;
  auto values = [&](int i) -> Eigen::VectorXd {
    return Eigen::VectorXd::LinSpaced(length, i, i + 1.0);  // row i: i .. i+1
  };
  for (int i = 0; i < 3000; ++i) rows.push_back(store.put(values(i).data()));  // 18 MB
  EXPECT_EQ(store.rows(), 3000u);
  EXPECT_GE(store.bytes(), 3000u * length * sizeof(double));
  EXPECT_LT(store.bytes(), 2 * 3000u * length * sizeof(double) + (size_t{64} << 20));
  for (int i = 0; i < 3000; i += 7)
    ASSERT_EQ(Eigen::Map<const Eigen::VectorXd>(rows[i], length), values(i)) << "row " << i;
  std::set<const double*> distinct(rows.begin(), rows.end());
  EXPECT_EQ(distinct.size(), rows.size());
  store.release(rows[10]);
  EXPECT_EQ(store.rows(), 2999u);
  const Eigen::VectorXd other = values(-5);
  const double* again = store.put(other.data());
  EXPECT_EQ(again, rows[10]);
  EXPECT_EQ(Eigen::Map<const Eigen::VectorXd>(again, length), other);
  EXPECT_EQ(Eigen::Map<const Eigen::VectorXd>(rows[11], length), values(11));  // untouched
  EXPECT_EQ(store.rows(), 3000u);
}

// A block of 2 MiB or more is its own mapping, 2 MiB aligned, marked for huge pages (the "hg"
// flag of its mapping in /proc/self/smaps) where the kernel has transparent huge pages.
TEST(HugePages, LargeBlocksAreAlignedAndMarkedForHugePages) {
  const size_t bytes = 5 * kHugePageBytes + 12345;
  ASSERT_TRUE(mapsOwnBlock(bytes));
  ASSERT_FALSE(mapsOwnBlock(kHugePageBytes - 1));
  auto* block = static_cast<unsigned char*>(allocateBulk(bytes));
  EXPECT_EQ(reinterpret_cast<uintptr_t>(block) % kHugePageBytes, 0u);
  for (size_t i = 0; i < bytes; i += 4096) block[i] = static_cast<unsigned char>(i >> 12);
  block[bytes - 1] = 7;
  for (size_t i = 0; i < bytes; i += 4096) ASSERT_EQ(block[i], static_cast<unsigned char>(i >> 12));
  bool marked = false, found = false;
  {
    std::ifstream smaps("/proc/self/smaps");
    std::string line;
    bool inside = false;
    const auto start = reinterpret_cast<uintptr_t>(block);
    while (std::getline(smaps, line)) {
      uintptr_t lo = 0, hi = 0;
      if (std::sscanf(line.c_str(), "%lx-%lx ", &lo, &hi) == 2 && line.find('-') < 17) {
        inside = lo <= start && start < hi;
        found = found || inside;
      } else if (inside && line.rfind("VmFlags:", 0) == 0) {
        marked = line.find(" hg") != std::string::npos;
      }
    }
  }
  auto* small = static_cast<unsigned char*>(allocateBulk(1000));
  EXPECT_EQ(reinterpret_cast<uintptr_t>(small) % 64, 0u);
  small[999] = 1;
  freeBulk(small, 1000);
  freeBulk(block, bytes);
  EXPECT_TRUE(found) << "the block is not a mapping of its own";
  if (!std::ifstream("/sys/kernel/mm/transparent_hugepage/enabled"))
    GTEST_SKIP() << "this kernel has no transparent huge pages";
  EXPECT_TRUE(marked) << "the block's mapping lacks MADV_HUGEPAGE";
}

// An index holds vectors of its layout only: a shorter or longer one is refused with
// kInvalidArgument, and the shapes it already holds stay as they were.
TEST(Index, AVectorThatDoesNotFitTheLayoutIsRefused) {
  PyramidOptions p;
  p.levels = 1;
  p.distance = HistogramDistance::kChi2;
  const int words = 8;
  auto data = clusteredPyramids(50, words, 1, 3);
  const auto index = buildIndex(data, words, p, IndexOptions{});
  const Eigen::VectorXd before = *index->pyramid(data[3].first);
  for (const Eigen::Index length : {Eigen::Index{0}, Eigen::Index{23}, Eigen::Index{25}}) {
    try {
      index->add(data[3].first, Eigen::VectorXd::Ones(length));
      ADD_FAILURE() << "a vector of " << length << " was taken";
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
    }
  }
  EXPECT_EQ(index->size(), 50);
  EXPECT_EQ(*index->pyramid(data[3].first), before);
  index->add(data[3].first, data[4].second);  // a replacement that fits
  EXPECT_EQ(*index->pyramid(data[3].first), data[4].second);
  EXPECT_EQ(index->size(), 50);
}

TEST(Index, ApproximateSearchScoresTheShapesNearestByTheSpectrumChannel) {
  // Clustered partitions with spectrum terms of spread 1, and one shape with the query's
  // spectrum but the partitions of the shape farthest from the query: the spectrum channel
  // makes it the exact nearest, though the trees (partitions only) would not propose it.
  PyramidOptions p;
  p.levels = 1;
  p.combine = Combine::kSum;
  p.distance = HistogramDistance::kChi2;
  p.spectrum = 20;
  const int words = 8;
  const int length = vectorLength(words, p), offset = pyramidLength(words, p.levels);
  auto data = clusteredPyramids(3000, words, 1, 9);
  Pyramids with;
  std::mt19937 rng(3);
  std::normal_distribution<double> g(0, 1);
  for (auto& [id, v] : data) {
    Eigen::VectorXd w = Eigen::VectorXd::Zero(length);
    w.head(offset) = v;
    w[offset] = 20;
    for (int i = 1; i <= 20; ++i) w[offset + i] = 5 + g(rng);
    with.emplace_back(id, w);
  }
  const Eigen::VectorXd query = with[0].second;
  // Shape 3001: the query's spectrum, the partitions of the farthest shape from the query.
  Eigen::VectorXd twin = query;
  double far = -1;
  for (const auto& [id, v] : with) {
    const double d = pyramidDistance(query, v, words, p) - spectrumPartDistance(query, v, words, p);
    if (d > far) {
      far = d;
      twin.head(offset) = v.head(offset);
    }
  }
  with.emplace_back(3001, twin);
  IndexOptions o;
  o.kind = IndexKind::kKMeans;
  const auto index = buildIndex(with, words, p, o);
  SearchParams params;
  params.sorted = 5;
  params.pool = 20;
  params.exclude = with[0].first;
  const std::vector<Candidate> got = index->search(query, params);
  std::set<int64_t> scored;
  for (const auto& c : got) scored.insert(c.id);
  EXPECT_EQ(scored.count(3001), 1u);
  EXPECT_EQ(got.front().id, 3001);
  EXPECT_LE(got.size(), 40u);  // the trees' 20 and the probe's 20
}

// The n nearest of an index's ranking (its search re-ranks a pool of `pool` candidates).
std::vector<Candidate> nearest(const PyramidIndex& index, const Eigen::VectorXd& q, int n,
                               int pool = 200) {
  SearchParams params;
  params.sorted = n;
  params.pool = pool;
  std::vector<Candidate> all = index.search(q, params);
  all.resize(std::min<size_t>(all.size(), static_cast<size_t>(n)));
  return all;
}

TEST(Index, ApproximateRecallAt10AgainstBruteForce) {
  PyramidOptions p;
  p.levels = 1;
  p.combine = Combine::kSum;
  p.distance = HistogramDistance::kChi2;
  const int words = 64;
  const auto data = clusteredPyramids(8000, words, 1, 5);
  IndexOptions exact_opts;
  exact_opts.kind = IndexKind::kExact;
  const auto exact = buildIndex(data, words, p, exact_opts);
  for (IndexKind kind : {IndexKind::kKdTree, IndexKind::kKMeans}) {
    IndexOptions o;
    o.kind = kind;
    const auto approx = buildIndex(data, words, p, o);
    EXPECT_EQ(approx->name(), indexKindName(kind));
    EXPECT_EQ(approx->size(), 8000);
    int hits = 0, total = 0;
    for (int q = 0; q < 100; ++q) {
      const Eigen::VectorXd& query = data[q * 79].second;
      const auto truth = nearest(*exact, query, 10);
      // The index re-ranks 200 candidates exactly: its top 10 against the true top 10.
      const auto served = nearest(*approx, query, 10);
      ASSERT_EQ(served.size(), 10u);
      std::set<int64_t> ids;
      for (const auto& c : served) ids.insert(c.id);
      for (const auto& t : truth) hits += ids.count(t.id);
      total += static_cast<int>(truth.size());
    }
    const double recall = static_cast<double>(hits) / total;
    std::cout << indexKindName(kind) << " recall@10 = " << recall << "\n";
    EXPECT_GE(recall, 0.99) << indexKindName(kind);
  }
}

TEST(Index, SavesLoadsAndRejectsStaleOrCorruptFiles) {
  PyramidOptions p;
  p.levels = 1;
  p.distance = HistogramDistance::kChi2;
  const auto data = clusteredPyramids(3000, 16, 1, 9);
  IndexOptions o;
  o.kind = IndexKind::kKdTree;
  test::TempDir dir("index");
  const std::string path = dir.file("x.index");
  auto built = buildIndex(data, 16, p, o);
  built->save(path, "gen=1");
  std::string reason;
  auto loaded = loadIndex(path, "gen=1", data, 16, p, o, &reason);
  ASSERT_TRUE(loaded) << reason;
  for (int q = 0; q < 20; ++q) {
    const auto a = nearest(*built, data[q * 100].second, 10),
               b = nearest(*loaded, data[q * 100].second, 10);
    ASSERT_EQ(a.size(), b.size());
    for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i].id, b[i].id);
  }
  EXPECT_FALSE(loadIndex(path, "gen=2", data, 16, p, o, &reason));
  EXPECT_NE(reason.find("stale"), std::string::npos) << reason;
  // A shape gone since the save is removed on load, not a reason to rebuild.
  auto fewer = data;
  fewer.pop_back();
  IndexOpenReport report;
  auto reconciled = loadIndex(path, "gen=1", fewer, 16, p, o, &reason, &report);
  ASSERT_TRUE(reconciled) << reason;
  EXPECT_EQ(report.removed, 1);
  EXPECT_EQ(report.added, 0);
  EXPECT_EQ(reconciled->size(), 2999);
  EXPECT_FALSE(loadIndex(dir.file("missing.index"), "gen=1", data, 16, p, o, &reason));
  {
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(-100, std::ios::end);
    f.write("garbage!", 8);
  }
  EXPECT_FALSE(loadIndex(path, "gen=1", data, 16, p, o, &reason));
  EXPECT_NE(reason.find("corrupt"), std::string::npos) << reason;

  // Lying sizes in the header (body larger than the file, point count that overflows) are
  // refused before anything is allocated from them: a clean reason, never a throw.
  built->save(path, "gen=1");
  std::ostringstream bytes;
  bytes << std::ifstream(path, std::ios::binary).rdbuf();
  const std::string text = bytes.str();
  const size_t line3 = text.find('\n', text.find('\n') + 1) + 1;
  const size_t end3 = text.find('\n', line3);
  std::istringstream header(text.substr(line3, end3 - line3));
  std::string kind, dim, count, removed, made, added, body, sum;
  header >> kind >> dim >> count >> removed >> made >> added >> body >> sum;
  const std::string mid = " " + removed + " " + made + " " + added + " ";
  for (const std::string& lie :
       {kind + " " + dim + " " + count + mid + "999999999999999 " + sum,
        kind + " " + dim + " 18446744073709551615" + mid + body + " " + sum,
        kind + " " + dim + " " + count + " 18446744073709551615 " + made + " " + added + " " +
            body + " " + sum,
        kind + " 4611686018427387904 " + count + mid + body + " " + sum,
        kind + " " + dim + " " + count + mid + "-1 " + sum}) {
    test::writeText(path, text.substr(0, line3) + lie + text.substr(end3));
    std::unique_ptr<PyramidIndex> none;
    EXPECT_NO_THROW(none = loadIndex(path, "gen=1", data, 16, p, o, &reason)) << lie;
    EXPECT_FALSE(none) << lie;
    EXPECT_NE(reason.find("corrupt"), std::string::npos) << lie << ": " << reason;
  }

  // Inserts and deletes take effect without a rebuild.
  Eigen::VectorXd fresh = data[0].second;
  loaded->add(99999, fresh);
  loaded->remove(data[0].first);
  SearchParams params;
  params.sorted = 3;
  const auto r = loaded->search(fresh, params);
  ASSERT_FALSE(r.empty());
  EXPECT_EQ(r[0].id, 99999);
  EXPECT_DOUBLE_EQ(r[0].distance, 0.0);  // exact distances, not the index's own
  for (const auto& c : r) EXPECT_NE(c.id, data[0].first);
  EXPECT_EQ(loaded->pyramid(data[0].first), nullptr);
  ASSERT_NE(loaded->pyramid(99999), nullptr);
  EXPECT_EQ(*loaded->pyramid(99999), fresh);
}

// The saved index after removals and with changes since: loaded, brought up to date, and
// answering as a fresh build over the same pyramids would (recall against brute force).
TEST(Index, SavedWithRemovalsAndChangedSinceIsBroughtUpToDate) {
  PyramidOptions p;
  p.levels = 1;
  p.combine = Combine::kSum;
  p.distance = HistogramDistance::kChi2;
  const int words = 32;
  const auto all = clusteredPyramids(4000, words, 1, 13);
  const Pyramids first(all.begin(), all.begin() + 3000);
  for (IndexKind kind : {IndexKind::kKMeans, IndexKind::kKdTree}) {
    IndexOptions o;
    o.kind = kind;
    test::TempDir dir("index-delta");
    const std::string path = dir.file("x.index");
    auto built = buildIndex(first, words, p, o);
    std::set<int64_t> gone;
    for (int i = 0; i < 3000; i += 30) {  // removed before the save: 100
      built->remove(first[i].first);
      gone.insert(first[i].first);
    }
    built->add(all[3000].first, all[3000].second);  // added before the save
    built->save(path, "t");
    // The collection now: 50 more deleted and 200 more added since the save.
    Pyramids now;
    for (int i = 0; i < 3000; ++i) {
      if (gone.count(first[i].first)) continue;
      if (i % 30 == 15 && i < 1500) {
        gone.insert(first[i].first);
        continue;
      }
      now.push_back(first[i]);
    }
    for (int i = 3000; i < 3201; ++i) now.push_back(all[i]);
    std::string reason;
    IndexOpenReport report;
    auto loaded = loadIndex(path, "t", now, words, p, o, &reason, &report);
    ASSERT_TRUE(loaded) << indexKindName(kind) << ": " << reason;
    EXPECT_EQ(report.saved, 2901);
    EXPECT_EQ(report.removed, 50);
    EXPECT_EQ(report.added, 200);
    EXPECT_EQ(loaded->size(), static_cast<int64_t>(now.size()));
    IndexOptions exact_opts;
    exact_opts.kind = IndexKind::kExact;
    const auto exact = buildIndex(now, words, p, exact_opts);
    int hits = 0, total = 0;
    for (size_t q = 0; q < now.size(); q += 29) {
      const auto truth = nearest(*exact, now[q].second, 10);
      const auto served = nearest(*loaded, now[q].second, 10);
      std::set<int64_t> ids;
      for (const auto& c : served) {
        ids.insert(c.id);
        EXPECT_FALSE(gone.count(c.id)) << "removed shape " << c.id << " served";
      }
      for (const auto& t : truth) hits += static_cast<int>(ids.count(t.id));
      total += static_cast<int>(truth.size());
    }
    EXPECT_GE(static_cast<double>(hits) / total, 0.99) << indexKindName(kind);
    // Each new shape is found by its own pyramid through the structure.
    for (int i = 3001; i < 3201; i += 7) {
      const auto r = nearest(*loaded, all[i].second, 1);
      ASSERT_EQ(r.size(), 1u);
      EXPECT_EQ(r[0].id, all[i].first) << indexKindName(kind);
    }
    // Saved again (with every removal) and loaded unchanged.
    loaded->save(path, "t");
    auto again = loadIndex(path, "t", now, words, p, o, &reason, &report);
    ASSERT_TRUE(again) << reason;
    EXPECT_EQ(report.added + report.removed, 0);
    // More than half changed: the caller rebuilds.
    const Pyramids few(now.begin(), now.begin() + 1000);
    EXPECT_FALSE(loadIndex(path, "t", few, words, p, o, &reason, &report));
    EXPECT_NE(reason.find("more than half"), std::string::npos) << reason;
    auto opened = openIndex(path, "t", few, words, p, o, &report);
    EXPECT_FALSE(report.loaded);
    EXPECT_EQ(opened->size(), 1000);
  }
}

}  // namespace
}  // namespace shape
