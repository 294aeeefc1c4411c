// The collection under concurrent use, in process (no gRPC, so that ThreadSanitizer sees every
// access: scripts/sanitize.sh tsan runs this test in a -fsanitize=thread build).
//
// For a few seconds two threads ingest small tori, two query (by id and by mesh), one
// deletes and one trains, all on one Collection. Every call must either succeed or fail with
// the one code the moment allows: kNotFound for a shape that was deleted (or never existed),
// kNotTrained before the first vocabulary. Afterwards the database passes SQLite's integrity
// check, holds exactly the shapes ingested and not deleted, and every one of them is served.
//
// SHAPE_CONCURRENCY_SECONDS sets the length of the concurrent phase (default 3 per case).
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <mutex>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "collection/collection.h"
#include "mesh/primitives.h"
#include "test_util.h"
#include "util/error.h"

namespace shape {
namespace {

using Clock = std::chrono::steady_clock;
using test::offBytes;

struct PoolMesh {
  std::string name, bytes;
  int vertices = 0;
};

// Distinct small tori (60 to 216 vertices): no two share their bytes.
std::vector<PoolMesh> torusPool(int n) {
  std::vector<PoolMesh> pool;
  for (int i = 0; i < n; ++i) {
    const int nu = 10 + i % 15, nv = 6 + (i / 15) % 4;
    const double r = 0.30 + 0.01 * (i / 60);
    pool.push_back(
        {"torus-" + std::to_string(i) + ".off", offBytes(torus(1.0, r, nu, nv)), nu * nv});
  }
  return pool;
}

double phaseSeconds() {
  const char* s = std::getenv("SHAPE_CONCURRENCY_SECONDS");
  return s && std::atof(s) > 0 ? std::atof(s) : 3.0;
}

// What the threads share: the ids as the test knows them, the counts, and every call that
// ended in a way it must not.
struct Ledger {
  std::mutex m;
  std::vector<int64_t> live;  // stored and not (being) deleted, in ingest order
  std::set<int64_t> seen;     // every id a non-duplicate ingest returned
  std::set<int64_t> deleted;  // ids handed to remove(), before the call
  int64_t hot_id = 0;         // the mesh both ingest threads send; never deleted
  std::vector<std::pair<int64_t, bool>> hot_results;  // (id, duplicate)
  int ingested = 0, removed = 0, trains = 0, by_id_ok = 0, by_mesh_ok = 0, not_trained = 0,
      not_found = 0;
  std::vector<std::string> problems;

