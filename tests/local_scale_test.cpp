// Local scaling (retrieval/local_scale.h): the scaled distance, the scales of a matrix, the
// service's incrementally kept nearest-others lists against a fresh computation, and the
// collection's lists across ingests, deletes and a restart.
#include "retrieval/local_scale.h"

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "collection/collection.h"
#include "index/index.h"
#include "mesh/primitives.h"
#include "test_util.h"

namespace shape {
namespace {

namespace fs = std::filesystem;

TEST(LocalScale, ScaledDistanceIsTheHistogramPartInBothScalesUnitsPlusTheSpectrum) {
  EXPECT_DOUBLE_EQ(locallyScaled(2.0, 0.5, 1.0, 4.0, 3.0), 2.0 * 3.0 / 2.0 + 0.5);
  // A missing scale counts as the mean; a negative histogram part (rounding) as 0.
  EXPECT_DOUBLE_EQ(locallyScaled(2.0, 0.0, 0.0, 4.0, 4.0), 2.0);
  EXPECT_DOUBLE_EQ(locallyScaled(-1e-15, 0.25, 1.0, 1.0, 1.0), 0.25);
  std::vector<double> v{5, 1, 4, 2, 3};
  EXPECT_EQ(kthSmallest(v, 2), 2);
  EXPECT_EQ(kthSmallest(v, 9), 5);  // fewer than k: the largest
  std::vector<double> none;
  EXPECT_EQ(kthSmallest(none, 3), 0);
  Eigen::VectorXd scales(3);
  scales << 2, 0, 4;
  EXPECT_DOUBLE_EQ(meanScale(scales), 3);
}

// histogramBound: a histogram part above it always scales past the bound, and one just
// inside the bound's own histogram part stays within it (the margin is small).
TEST(LocalScale, AHistogramPartAboveItsBoundScalesPastTheBound) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0.01, 3);
  int inside = 0;
  for (int t = 0; t < 20000; ++t) {
    const double sa = t % 7 ? u(rng) : 0, sb = u(rng), mean = u(rng), spectrum = u(rng);
    const double bound = spectrum + (t % 5 ? u(rng) : 1e-13 * spectrum);
    const double hb = histogramBound(bound, spectrum, sa, sb, mean);
    ASSERT_GE(hb, 0);
    const double above = std::nextafter(hb, 1e300);
    EXPECT_GT(locallyScaled(above, spectrum, sa, sb, mean), bound) << t;
    EXPECT_GT(locallyScaled(hb * 2, spectrum, sa, sb, mean), bound) << t;
    // The exact histogram part that reaches the bound is within the margin of it.
    const double a = sa > 0 ? sa : mean;
    const double exact = (bound - spectrum) * std::sqrt(a * sb) / mean;
    EXPECT_LE(exact, hb) << t;
    EXPECT_LE(hb - exact, 1e-8 * (1 + bound) * std::sqrt(a * sb) / mean) << t;
    inside += locallyScaled(exact * (1 - 1e-6), spectrum, sa, sb, mean) <= bound;
  }
  EXPECT_GT(inside, 19000);
  EXPECT_EQ(histogramBound(1.0, 2.0, 1, 1, 1), -1);  // the spectrum part alone is past it
  EXPECT_EQ(histogramBound(std::numeric_limits<double>::infinity(), 2.0, 1, 1, 1),
            std::numeric_limits<double>::infinity());
}

// Points on a line: a dense class A and a sparse class B. B's query at 1.5 is nearer A's edge
// (1.2) than its own class (1.5), but in units of each shape's distance to its 2nd nearest,
// B's member at 3.0 comes first.
TEST(LocalScale, ADenseClassNoLongerCrowdsTheNearestOfASparseOnesMember) {
  const std::vector<double> x{0.0, 0.1, 0.2, 0.3, 1.5, 3.0, 4.5};
  const int N = static_cast<int>(x.size());
  Eigen::MatrixXd H(N, N), S = Eigen::MatrixXd::Zero(N, N);
  for (int i = 0; i < N; ++i)
    for (int j = 0; j < N; ++j) H(i, j) = std::abs(x[i] - x[j]);
  const Eigen::VectorXd scales = localScales(H, 2);
  EXPECT_NEAR(scales[4], 1.3, 1e-12);  // 1.5: 2nd nearest is 0.2
  EXPECT_NEAR(scales[3], 0.2, 1e-12);  // 0.3: 2nd nearest is 0.1
  EXPECT_NEAR(scales[5], 1.5, 1e-12);
  auto nearest = [&](const Eigen::MatrixXd& D, int q) {
    int best = -1;
    for (int j = 0; j < N; ++j)
      if (j != q && (best < 0 || D(q, j) < D(q, best))) best = j;
    return best;
  };
  EXPECT_EQ(nearest(H + S, 4), 3);
  const Eigen::MatrixXd D = locallyScaledMatrix(H, S, 2);
  EXPECT_EQ(nearest(D, 4), 5);
  EXPECT_NEAR(D(4, 5), 1.5 * meanScale(scales) / std::sqrt(1.3 * 1.5), 1e-12);
  EXPECT_TRUE(locallyScaledMatrix(H, S, 0).isApprox(H + S));
}

