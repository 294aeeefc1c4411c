// Restarts: the saved index is brought up to date on open instead of rebuilt, whatever
// happened since it was saved (deletes, a kill -9 at any moment, saves cut short), and queries
// keep being served while a vocabulary is retrained.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "collection/collection.h"
#include "mesh/primitives.h"
#include "process_util.h"
#include "test_util.h"
#include "util/error.h"

namespace shape {
namespace {

// The options restart_worker uses: a k-means tree even for a few shapes, so the saved
// structure is what serves, and few candidates, so queries go through it.
CollectionOptions kmeansOptions() {
  CollectionOptions o;
  o.index.kind = IndexKind::kKMeans;
  o.index.branching = 4;
  o.candidates = 10;
  return o;
}

std::string torusMesh(int i) {
  return test::offBytes(torus(1.0, 0.3 + 0.002 * i, 10 + i % 11, 6 + i / 11));
}

// A collection of n tori with a trained vocabulary, closed (the index file saved).
void makeCollection(const std::string& db, int n) {
  Collection c(db, kmeansOptions());
  for (int i = 0; i < n; ++i) {
    IngestInput in;
    in.name = "t" + std::to_string(i) + ".off";
    in.label = i % 2 ? "odd" : "even";
    in.bytes = torusMesh(i);
    c.ingest(in);
  }
  TrainParams p;
  p.vocabulary_size = 8;
  c.train(p);
}

// Every served answer of the collection against exact ranking, and the index against the
// store: the same shapes, and top-1 through the k-means tree equal to exact (with at most a
// few hundred points FLANN's 1024 checks visit every leaf, so they differ only if the tree
// lacks a shape or holds a deleted one).
void expectIndexMatchesStore(Collection& c, Store& store, const std::set<int64_t>& must_live,
                             const std::set<int64_t>& must_be_gone) {
  const auto active = store.activeVocabulary();
  ASSERT_TRUE(active);
  std::set<int64_t> stored;
  for (const auto& [id, h] : store.histograms(active->id)) stored.insert(id);
  EXPECT_EQ(c.stats().indexed, static_cast<int64_t>(stored.size()));
  for (int64_t id : stored) EXPECT_TRUE(c.hasHistogram(id)) << id;
  for (int64_t id : must_live)
    EXPECT_TRUE(stored.count(id)) << "acknowledged shape " << id << " lost";
  for (int64_t id : must_be_gone) {
    EXPECT_FALSE(stored.count(id)) << "deleted shape " << id << " is back";
    EXPECT_FALSE(c.hasHistogram(id)) << id;
  }
  for (int64_t id : stored) {
    const QueryResult fast = c.queryById(id, 1), exact = c.queryById(id, 1, true);
    ASSERT_EQ(fast.matches.size(), 1u);
    ASSERT_EQ(exact.matches.size(), 1u);
    EXPECT_EQ(fast.matches[0].id, exact.matches[0].id) << "query by " << id;
    EXPECT_TRUE(stored.count(fast.matches[0].id)) << fast.matches[0].id;
  }
}

TEST(Restart, DeletesAndInsertsAreAppliedToTheSavedIndex) {
  test::TempDir dir("restart");
  const std::string db = dir.file("r.db");
  makeCollection(db, 60);
  std::set<int64_t> deleted, added;
  {
    Collection c(db, kmeansOptions());
    EXPECT_EQ(c.stats().index_opened.rfind("loaded the saved index of 60 shapes, +0 -0", 0), 0u)
        << c.stats().index_opened;
    for (int64_t id : {3, 17, 40}) {
      c.remove(id);
      deleted.insert(id);
    }
    for (int i = 100; i < 104; ++i) {
      IngestInput in;
      in.name = "n" + std::to_string(i) + ".off";
      in.bytes = torusMesh(i);
      added.insert(c.ingest(in).id);
    }
  }  // a clean close saves the index with its removed points
  {
    Collection c(db, kmeansOptions());
    EXPECT_EQ(c.stats().index_opened.rfind("loaded the saved index of 61 shapes, +0 -0", 0), 0u)
        << c.stats().index_opened;
    Store store(db);
    expectIndexMatchesStore(c, store, added, deleted);
  }
  // Changes behind the collection's back (as a kill -9 leaves them: committed, not in the
  // file) are found by comparing the file with the store.
  {
    Store store(db);
    store.deleteShape(5);
    store.deleteShape(*added.begin());
    deleted.insert({5, *added.begin()});
    added.erase(added.begin());
  }
  Collection c(db, kmeansOptions());
  EXPECT_EQ(c.stats().index_opened.rfind("loaded the saved index of 61 shapes, +0 -2", 0), 0u)
      << c.stats().index_opened;
  Store store(db);
  expectIndexMatchesStore(c, store, added, deleted);
}

TEST(Restart, AFileForAnotherDatabaseOrWithMostShapesChangedIsRebuilt) {
  test::TempDir dir("restart-other");
  makeCollection(dir.file("a.db"), 30);
  makeCollection(dir.file("b.db"), 30);
  std::filesystem::copy_file(dir.file("a.db.index"), dir.file("b.db.index"),
                             std::filesystem::copy_options::overwrite_existing);
  {
    Collection c(dir.file("b.db"), kmeansOptions());
    EXPECT_NE(c.stats().index_opened.find("built (index file: stale"), std::string::npos)
        << c.stats().index_opened;
  }
  {
    Store store(dir.file("a.db"));
    for (int64_t id = 1; id <= 16; ++id) store.deleteShape(id);
  }
  Collection c(dir.file("a.db"), kmeansOptions());
  EXPECT_NE(c.stats().index_opened.find("more than half"), std::string::npos)
      << c.stats().index_opened;
  EXPECT_EQ(c.stats().indexed, 14);
}

// The worker's log: what was acknowledged, and the call in flight when it was killed.
struct WorkerLog {
  std::set<int64_t> inserted, deleted;
  std::set<int64_t> pending_delete;
};

WorkerLog readLog(const std::string& path) {
  WorkerLog log;
  std::ifstream in(path);
  std::string op;
  std::string arg;
  while (in >> op >> arg) {
    if (op == "I") {
      log.inserted.insert(std::stoll(arg));
    } else if (op == "d") {
      log.pending_delete.insert(std::stoll(arg));
    } else if (op == "D") {
      log.pending_delete.erase(std::stoll(arg));
      log.deleted.insert(std::stoll(arg));
    }
  }
  return log;
}

// Starts restart_worker on `db` with stdout to `log`, kills it with SIGKILL after `ms`.
void runAndKill(const std::string& db, unsigned seed, int ms, const std::string& log) {
  const pid_t pid =
      test::spawnLogged({RESTART_WORKER_BINARY, db, std::to_string(seed)}, log + ".err", log);
  ASSERT_GT(pid, 0) << "cannot start " << RESTART_WORKER_BINARY;
  std::this_thread::sleep_for(std::chrono::milliseconds(ms));
  ::kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the worker ended by itself: " << test::readAll(log + ".err");
}

TEST(Restart, KillNineAtAnyMomentLosesAndResurrectsNothingAndRebuildsNothing) {
  test::TempDir dir("restart-kill");
  const std::string db = dir.file("k.db");
  makeCollection(db, 40);
  std::set<int64_t> live, gone;
  {
    Store store(db);
    for (const auto& r : store.catalog()) live.insert(r.id);
  }
  std::mt19937 rng(11);
  int acknowledged = 0;
  for (unsigned round = 0; round < 6; ++round) {
    // Two kills in a row before each check: the second worker starts from the first's mess.
    for (unsigned k = 0; k < 2; ++k) {
      const std::string log = dir.file("worker" + std::to_string(round * 2 + k) + ".log");
      runAndKill(db, round * 2 + k + 1, 300 + static_cast<int>(rng() % 1200), log);
      const WorkerLog w = readLog(log);
      acknowledged += static_cast<int>(w.inserted.size() + w.deleted.size());
      for (int64_t id : w.inserted) live.insert(id);
      for (int64_t id : w.deleted) {
        live.erase(id);
        gone.insert(id);
      }
      for (int64_t id : w.pending_delete) live.erase(id);  // either way
    }
    Collection c(db, kmeansOptions());
    const std::string opened = c.stats().index_opened;
    EXPECT_EQ(opened.rfind("loaded the saved index", 0), 0u) << "round " << round << ": " << opened;
    Store store(db);
    EXPECT_EQ(store.integrityCheck(), "ok");
    expectIndexMatchesStore(c, store, live, gone);
  }
  std::cout << acknowledged << " acknowledged changes over 12 kills\n";
  EXPECT_GT(acknowledged, 12) << "the workers were killed before doing anything";
}

TEST(Restart, QueriesAreServedFromTheOldIndexWhileAVocabularyIsTrained) {
  test::TempDir dir("restart-train");
  const std::string db = dir.file("t.db");
  makeCollection(db, 30);
  Collection c(db, kmeansOptions());
  const int64_t old_vocabulary = c.stats().active->id;
  std::atomic<bool> training{true};
  std::thread trainer([&] {
    TrainParams p;
    p.vocabulary_size = 64;
    p.restarts = 60;
    c.train(p);
    training = false;
  });
  int during = 0, failed = 0;
  while (training) {
    try {
      const QueryResult r = c.queryById(1 + during % 30, 3);
      EXPECT_EQ(r.matches.size(), 3u);
      if (training && r.vocabulary_id == old_vocabulary) ++during;
    } catch (const Error&) {
      ++failed;
    }
  }
  trainer.join();
  std::cout << during << " queries answered during the training\n";
  EXPECT_EQ(failed, 0);
  EXPECT_GT(during, 0);
  EXPECT_NE(c.queryById(1, 3).vocabulary_id, old_vocabulary);
}

// The helper the service tests start their servers with (tests/process_util.h).
TEST(Spawn, AChildDiesWithTheThreadThatStartedIt) {
  test::TempDir dir("spawn-death");
  pid_t pid = -1;
  std::thread starter([&] { pid = test::spawnLogged({"/bin/sleep", "60"}, dir.file("log")); });
  starter.join();
  ASSERT_GT(pid, 0);
  // The starting thread is gone: the child gets SIGKILL instead of sleeping on.
  int status = 0;
  pid_t done = 0;
  for (int i = 0; i < 100 && done == 0; ++i) {
    done = waitpid(pid, &status, WNOHANG);
    if (done == 0) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  if (done == 0) {
    ::kill(pid, SIGKILL);
    waitpid(pid, nullptr, 0);
  }
  ASSERT_EQ(done, pid) << "the child outlived the thread that started it";
  EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);
}

TEST(Spawn, ABinaryThatCannotRunIsReportedNotStarted) {
  test::TempDir dir("spawn-missing");
  errno = 0;
  EXPECT_EQ(test::spawnLogged({dir.file("no-such-binary")}, dir.file("log")), -1);
  EXPECT_EQ(errno, ENOENT);
  // A log that cannot be opened is reported the same way.
  errno = 0;
  EXPECT_EQ(test::spawnLogged({"/bin/true"}, dir.file("no-such-folder/log")), -1);
  EXPECT_EQ(errno, ENOENT);
  // And a child that starts is its own process, with its output in the log.
  const pid_t pid = test::spawnLogged({"/bin/echo", "written"}, dir.file("log"));
  ASSERT_GT(pid, 0);
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  EXPECT_EQ(test::readAll(dir.file("log")), "written\n");
}

}  // namespace
}  // namespace shape