  void problem(const std::string& what) {
    std::lock_guard<std::mutex> lock(m);
    if (problems.size() < 50) problems.push_back(what);
  }
};

std::string describe(const Error& e) {
  return std::string(errorCodeName(e.code())) + ": " + e.what();
}

// Matches of a query: at most k, none the query itself, ascending distance, finite.
void checkMatches(const QueryResult& r, int k, int64_t self, const std::string& what,
                  Ledger& ledger) {
  if (static_cast<int>(r.matches.size()) > k)
    ledger.problem(what + ": " + std::to_string(r.matches.size()) +
                   " matches for k = " + std::to_string(k));
  for (size_t i = 0; i < r.matches.size(); ++i) {
    const QueryMatch& m = r.matches[i];
    if (m.id == self) ledger.problem(what + ": the query shape is among its own matches");
    if (!std::isfinite(m.distance) || m.distance < 0)
      ledger.problem(what + ": distance " + std::to_string(m.distance));
    if (i > 0 && m.distance < r.matches[i - 1].distance)
      ledger.problem(what + ": matches not sorted by distance");
  }
}

struct Case {
  const char* name;
  IndexKind kind;
  int candidates;  // small with the FLANN tree, so that queries search it
};

// Names the case in test listings (instead of its bytes).
void PrintTo(const Case& c, std::ostream* os) { *os << c.name; }

class Concurrency : public ::testing::TestWithParam<Case> {};

TEST_P(Concurrency, IngestQueryDeleteAndTrainAtOnce) {
  const Case c = GetParam();
  test::TempDir dir(std::string("concurrency-") + c.name);
  const std::string db = dir.file("shapes.db");
  CollectionOptions options;
  options.index.kind = c.kind;
  options.candidates = c.candidates;
  // A search scores at least 3 × the diffusion's pool; 40 keeps that at 20 × (kTopK + 1) = 120,
  // so the FLANN case's queries search the tree once more than 120 shapes are live.
  options.pipeline.diffusion.pool = 40;
  const std::vector<PoolMesh> pool = torusPool(400);
  const std::string hot = offBytes(torus(1.0, 0.42, 13, 7));
  const std::string probe = offBytes(torus(1.0, 0.38, 17, 8));
  constexpr int kTopK = 5;
  constexpr int64_t kNeverId = int64_t{1} << 40;
  // The delete thread leaves at least this many shapes: more than `candidates` of the FLANN
  // case, so that its queries search the index.
  constexpr int kKeepLive = 12;

  std::vector<int64_t> final_ids;
  {
    Collection collection(db, options);
    Ledger ledger;
    std::atomic<bool> trained{false};
    const Clock::time_point deadline =
        Clock::now() + std::chrono::milliseconds(static_cast<int>(phaseSeconds() * 1000));
    // Each thread goes on past the deadline until it has done its share (so that a slow,
    // sanitized build still overlaps every kind of call), but never past this.
    const Clock::time_point hard_stop = deadline + std::chrono::seconds(120);
    auto running = [&](bool share_done) {
      const Clock::time_point now = Clock::now();
      return now < hard_stop && (now < deadline || !share_done);
    };
    std::atomic<int> ingest_threads_done{0};

    auto ingester = [&](int t) {
      int mine = 0;
      for (size_t i = t, round = 0; i < pool.size() && running(mine >= 6); i += 2, ++round) {
        if (round % 7 == 0) {  // the same bytes from both threads: one stored copy
          try {
            const IngestResult r = collection.ingest({"hot.off", "", "hot", {}, hot, {}});
            std::lock_guard<std::mutex> lock(ledger.m);
            ledger.hot_results.emplace_back(r.id, r.duplicate);
            if (!r.duplicate) {
              ledger.hot_id = r.id;
              ledger.live.push_back(r.id);
              ledger.seen.insert(r.id);
              ++ledger.ingested;
            }
          } catch (const Error& e) {
            ledger.problem("ingest of the shared mesh: " + describe(e));
          }
        }
        const PoolMesh& p = pool[i];
        try {
          const IngestResult r =
              collection.ingest({p.name, "", "torus", {{"i", p.name}}, p.bytes, {}});
          std::lock_guard<std::mutex> lock(ledger.m);
          if (r.duplicate)
            ledger.problems.push_back(p.name + ": reported as a duplicate of " +
                                      std::to_string(r.id));
          else if (!ledger.seen.insert(r.id).second)
            ledger.problems.push_back(p.name + ": got id " + std::to_string(r.id) +
                                      ", already given to another shape");
          if (r.vertices != p.vertices)
            ledger.problems.push_back(p.name + ": " + std::to_string(r.vertices) +
                                      " vertices stored, " + std::to_string(p.vertices) + " sent");
          if (!r.duplicate) {
            ledger.live.push_back(r.id);
            ++ledger.ingested;
            ++mine;
          }
        } catch (const Error& e) {
          ledger.problem("ingest " + p.name + ": " + describe(e));
        }
      }
      if (mine < 6)
        ledger.problem("ingest thread " + std::to_string(t) + " stored only " +
                       std::to_string(mine) + " shapes");
      ++ingest_threads_done;
    };

    auto querier = [&](int t) {
      std::mt19937 rng(100 + t);
      bool id_ok = false, mesh_ok = false;
      for (int round = 0; running(id_ok && mesh_ok); ++round) {
        const bool before_training = !trained;
        // Before the first vocabulary every answer is a refusal: no need to spin on it.
        if (before_training) std::this_thread::sleep_for(std::chrono::milliseconds(2));
        if (round % 4 == 3) {
          try {
            const QueryResult r = collection.queryByMesh(probe, "off", kTopK);
            checkMatches(r, kTopK, 0, "query by mesh", ledger);
            if (r.matches.empty()) ledger.problem("query by mesh: no matches");
            mesh_ok = true;
            std::lock_guard<std::mutex> lock(ledger.m);
            ++ledger.by_mesh_ok;
          } catch (const Error& e) {
            if (e.code() == ErrorCode::kNotTrained && before_training) {
              std::lock_guard<std::mutex> lock(ledger.m);
              ++ledger.not_trained;
            } else {
              ledger.problem("query by mesh: " + describe(e));
            }
          }
          continue;
        }
        int64_t id = kNeverId;
        {
          std::lock_guard<std::mutex> lock(ledger.m);
          // Mostly a stored shape, sometimes any id ever given (perhaps deleted since),
          // now and then one that never was.
          if (round % 4 != 2 && !ledger.live.empty()) {
            id = ledger.live[std::uniform_int_distribution<size_t>(0, ledger.live.size() - 1)(rng)];
          } else if (round % 16 != 6 && !ledger.seen.empty()) {
            auto it = ledger.seen.begin();
            std::advance(it, std::uniform_int_distribution<size_t>(0, ledger.seen.size() - 1)(rng));
            id = *it;
          }
        }
        const std::string what = "query by id " + std::to_string(id);
        try {
          const QueryResult r = collection.queryById(id, kTopK);
          if (id == kNeverId) ledger.problem(what + ": succeeded for an id never given");
          checkMatches(r, kTopK, id, what, ledger);
          id_ok = true;
          std::lock_guard<std::mutex> lock(ledger.m);
          ++ledger.by_id_ok;
        } catch (const Error& e) {
          std::lock_guard<std::mutex> lock(ledger.m);
          if (e.code() == ErrorCode::kNotFound && (id == kNeverId || ledger.deleted.count(id)))
            ++ledger.not_found;
          else if (e.code() == ErrorCode::kNotTrained && before_training)
            ++ledger.not_trained;
          else if (ledger.problems.size() < 50)
            ledger.problems.push_back(what + ": " + describe(e));
        }
      }
      if (!id_ok || !mesh_ok)
        ledger.problem("query thread " + std::to_string(t) + ": no successful query by " +
                       (id_ok ? "mesh" : "id"));
    };

    auto deleter = [&] {
      std::mt19937 rng(7);
      int mine = 0;
      for (int round = 0; running(mine >= 2); ++round) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        if (round % 5 == 4) {
          try {
            collection.remove(kNeverId);
            ledger.problem("delete of an id never given succeeded");
          } catch (const Error& e) {
            if (e.code() != ErrorCode::kNotFound)
              ledger.problem("delete of an id never given: " + describe(e));
          }
          continue;
        }
        int64_t id = 0;
        {
          std::lock_guard<std::mutex> lock(ledger.m);
          if (static_cast<int>(ledger.live.size()) <= kKeepLive) continue;
          size_t at = std::uniform_int_distribution<size_t>(0, ledger.live.size() - 1)(rng);
          if (ledger.live[at] == ledger.hot_id) at = (at + 1) % ledger.live.size();
          id = ledger.live[at];
          ledger.live.erase(ledger.live.begin() + static_cast<long>(at));
          ledger.deleted.insert(id);
        }
        try {
          collection.remove(id);
          ++mine;
          std::lock_guard<std::mutex> lock(ledger.m);
          ++ledger.removed;
        } catch (const Error& e) {
          ledger.problem("delete " + std::to_string(id) + ": " + describe(e));
        }
      }
      if (mine < 2) ledger.problem("the delete thread deleted " + std::to_string(mine) + " shapes");
    };

    auto trainer = [&] {
      int mine = 0;
      // The first vocabulary needs shapes: wait for a few (no other call empties the store).
      while (Clock::now() < hard_stop) {
        {
          std::lock_guard<std::mutex> lock(ledger.m);
          if (ledger.ingested >= kKeepLive || ingest_threads_done == 2) break;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
      }
      for (unsigned round = 1; running(mine >= 2); ++round) {
        TrainParams params;
        params.vocabulary_size = 8;
        params.seed = round;
        try {
          const VocabularyRecord v = collection.train(params);
          if (!v.active || v.id <= 0) ledger.problem("train returned an inactive vocabulary");
          trained = true;
          ++mine;
          std::lock_guard<std::mutex> lock(ledger.m);
          ++ledger.trains;
        } catch (const Error& e) {
          ledger.problem("train: " + describe(e));
        }
        // Training holds the write lock throughout: a pause lets ingests and deletes in.
        std::this_thread::sleep_for(std::chrono::milliseconds(150));
      }
      if (mine < 2) ledger.problem("trained " + std::to_string(mine) + " vocabularies");
    };

    const Clock::time_point start = Clock::now();
    std::vector<std::thread> threads;
    threads.emplace_back(ingester, 0);
    threads.emplace_back(ingester, 1);
    threads.emplace_back(querier, 0);
    threads.emplace_back(querier, 1);
    threads.emplace_back(deleter);
    threads.emplace_back(trainer);
    for (std::thread& t : threads) t.join();
    const double seconds = std::chrono::duration<double>(Clock::now() - start).count();

    std::cout << c.name << ": " << seconds << " s, " << ledger.ingested << " ingested, "
              << ledger.removed << " deleted, " << ledger.trains << " vocabularies, "
              << ledger.by_id_ok << " + " << ledger.by_mesh_ok << " queries by id + mesh, "
              << ledger.not_found << " not found, " << ledger.not_trained << " not trained\n";
    for (const std::string& p : ledger.problems) ADD_FAILURE() << p;
    EXPECT_LT(Clock::now(), hard_stop) << "the threads ran into the hard stop";

    // One stored copy of the shared mesh, whoever sent it first.
    int stored_hot = 0;
    for (const auto& [id, duplicate] : ledger.hot_results) {
      EXPECT_EQ(id, ledger.hot_id);
      stored_hot += duplicate ? 0 : 1;
    }
    EXPECT_EQ(stored_hot, 1);

    // The database: intact, exactly the shapes ingested and not deleted.
    Store store(db);  // a second connection to the same database
    EXPECT_EQ(store.integrityCheck(), "ok");
    EXPECT_EQ(store.countShapes(), ledger.ingested - ledger.removed);
    std::vector<int64_t> expected = ledger.live;
    std::sort(expected.begin(), expected.end());
    std::vector<int64_t> stored;
    for (const ShapeRecord& r : store.catalog()) stored.push_back(r.id);
    EXPECT_EQ(stored, expected);

    // The served state agrees: every remaining shape has a histogram and is answered with
    // remaining shapes only.
    const CollectionStats stats = collection.stats();
    ASSERT_TRUE(stats.active.has_value());
    EXPECT_EQ(stats.active->histograms, static_cast<int>(expected.size()));
    const std::set<int64_t> remaining(expected.begin(), expected.end());
    const int want = std::min<int>(kTopK, static_cast<int>(expected.size()) - 1);
    for (int64_t id : expected) {
      EXPECT_TRUE(collection.hasHistogram(id)) << id;
      try {
        const QueryResult r = collection.queryById(id, kTopK);
        EXPECT_EQ(static_cast<int>(r.matches.size()), want) << id;
        for (size_t i = 0; i < r.matches.size(); ++i) {
          EXPECT_TRUE(remaining.count(r.matches[i].id)) << id << " matched " << r.matches[i].id;
          EXPECT_NE(r.matches[i].id, id);
          if (i > 0) {
            EXPECT_LE(r.matches[i - 1].distance, r.matches[i].distance) << id;
          }
        }
        if (final_ids.empty())
          for (const QueryMatch& m : r.matches) final_ids.push_back(m.id);
      } catch (const Error& e) {
        ADD_FAILURE() << "query by id " << id << " after the run: " << describe(e);
      }
    }
    if (!expected.empty()) final_ids.insert(final_ids.begin(), expected.front());
  }

  // Reopened (the index file saved on close, or rebuilt), the first shape gets the same answer.
  ASSERT_FALSE(final_ids.empty());
  Collection reopened(db, options);
  const QueryResult r = reopened.queryById(final_ids.front(), kTopK);
  std::vector<int64_t> ids;
  for (const QueryMatch& m : r.matches) ids.push_back(m.id);
  EXPECT_EQ(ids, std::vector<int64_t>(final_ids.begin() + 1, final_ids.end()));
}

INSTANTIATE_TEST_SUITE_P(Index, Concurrency,
                         ::testing::Values(Case{"exact", IndexKind::kExact, 200},
                                           Case{"kmeans", IndexKind::kKMeans, 8}),
                         [](const ::testing::TestParamInfo<Case>& info) {
                           return std::string(info.param.name);
                         });

}  // namespace
}  // namespace shape