// Shapes arrive one by one (each with its exact distances to those present) and some leave,
// then more arrive and more leave; after every step each shape's scale and the mean are those
// of localScales() over the shapes present, and every list is its shape's true nearest as far
// as it goes. Returns how many lists erase() sent back to be searched again.
int insertAndErase(int capacity) {
  const int N = 40, k = 5;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<Eigen::Vector3d> p(N);
  for (auto& v : p) v = Eigen::Vector3d(u(rng), u(rng), 3 * u(rng) * u(rng));
  auto dist = [&](int a, int b) { return (p[a] - p[b]).norm(); };
  std::vector<int> present;
  NeighbourScales scales(k, capacity);
  EXPECT_EQ(scales.capacity(), std::max(k, capacity));
  auto scoredFor = [&](int id) {
    Neighbours scored;
    for (int other : present)
      if (other != id) scored.emplace_back(other, dist(id, other));
    return scored;
  };
  auto check = [&](const std::string& when) {
    const int n = static_cast<int>(present.size());
    Eigen::MatrixXd H(n, n);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) H(i, j) = dist(present[i], present[j]);
    const Eigen::VectorXd fresh = localScales(H, k);
    for (int i = 0; i < n; ++i) {
      ASSERT_NEAR(scales.scale(present[i]), fresh[i], 1e-12) << when << ", shape " << present[i];
      Neighbours exact = scoredFor(present[i]);
      std::sort(exact.begin(), exact.end(), [](const auto& a, const auto& b) {
        return a.second < b.second || (a.second == b.second && a.first < b.first);
      });
      const Neighbours& list = scales.list(present[i]);
      ASSERT_LE(list.size(), static_cast<size_t>(scales.capacity())) << when;
      ASSERT_GE(list.size(), std::min(exact.size(), static_cast<size_t>(k))) << when;
      ASSERT_EQ(scales.nearestCount(present[i]), std::min(list.size(), static_cast<size_t>(k)));
      for (size_t r = 0; r < list.size(); ++r)
        ASSERT_EQ(list[r].first, exact[r].first)
            << when << ", shape " << present[i] << " rank " << r;
    }
    if (n > 1) {
      ASSERT_NEAR(scales.mean(), meanScale(fresh), 1e-12) << when;
    }
  };
  int searches = 0;
  auto insert = [&](int i) {
    const std::vector<int64_t> changed = scales.insert(i, scoredFor(i));
    EXPECT_EQ(changed.front(), i);
    present.push_back(i);
    check("after inserting " + std::to_string(i));
  };
  auto erase = [&](int gone) {
    present.erase(std::find(present.begin(), present.end(), gone));
    // erase names exactly the shapes whose lists held it, in increasing id, and those of
    // them left short of k.
    std::vector<int64_t> holders, short_of_k;
    for (int a : present) {
      const Neighbours& l = scales.list(a);
      if (std::any_of(l.begin(), l.end(), [&](const auto& e) { return e.first == gone; })) {
        holders.push_back(a);
        if (static_cast<int>(l.size()) - 1 < k) short_of_k.push_back(a);
      }
    }
    std::sort(holders.begin(), holders.end());
    std::sort(short_of_k.begin(), short_of_k.end());
    std::vector<int64_t> to_search;
    const std::vector<int64_t> affected = scales.erase(gone, &to_search);
    EXPECT_EQ(affected, holders) << "erasing " << gone;
    EXPECT_EQ(to_search, short_of_k) << "erasing " << gone;
    for (int64_t a : affected)
      for (const auto& e : scales.list(a)) EXPECT_NE(e.first, gone) << a;
    for (int64_t a : to_search) scales.set(a, scoredFor(static_cast<int>(a)));
    searches += static_cast<int>(to_search.size());
    EXPECT_FALSE(scales.has(gone));
    check("after erasing " + std::to_string(gone));
  };
  for (int i = 0; i < 30; ++i) insert(i);
  for (int gone : {3, 17, 18, 0, 25, 11, 7, 21}) erase(gone);
  for (int i = 30; i < N; ++i) insert(i);
  for (int gone : {39, 1, 2, 33, 12, 13, 29, 5, 6, 8}) erase(gone);
  return searches;
}

