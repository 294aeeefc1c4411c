// shape-bench-service: the service's speed through gRPC on loopback (server in-process).
//   1. bulk ingest of a data set folder (shapes per second, --jobs parallel streams);
//   2. query latency p50/p99 by id and by mesh with that collection;
//   3. query-by-id latency while heavy calls (queries by the data set's largest mesh) keep
//      every heavy slot and queue place taken, and how many of them were refused as busy;
//   4. the same as 2 with --synthetic pyramids added (default 100,000 in all), derived from the
//      real ones by mixing two and adding noise, inserted straight into SQLite; plus the
//      served top-10's recall against exact ranking.
//   --restart: instead of 2-4, start-up time and peak memory of the collection at --total
//      shapes, each open in a process of its own: building the index (no file), loading the
//      saved one, and after --deletes deletes and --inserts inserts followed by a kill -9 or
//      a clean close.
//   --keep-db PATH: the store (and its index file) at PATH, kept after the run; a later run
//      with the same PATH and --total reuses it and goes straight to 4 (the reply's own
//      seconds, printed beside each by-id line, separate the server's work from the wait).
// Usage: shape-bench-service DATASET [--jobs 2] [--total 100000] [--queries 1000]
//        [--mesh-queries 200] [--index auto|kdtree|kmeans] [--checks N] [--candidates N]
//        [--expand M] [--diffuse N] [--diffuse-alpha A] [--local-scale N] [--descriptor D]
//        [--keep-db PATH]
//        [--restart [--deletes 1000] [--inserts 1000]]
#include <grpcpp/grpcpp.h>
#include <signal.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include "bof/pyramid.h"
#include "collection/collection.h"
#include "retrieval/dataset.h"
#include "service.h"
#include "util/allocator.h"
#include "util/file.h"
#include "util/timer.h"

extern char** environ;

namespace {

namespace fs = std::filesystem;
using shape::v1::ShapeRetrieval;

struct Served {
  std::unique_ptr<shape::Collection> collection;
  std::unique_ptr<shape::ShapeService> service;
  std::unique_ptr<grpc::Server> server;
  std::unique_ptr<ShapeRetrieval::Stub> stub;
  std::string address;