TEST(NeighbourScales, InsertsAndErasuresKeepTheScalesOfAFreshComputation) {
  const int searches = insertAndErase(5);  // lists of k: every holder is searched again
  EXPECT_GT(searches, 0);
}

// Lists of 2k keep the same scales, and a delete sends far fewer of them back to be searched.
TEST(NeighbourScales, ListsLongerThanKKeepTheScalesWithFewerSearches) {
  const int of_k = insertAndErase(5), of_2k = insertAndErase(10);
  EXPECT_LT(2 * of_2k, of_k) << of_2k << " searches with lists of 2k, " << of_k << " of k";
}

int countNullLists(const std::string& db) {
  sqlite3* h = nullptr;
  EXPECT_EQ(sqlite3_open(db.c_str(), &h), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  sqlite3_prepare_v2(h, "SELECT COUNT(*) FROM histograms WHERE neighbours IS NULL", -1, &st,
                     nullptr);
  int n = -1;
  if (sqlite3_step(st) == SQLITE_ROW) n = sqlite3_column_int(st, 0);
  sqlite3_finalize(st);
  sqlite3_close(h);
  return n;
}

void clearLists(const std::string& db) {
  sqlite3* h = nullptr;
  ASSERT_EQ(sqlite3_open(db.c_str(), &h), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(h, "UPDATE histograms SET neighbours = NULL", nullptr, nullptr, nullptr),
            SQLITE_OK);
  sqlite3_close(h);
}

std::vector<std::pair<int64_t, double>> ranking(Collection& c, int64_t id) {
  std::vector<std::pair<int64_t, double>> out;
  for (const QueryMatch& m : c.queryById(id, 12).matches) out.emplace_back(m.id, m.distance);
  return out;
}

// Shapes ingested after training and shapes deleted update the stored lists so that every
// query ranks as in a collection whose lists are all computed afresh; a restart reads the
// lists back instead of computing them.
// Stores the i-th torus of tube radius r (10 + i % 5 by 6 + i % 3 vertices); returns its id.
int64_t ingestTorus(Collection& c, int i, double r) {
  IngestInput in;
  in.name = "torus-" + std::to_string(i) + ".off";
  in.bytes = test::offBytes(torus(1.0, r, 10 + i % 5, 6 + i % 3));
  return c.ingest(in).id;
}

TEST(Collection, LocalScalesAfterIngestsAndDeletesEqualAFreshComputation) {
  const fs::path dir = fs::temp_directory_path() / ("local-scale-test-" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string db = (dir / "a.db").string(), fresh = (dir / "fresh.db").string();
  CollectionOptions options;
  options.pipeline.local_scale = 4;
  options.pipeline.vocabulary.size = 8;
  options.pipeline.vocabulary.restarts = 1;
  std::vector<int64_t> ids;
  auto ingest = [&](Collection& c, int i) {
    ids.push_back(ingestTorus(c, i, 0.25 + 0.02 * (i % 7)));
  };
  std::vector<std::vector<std::pair<int64_t, double>>> before;
  {
    Collection c(db, options);
    for (int i = 0; i < 12; ++i) ingest(c, i);
    c.train({});
    for (int i = 12; i < 20; ++i) ingest(c, i);
    c.remove(ids[2]);
    c.remove(ids[13]);
    ids.erase(ids.begin() + 13);
    ids.erase(ids.begin() + 2);
    // Lists keep 2k = 8 of 17 others; removing 6 more (8 of 20 in all) leaves some lists
    // merely shorter and takes others below k, which are searched again.
    for (size_t at : {15, 11, 8, 5, 3, 0}) {
      c.remove(ids[at]);
      ids.erase(ids.begin() + static_cast<long>(at));
    }
    for (int64_t id : ids) before.push_back(ranking(c, id));
  }
  EXPECT_EQ(countNullLists(db), 0);
  for (const char* suffix : {"", "-wal", "-shm"})
    if (fs::exists(db + suffix)) fs::copy_file(db + suffix, fresh + suffix);
  clearLists(fresh);
  {
    Collection restarted(db, options);
    Collection recomputed(fresh, options);
    EXPECT_EQ(countNullLists(fresh), 0);  // computed and stored at open
    for (size_t i = 0; i < ids.size(); ++i) {
      const auto a = ranking(restarted, ids[i]), b = ranking(recomputed, ids[i]);
      ASSERT_EQ(a.size(), before[i].size());
      ASSERT_EQ(b.size(), before[i].size());
      for (size_t r = 0; r < a.size(); ++r) {
        EXPECT_EQ(a[r].first, before[i][r].first) << "query " << ids[i] << " rank " << r;
        EXPECT_EQ(b[r].first, before[i][r].first) << "query " << ids[i] << " rank " << r;
        EXPECT_NEAR(b[r].second, before[i][r].second, 1e-9 * (1 + before[i][r].second));
      }
    }
  }
  // Local scaling changes the ranking of these tori (else the test above shows nothing).
  CollectionOptions plain = options;
  plain.pipeline.local_scale = 0;
  bool differs = false;
  {
    Collection c(db, plain);
    for (size_t i = 0; i < ids.size(); ++i) {
      const auto a = ranking(c, ids[i]);
      for (size_t r = 0; r < a.size() && r < before[i].size(); ++r)
        differs = differs || a[r].first != before[i][r].first;
    }
  }
  EXPECT_TRUE(differs);
  fs::remove_all(dir);
}

// Above the exact-search threshold an approximate search scores max(candidates, 20 × (top_k
// + 1), 2 × the diffusion's pool) shapes; a collection no larger than that is scored whole.
// 50 tori with a pool of 30 (so 60 to score) are scored whole with diffusion, and through
// the tree (at most 40 proposed) without it.
TEST(Collection, AnApproximateSearchScoresTwiceTheDiffusionsPool) {
  test::TempDir dir("scored");
  const std::string db = dir.file("a.db");
  CollectionOptions options;
  options.index.kind = IndexKind::kKMeans;
  options.candidates = 1;
  options.pipeline.local_scale = 0;       // no neighbour-graph walk: only the search scores
  options.pipeline.pyramid.spectrum = 0;  // no global channels, so no probe beside the tree
  options.pipeline.pyramid.geodesic = 0;
  options.pipeline.vocabulary.size = 8;
  options.pipeline.vocabulary.restarts = 1;
  options.pipeline.diffusion = DiffusionOptions{2, 0.7, 30};
  constexpr int kShapes = 50;
  std::vector<int64_t> ids;
  {
    Collection c(db, options);
    for (int i = 0; i < kShapes; ++i) ids.push_back(ingestTorus(c, i, 0.22 + 0.004 * i));
    c.train({});
    EXPECT_EQ(c.queryById(ids[0], 1).candidates, kShapes - 1);
  }
  CollectionOptions plain = options;
  plain.pipeline.diffusion.neighbours = 0;
  {
    Collection c(db, plain);
    const QueryResult r = c.queryById(ids[0], 1);
    EXPECT_GT(r.candidates, 0);
    EXPECT_LE(r.candidates, 40);
  }
}

// With local scaling, an approximate search also scores the stored nearest others of its
// nearest max(k, diffusion pool) candidates (at most as many more as the tree proposed), so the
// diffusion's graph is nearly the one an exact search builds. 300 tori, 80 proposed by the
// tree and a wide diffusion (α 0.9): recall@3 at least 0.99 against exact ranking (walking
// the k nearest only, 176 of 180), and most queries score shapes the tree did not propose.
TEST(Collection, AnApproximateSearchWalksTheDiffusionPoolsNeighbours) {
  test::TempDir dir("walked");
  const std::string db = dir.file("a.db");
  CollectionOptions options;
  options.index.kind = IndexKind::kKMeans;
  options.candidates = 1;
  options.pipeline.local_scale = 4;
  options.pipeline.pyramid.spectrum = 0;  // no probe: only the tree and the walk score
  options.pipeline.pyramid.geodesic = 0;
  options.pipeline.vocabulary.size = 8;
  options.pipeline.vocabulary.restarts = 1;
  options.pipeline.diffusion = DiffusionOptions{5, 0.9, 40};
  constexpr int kShapes = 300, kSearched = 80;  // max(1, 20 × (3 + 1), 2 × 40)
  std::vector<int64_t> ids;
  Collection c(db, options);
  for (int i = 0; i < kShapes; ++i)
    ids.push_back(ingestTorus(c, i, 0.15 + 0.001 * i + 0.05 * (i % 3)));
  c.train({});
  int walked = 0, hits = 0, all = 0;
  for (int q = 0; q < kShapes; q += 5) {
    const QueryResult fast = c.queryById(ids[q], 3), exact = c.queryById(ids[q], 3, true);
    EXPECT_EQ(exact.candidates, kShapes - 1);
    EXPECT_LE(fast.candidates, 2 * kSearched) << "query " << q;
    walked += fast.candidates > kSearched;
    std::set<int64_t> got;
    for (const QueryMatch& m : fast.matches) got.insert(m.id);
    for (const QueryMatch& m : exact.matches) hits += static_cast<int>(got.count(m.id));
    all += static_cast<int>(exact.matches.size());
  }
  EXPECT_GE(hits, all - all / 100);
  EXPECT_GT(2 * walked, kShapes / 5);
}

}  // namespace
}  // namespace shape