  Served(const std::string& db, const shape::CollectionOptions& o) {
    collection = std::make_unique<shape::Collection>(db, o);
    service = std::make_unique<shape::ShapeService>(*collection, shape::ServiceOptions{});
    grpc::ServerBuilder b;
    int port = 0;
    b.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
    b.RegisterService(service.get());
    b.SetMaxReceiveMessageSize(64 << 20);
    server = b.BuildAndStart();
    address = "127.0.0.1:" + std::to_string(port);
    stub =
        ShapeRetrieval::NewStub(grpc::CreateChannel(address, grpc::InsecureChannelCredentials()));
  }
  ~Served() {
    server->Shutdown();
    server->Wait();
  }
};

std::unique_ptr<grpc::ClientContext> context(double seconds = 60) {
  auto c = std::make_unique<grpc::ClientContext>();
  c->set_deadline(std::chrono::system_clock::now() +
                  std::chrono::milliseconds(static_cast<int64_t>(seconds * 1000)));
  return c;
}

struct Latency {
  double p50 = 0, p99 = 0, mean = 0;
};

Latency summarize(std::vector<double> ms) {
  std::sort(ms.begin(), ms.end());
  Latency l;
  if (ms.empty()) return l;
  l.p50 = ms[ms.size() / 2];
  l.p99 = ms[std::min(ms.size() - 1, static_cast<size_t>(0.99 * ms.size()))];
  for (double x : ms) l.mean += x / ms.size();
  return l;
}

// A stored mesh's file with a comment line added: the same mesh, but bytes the store does not
// hold, so a query by it computes its features (a stored file's bytes are answered from the
// stored features).
std::string notStored(const std::string& mesh) { return mesh + "\n# a client's copy\n"; }

void queryLatencies(Served& s, const std::vector<int64_t>& ids,
                    const std::vector<std::string>& meshes, int queries, int mesh_queries,
                    const std::string& label) {
  std::vector<double> by_id, by_mesh, server_ms;
  std::vector<int> scored;  // per query by id
  // One top-10 query; its milliseconds go to *ms.
  auto timed = [&](shape::v1::QueryRequest req, std::vector<double>* ms) {
    req.set_top_k(10);
    shape::v1::QueryReply r;
    auto c = context();
    shape::Stopwatch w;
    const grpc::Status st = s.stub->Query(c.get(), req, &r);
    ms->push_back(w.lap() * 1000);
    if (!st.ok()) std::cerr << "query failed: " << st.error_message() << "\n";
    return r;
  };
  for (int q = 0; q < queries; ++q) {
    shape::v1::QueryRequest req;
    req.set_id(ids[(q * 7919) % ids.size()]);
    const shape::v1::QueryReply r = timed(req, &by_id);
    scored.push_back(r.candidates());
    server_ms.push_back(r.seconds() * 1000);
  }
  for (int q = 0; q < mesh_queries; ++q) {
    shape::v1::QueryRequest req;
    req.set_mesh(notStored(meshes[(q * 31) % meshes.size()]));
    req.set_format("");
    timed(req, &by_mesh);
  }
  const Latency a = summarize(by_id), b = summarize(by_mesh), in = summarize(server_ms);
  std::vector<int> sorted = scored;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  // What the slowest 1 % scored, against the median query: is the tail more work or a wait?
  double tail_scored = 0;
  int tail = 0;
  for (size_t q = 0; q < by_id.size(); ++q)
    if (by_id[q] >= a.p99) tail_scored += scored[q], ++tail;
  std::printf(
      "%-28s by id   p50 %7.2f ms  p99 %7.2f ms  mean %7.2f ms  (%d queries, %d scored exactly "
      "at the median)\n",
      label.c_str(), a.p50, a.p99, a.mean, queries, sorted.empty() ? 0 : sorted[sorted.size() / 2]);
  if (queries > 0)
    std::printf(
        "%-28s by id   in the server p50 %5.2f ms  p99 %5.2f ms; the slowest 1 %% scored %.0f "
        "exactly on average\n",
        label.c_str(), in.p50, in.p99, tail ? tail_scored / tail : 0.0);
  std::printf("%-28s by mesh p50 %7.2f ms  p99 %7.2f ms  mean %7.2f ms  (%d queries)\n",
              label.c_str(), b.p50, b.p99, b.mean, mesh_queries);
}

// Query-by-id latencies while `heavy` client threads keep sending queries by mesh (more
// than the server's slots and queue, so some are refused as busy).
void underLoad(Served& s, const std::vector<int64_t>& ids, const std::string& big_mesh, int queries,
               int heavy) {
  std::atomic<bool> stop{false};
  std::atomic<int> served{0}, refused{0};
  std::vector<std::thread> load;
  for (int t = 0; t < heavy; ++t)
    load.emplace_back([&] {
      while (!stop) {
        shape::v1::QueryRequest req;
        req.set_mesh(notStored(big_mesh));
        req.set_top_k(10);
        shape::v1::QueryReply r;
        auto c = context();
        const grpc::Status st = s.stub->Query(c.get(), req, &r);
        if (st.ok()) {
          ++served;
        } else if (st.error_code() == grpc::RESOURCE_EXHAUSTED) {
          ++refused;
          std::this_thread::sleep_for(std::chrono::milliseconds(20));
        }
      }
    });
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  std::vector<double> ms;
  for (int q = 0; q < queries; ++q) {
    shape::v1::QueryRequest req;
    req.set_id(ids[(q * 7919) % ids.size()]);
    req.set_top_k(10);
    shape::v1::QueryReply r;
    auto c = context();
    shape::Stopwatch w;
    const grpc::Status st = s.stub->Query(c.get(), req, &r);
    ms.push_back(w.lap() * 1000);
    if (!st.ok()) std::cerr << "query by id failed under load: " << st.error_message() << "\n";
  }
  stop = true;
  for (auto& t : load) t.join();
  const Latency l = summarize(ms);
  std::printf(
      "under load (%d heavy clients, %d slots + %d queued): by id p50 %7.2f ms  p99 %7.2f ms"
      "  (%d queries; %d heavy served, %d refused busy)\n",
      heavy, s.service->admission().slots(), s.service->admission().queue(), l.p50, l.p99, queries,
      served.load(), refused.load());
}

// Synthetic pyramids: mixtures of two of the real ones (the active vocabulary's histograms of
// the first `real_shapes` ids) with multiplicative noise, inserted straight into SQLite.
void addSynthetic(const std::string& db, int count, unsigned seed, const std::string& prefix,
                  int real_shapes = 0) {
  shape::Store store(db);
  const auto active = *store.activeVocabulary();
  auto real = store.histograms(active.id);
  if (real_shapes > 0 && static_cast<int>(real.size()) > real_shapes) real.resize(real_shapes);
  std::vector<int> segment;  // words of each channel (one channel: all of them)
  for (const auto& c : active.vocabulary.channels) segment.push_back(c.words);
  if (segment.empty()) segment.push_back(active.vocabulary.size());
  const int histogram_length =
      shape::pyramidLength(active.vocabulary.size(), active.pyramid.levels);
  for (const auto& r : real)
    if (r.second.size() < histogram_length) throw std::runtime_error("short stored pyramid");
  // The global channels' blocks after the partitions (the spectrum channel's, then the
  // geodesic channel's; each a count, then its terms): each term's spread over the real shapes,
  // the scale of its noise below.
  const std::vector<shape::GlobalBlock> blocks =
      shape::globalBlocks(active.vocabulary.size(), active.pyramid);
  const Eigen::Index at = shape::vectorLength(active.vocabulary.size(), active.pyramid);
  if (real.front().second.size() != at) throw std::runtime_error("unexpected pyramid layout");
  Eigen::VectorXd spread = Eigen::VectorXd::Zero(at);
  {
    Eigen::VectorXd mean = Eigen::VectorXd::Zero(at);
    for (const auto& r : real) mean += r.second;
    mean /= static_cast<double>(real.size());
    for (const auto& r : real) spread += (r.second - mean).cwiseAbs2();
    spread = (spread / static_cast<double>(real.size())).cwiseSqrt();
  }
  std::mt19937 rng(seed);
  std::uniform_int_distribution<size_t> pick(0, real.size() - 1);
  std::uniform_real_distribution<double> mix(0, 0.3);
  std::normal_distribution<double> noise(0, 0.1);
  for (int done = 0; done < count;) {
    std::vector<std::pair<std::string, Eigen::VectorXd>> batch;
    for (int b = 0; b < 10000 && done < count; ++b, ++done) {
      const double t = mix(rng);
      const Eigen::VectorXd& a = real[pick(rng)].second;
      const Eigen::VectorXd& a2 = real[pick(rng)].second;
      const Eigen::VectorXd m = (1 - t) * a + t * a2;
      // The partitions are mixed and noised multiplicatively; each global channel's terms are
      // mixed over the terms both parents have, each noised by a tenth of its spread over the
      // real shapes (the terms past the count stay zero).
      Eigen::VectorXd v = Eigen::VectorXd::Zero(a.size());
      for (int j = 0; j < histogram_length; ++j) v[j] = std::max(0.0, m[j] * (1 + noise(rng)));
      for (const auto& [start, terms] : blocks) {
        const Eigen::Index count = static_cast<Eigen::Index>(
            std::clamp(std::min(a[start], a2[start]), 0.0, static_cast<double>(terms)));
        v[start] = static_cast<double>(count);
        for (Eigen::Index i = 1; i <= count; ++i)
          v[start + i] = m[start + i] + spread[start + i] * noise(rng);
      }
      // Every histogram (a partition's words of one descriptor channel) keeps the
      // mixture's mass, so normalisation and channel weights stay those of real shapes.
      for (int start = 0; start < histogram_length;) {
        for (int len : segment) {
          auto seg = v.segment(start, len);
          seg *= m.segment(start, len).sum() / std::max(seg.sum(), 1e-12);
          start += len;
        }
      }
      batch.emplace_back(prefix + std::to_string(done), v);
    }
    store.insertSyntheticShapes(batch, active.id);
  }
}

// --- --restart: each open in a child process (`--open DB`), timed with its peak RSS --------

struct ChildResult {
  double wall = 0;
  double max_rss_mb = 0;
  int status = 0;
};

// Runs this binary with `args`; when `kill_when_ready`, kills it with SIGKILL as soon as it
// has written the ready file.
ChildResult runChild(const std::vector<std::string>& args, const std::string& ready_file = "") {
  std::vector<std::string> all = {"/proc/self/exe"};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  if (!ready_file.empty()) std::remove(ready_file.c_str());
  std::fflush(stdout);
  shape::Stopwatch w;
  pid_t pid = 0;
  if (posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ) != 0)
    throw std::runtime_error("cannot start a child benchmark process");
  if (!ready_file.empty()) {
    for (;;) {
      if (fs::exists(ready_file)) break;
      int st = 0;
      if (waitpid(pid, &st, WNOHANG) == pid) throw std::runtime_error("child ended early");
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ::kill(pid, SIGKILL);
  }
  ChildResult r;
  struct rusage usage {};
  wait4(pid, &r.status, 0, &usage);
  r.wall = w.lap();
  r.max_rss_mb = usage.ru_maxrss / 1024.0;  // Linux reports KiB
  return r;
}

// The child: opens the collection, reports how the index was made, then deletes `deletes`
// shapes (ids spread over the synthetic ones, starting at `offset`) through the collection
// and inserts `inserts` synthetic ones straight into the store; then closes, or writes
// `ready` and waits to be killed.
int openChild(const std::string& db, const shape::CollectionOptions& options, int deletes,
              int inserts, int offset, const std::string& ready) {
  shape::Stopwatch w;
  auto c = std::make_unique<shape::Collection>(db, options);
  const double open = w.lap();
  const shape::CollectionStats st = c->stats();
  std::printf("  open %.2f s (index %.2f s: %s, %s over %lld)\n", open, st.index_open_seconds,
              st.index_opened.c_str(), st.index.c_str(), static_cast<long long>(st.indexed));
  if (deletes > 0) {
    const int64_t first = 1000, last = st.shapes - 1000;
    const int64_t step = std::max<int64_t>(1, (last - first) / deletes);
    int done = 0;
    for (int64_t id = first + offset; done < deletes && id < last; id += step)
      if (c->hasHistogram(id)) {
        c->remove(id);
        ++done;
      }
    std::printf("  deleted %d shapes: %.2f s\n", done, w.lap());
  }
  if (inserts > 0) {
    addSynthetic(db, inserts, 7 + offset, "late-" + std::to_string(offset) + "-", 600);
    std::printf("  inserted %d shapes: %.2f s\n", inserts, w.lap());
  }
  std::fflush(stdout);
  if (!ready.empty()) {
    shape::writeFileDurably(ready, "ready");
    for (;;) std::this_thread::sleep_for(std::chrono::seconds(1));
  }
  c.reset();
  std::printf("  close (saves the index): %.2f s\n", w.lap());
  return 0;
}

// --restart: fills a store with `total` shapes (the data set ingested and trained, the rest
// synthetic), then times opens in fresh processes.
int restartBench(const std::string& dataset, int total, int deletes, int inserts,
                 const std::string& keep_db, const shape::CollectionOptions& options,
                 const std::vector<std::string>& forward) {
  const fs::path dir = fs::temp_directory_path() / ("shape-bench-" + std::to_string(getpid()));
  const std::string db = keep_db.empty() ? (dir / "bench.db").string() : keep_db;
  if (keep_db.empty()) fs::create_directories(dir);
  shape::Stopwatch w;
  int64_t have = 0;
  if (fs::exists(db)) have = shape::Store(db).countShapes();
  if (have == 0) {
    const shape::Dataset ds = shape::readDataset(dataset);
    {
      shape::Collection c(db, options);
      std::atomic<size_t> next{0};
      std::vector<std::thread> threads;
      for (int t = 0; t < 2; ++t)
        threads.emplace_back([&] {
          for (size_t i; (i = next++) < ds.items.size();) {
            shape::IngestInput in;
            in.name = ds.items[i].name;
            in.label = ds.classes[ds.items[i].label];
            in.bytes = shape::readFileBytes(ds.items[i].path, "mesh file");
            c.ingest(in);
          }
        });
      for (auto& t : threads) t.join();
      c.train({});
    }
    std::printf("ingested and trained %zu shapes: %.1f s\n", ds.items.size(), w.lap());
    addSynthetic(db, total - static_cast<int>(ds.items.size()), 1, "synthetic-");
    std::printf("inserted synthetic pyramids up to %d: %.1f s\n", total, w.lap());
  } else {
    std::printf("reusing %s (%lld shapes)\n", db.c_str(), static_cast<long long>(have));
    if (have < total) {
      addSynthetic(db, total - static_cast<int>(have), 2, "synthetic2-", 600);
      std::printf("inserted synthetic pyramids up to %d: %.1f s\n", total, w.lap());
    }
  }
  const std::string index = options.index_path.empty() ? db + ".index" : options.index_path;
  const std::string ready = db + ".ready";
  auto child = [&](const char* what, int dels, int ins, int offset, bool kill9) {
    std::printf("%s:\n", what);
    std::vector<std::string> args = {"--open", db};
    args.insert(args.end(), forward.begin(), forward.end());
    for (const auto& [flag, value] : {std::pair<const char*, int>{"--deletes", dels},
                                      {"--inserts", ins},
                                      {"--offset", offset}}) {
      args.push_back(flag);
      args.push_back(std::to_string(value));
    }
    if (kill9) {
      args.push_back("--ready");
      args.push_back(ready);
    }
    const ChildResult r = runChild(args, kill9 ? ready : "");
    std::printf("  process: %.2f s%s, peak RSS %.0f MB\n", r.wall,
                kill9 ? " until the kill -9" : "", r.max_rss_mb);
  };
  std::error_code ec;
  fs::remove(index, ec);
  child("open without an index file (builds it, saves it on close)", 0, 0, 0, false);
  child("open with the saved index (clean close before)", 0, 0, 0, false);
  child("open, delete and insert, then kill -9", deletes, inserts, 0, true);
  child("open after the deletes, inserts and kill -9", 0, 0, 0, false);
  child("open, delete, then a clean close (saves the index with the deletes)", deletes, 0, 1,
        false);
  child("open after the deletes and clean close", 0, 0, 0, false);
  if (keep_db.empty()) fs::remove_all(dir);
  return 0;
}

// The process's resident memory from /proc/self/smaps_rollup: all of it, the part in
// transparent huge pages and the anonymous part in 4 KiB pages (what a reclaiming kernel
// walks page by page; docs/benchmarks.md). Empty where the file is missing.
std::string memoryLine() {
  std::ifstream in("/proc/self/smaps_rollup");
  std::string key;
  double kb = 0, rss = -1, anon = 0, huge = 0;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    if (!(fields >> key >> kb)) continue;
    if (key == "Rss:") rss = kb;
    if (key == "Anonymous:") anon = kb;
    if (key == "AnonHugePages:") huge = kb;
  }
  if (rss < 0) return "";
  char out[160];
  std::snprintf(out, sizeof out,
                "RSS %.0f MiB, %.0f MiB of it in huge pages, %.0f MiB anonymous in 4 KiB pages",
                rss / 1024, huge / 1024, (anon - huge) / 1024);
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  shape::tuneAllocatorForLargeMatrices();
  if (argc < 2 || std::string(argv[1]) == "--help") {
    std::cerr << "usage: shape-bench-service DATASET [--jobs 2] [--total 100000] [--queries 1000]"
                 " [--mesh-queries 200] [--index auto|kdtree|kmeans] [--checks N] [--candidates N] "
                 "[--expand M] [--diffuse N] [--diffuse-alpha A] [--local-scale N]\n"
                 "       [--descriptor sgws|sgws+sihks|...] [--vocab WORDS]\n"
                 "       [--keep-db PATH] [--restart [--deletes 1000] [--inserts 1000]]\n";
    return 2;
  }
  const std::string dataset = argv[1];
  int jobs = 2, total = 100000, queries = 1000, mesh_queries = 200;
  bool restart = false;
  int deletes = 1000, inserts = 1000, offset = 0;
  std::string keep_db, ready;
  shape::CollectionOptions options;
  std::vector<std::string> forward;  // the collection's flags, for --restart's children
  const bool child = dataset == "--open";
  for (int i = child ? 3 : 2; i < argc; i += 2) {
    const std::string f = argv[i];
    if (f == "--restart") {
      restart = true;
      --i;
      continue;
    }
    if (i + 1 >= argc) {
      std::cerr << "flag " << f << " needs a value\n";
      return 2;
    }
    const std::string v = argv[i + 1];
    if (f == "--deletes")
      deletes = std::stoi(v);
    else if (f == "--inserts")
      inserts = std::stoi(v);
    else if (f == "--offset")
      offset = std::stoi(v);
    else if (f == "--ready")
      ready = v;
    else if (f == "--keep-db")
      keep_db = v;
    else if (f == "--jobs")
      jobs = std::stoi(v);
    else if (f == "--total")
      total = std::stoi(v);
    else if (f == "--queries")
      queries = std::stoi(v);
    else if (f == "--mesh-queries")
      mesh_queries = std::stoi(v);
    else if (f == "--index")
      options.index.kind = shape::parseIndexKind(v);
    else if (f == "--checks")
      options.index.checks = std::stoi(v);
    else if (f == "--candidates")
      options.candidates = std::stoi(v);
    else if (f == "--expand")
      options.pipeline.query_expansion = std::stoi(v);
    else if (f == "--diffuse")
      options.pipeline.diffusion.neighbours = std::stoi(v);
    else if (f == "--diffuse-alpha")
      options.pipeline.diffusion.alpha = std::stod(v);
    else if (f == "--local-scale")
      options.pipeline.local_scale = std::stoi(v);
    else if (f == "--descriptor")
      shape::setDescriptorChannels(options.pipeline, v);
    else if (f == "--vocab")
      options.pipeline.vocabulary.size = std::stoi(v);
    else {
      std::cerr << "unknown flag " << f << "\n";
      return 2;
    }
    if (f == "--index" || f == "--checks" || f == "--candidates" || f == "--expand" ||
        f == "--diffuse" || f == "--diffuse-alpha" || f == "--descriptor" || f == "--vocab" ||
        f == "--local-scale") {
      forward.push_back(f);
      forward.push_back(v);
    }
  }
  try {
    if (child) return openChild(argv[2], options, deletes, inserts, offset, ready);
    if (restart) return restartBench(dataset, total, deletes, inserts, keep_db, options, forward);
    const shape::Dataset ds = shape::readDataset(dataset);
    const fs::path dir = fs::temp_directory_path() / ("shape-bench-" + std::to_string(getpid()));
    if (keep_db.empty()) fs::create_directories(dir);
    const std::string db = keep_db.empty() ? (dir / "bench.db").string() : keep_db;
    std::vector<std::string> meshes;
    for (const auto& item : ds.items)
      meshes.push_back(shape::readFileBytes(item.path, "mesh file"));
    std::vector<int64_t> ids(ds.items.size());
    std::printf("machine: %u hardware threads\n", std::thread::hardware_concurrency());
    // --keep-db: an existing store is reused as it is (phases 1-3 skipped; the data set's
    // shapes are its first ids) and must hold `total` shapes, so repeated runs of phase 4
    // start in seconds once the index file has been saved.
    const bool reuse = !keep_db.empty() && fs::exists(db);
    if (reuse) {
      int64_t stored = 0;
      const auto first = shape::Store(db).listShapes(0, static_cast<int>(ids.size()), "", &stored);
      if (stored != total || first.size() != ids.size())
        throw shape::Error(shape::ErrorCode::kInvalidArgument,
                           db + " holds " + std::to_string(stored) + " shapes, not --total " +
                               std::to_string(total) + ": remove it or pass --total " +
                               std::to_string(stored));
      if (total <= static_cast<int>(ids.size()))
        throw shape::Error(shape::ErrorCode::kInvalidArgument,
                           "a reused store is measured at --total, which must exceed the data "
                           "set's " +
                               std::to_string(ids.size()) + " shapes");
      for (size_t i = 0; i < ids.size(); ++i) ids[i] = first[i].id;
      std::printf("reusing %s (%lld shapes)\n", db.c_str(), static_cast<long long>(stored));
    } else {
      Served s(db, options);
      // 1. Bulk ingest through gRPC, `jobs` client streams.
      std::atomic<size_t> next{0};
      std::atomic<int> failed{0};
      shape::Stopwatch w;
      std::vector<std::thread> threads;
      for (int t = 0; t < jobs; ++t)
        threads.emplace_back([&] {
          for (size_t i; (i = next++) < ds.items.size();) {
            shape::v1::IngestReply reply;
            auto c = context();
            auto writer = s.stub->Ingest(c.get(), &reply);
            shape::v1::IngestChunk chunk;
            chunk.mutable_header()->set_name(ds.items[i].name);
            chunk.mutable_header()->set_label(ds.classes[ds.items[i].label]);
            chunk.set_data(meshes[i]);
            writer->Write(chunk);
            writer->WritesDone();
            if (!writer->Finish().ok()) ++failed;
            ids[i] = reply.id();
          }
        });
      for (auto& t : threads) t.join();
      const double secs = w.lap();
      std::printf(
          "bulk ingest: %zu shapes in %.2f s = %.1f shapes/s (%d client streams, %d failed)\n",
          ds.items.size(), secs, ds.items.size() / secs, jobs, failed.load());
      shape::v1::TrainReply tr;
      auto c = context(600);
      s.stub->TrainVocabulary(c.get(), shape::v1::TrainRequest(), &tr);
      std::printf("train: %.2f s (vocabulary %lld)\n", w.lap(),
                  static_cast<long long>(tr.vocabulary().id()));
      queryLatencies(s, ids, meshes, queries, mesh_queries,
                     std::to_string(ds.items.size()) + " shapes, " + s.collection->stats().index);
      const std::string& big = *std::max_element(
          meshes.begin(), meshes.end(),
          [](const std::string& a, const std::string& b) { return a.size() < b.size(); });
      const auto& adm = s.service->admission();
      underLoad(s, ids, big, queries, adm.slots() + adm.queue() + 2);
    }
    if (total > static_cast<int>(ds.items.size())) {
      // 3. Synthetic pyramids: mixtures of two real ones with multiplicative noise.
      shape::Stopwatch w;
      if (!reuse) {
        addSynthetic(db, total - static_cast<int>(ds.items.size()), 1, "synthetic-");
        std::printf("inserted synthetic pyramids up to %d: %.1f s\n", total, w.lap());
      }
      Served s(db, options);
      std::printf("reopen (load %d pyramids, build %s index): %.1f s\n", total,
                  s.collection->stats().index.c_str(), w.lap());
      queryLatencies(s, ids, meshes, queries, mesh_queries,
                     std::to_string(total) + " shapes, " + s.collection->stats().index);
      const std::string memory = memoryLine();
      if (!memory.empty())
        std::printf("memory of this process (server and client): %s\n", memory.c_str());
      // Recall@10 of the served (index + exact re-rank) answers against exact ranking.
      int hits = 0, all = 0;
      for (int q = 0; q < 200; ++q) {
        shape::v1::QueryRequest req;
        req.set_id(ids[(q * 13) % ids.size()]);
        req.set_top_k(10);
        shape::v1::QueryReply fast, exact;
        auto c1 = context();
        s.stub->Query(c1.get(), req, &fast);
        req.set_exact(true);
        auto c2 = context();
        s.stub->Query(c2.get(), req, &exact);
        std::set<int64_t> got;
        for (const auto& m : fast.matches()) got.insert(m.id());
        for (const auto& m : exact.matches()) hits += got.count(m.id());
        all += exact.matches_size();
      }
      std::printf("recall@10 against exact ranking at %d shapes: %.4f (200 queries)\n", total,
                  static_cast<double>(hits) / std::max(all, 1));
    }
    if (total > static_cast<int>(ds.items.size())) {
      // The index file written on close is reused on the next open.
      shape::Stopwatch w;
      Served s(db, options);
      std::printf("reopen with the saved index file: %.1f s (%s over %lld)\n", w.lap(),
                  s.collection->stats().index.c_str(),
                  static_cast<long long>(s.collection->stats().indexed));
    }
    if (keep_db.empty()) fs::remove_all(dir);
    return 0;
  } catch (const shape::Error& e) {
    std::cerr << "error (" << shape::errorCodeName(e.code()) << "): " << e.what() << "\n";
    return 1;
  }
}
