// The Laplace–Beltrami operator and eigenbasis: operator properties, the sphere's known
// spectrum, agreement of two solvers, invariances, and independent reference values.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>
#include <vector>
#if defined(__GLIBC__)
#include <malloc.h>
#include <unistd.h>
#endif

#include "descriptors/hks.h"
#include "mesh/prepare_mesh.h"
#include "mesh/primitives.h"
#include "spectral/block_lanczos.h"
#include "spectral/eigenbasis.h"
#include "spectral/laplacian.h"
#include "test_util.h"
#include "util/allocator.h"
#include "util/cancel.h"
#include "util/error.h"
#include "util/timer.h"

// glibc's own malloc: under AddressSanitizer or ThreadSanitizer the sanitizer's allocator
// replaces it, and mallopt and malloc_trim change nothing.
#if defined(__GLIBC__) && !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
#define SHAPE_GLIBC_MALLOC 1
#else
#define SHAPE_GLIBC_MALLOC 0
#endif

namespace shape {
namespace {

using test::disjointUnion;
using test::fired;
using test::thrownCode;

Mesh unitArea(Mesh m) {
  normalizeArea(m);
  return m;
}

TEST(Laplacian, StiffnessAndMassProperties) {
  for (const Mesh& m : {unitArea(icosphere(3)), unitArea(torus(1.0, 0.3, 30, 14)), grid(9, 7)}) {
    const Eigen::SparseMatrix<double> C = cotanStiffness(m);
    const Eigen::VectorXd ones = Eigen::VectorXd::Ones(m.numVertices());
    EXPECT_LT((C * ones).cwiseAbs().maxCoeff(), 1e-10);
    const Eigen::SparseMatrix<double> Ct = C.transpose();
    EXPECT_LT((Eigen::MatrixXd(C) - Eigen::MatrixXd(Ct)).cwiseAbs().maxCoeff(), 1e-14);
    for (MassType t : {MassType::kBarycentric, MassType::kMixedVoronoi}) {
      const Eigen::VectorXd M = lumpedMass(m, t);
      EXPECT_GT(M.minCoeff(), 0);
      EXPECT_NEAR(M.sum(), surfaceArea(m), 1e-12);
    }
    // Positive semi-definite: xᵀCx >= 0 for random x.
    const Eigen::VectorXd x = Eigen::VectorXd::Random(m.numVertices());
    EXPECT_GE(x.dot(C * x), 0);
  }
}

TEST(Eigenbasis, UnitAreaSphereMatchesSphericalHarmonics) {
  // λ_l = l(l+1)/r² with multiplicity 2l+1; unit area gives r² = 1/(4π).
  const Mesh s = unitArea(icosphere(5));
  ASSERT_GE(s.numVertices(), 10000);
  EigenOptions o;
  o.k = 36;
  const Eigenbasis b = computeEigenbasis(s, o);
  ASSERT_EQ(b.size(), 36);
  int idx = 0;
  for (int l = 0; l <= 5; ++l) {
    const double expected = 4 * M_PI * l * (l + 1);
    for (int c = 0; c < 2 * l + 1; ++c, ++idx) {
      if (l == 0)
        EXPECT_NEAR(b.values[idx], 0.0, 1e-8);
      else
        EXPECT_NEAR(b.values[idx], expected, 0.01 * expected) << "l = " << l << ", copy " << c;
    }
  }
  EXPECT_LT(b.relative_residual, 1e-8);
  EXPECT_LT(b.orthonormality_error, 1e-8);
}

TEST(Eigenbasis, ResidualsOrderAndConstantPair) {
  const Mesh t = unitArea(torus(1.0, 0.35, 48, 24));  // 1,152 vertices: the Lanczos path
  EigenOptions o;
  o.k = 60;
  const Eigenbasis b = computeEigenbasis(t, o);
  EXPECT_EQ(b.method, "block-lanczos");
  for (int l = 1; l < b.size(); ++l) EXPECT_LE(b.values[l - 1], b.values[l]);
  EXPECT_NEAR(b.values[0], 0.0, 1e-8);
  EXPECT_GT(b.values[1], 1e-3);
  // φ_1 is constant, of M-norm 1: ±1/sqrt(area) = ±1.
  EXPECT_NEAR(b.vectors.col(0).cwiseAbs().minCoeff(), 1.0, 1e-6);
  EXPECT_NEAR(b.vectors.col(0).cwiseAbs().maxCoeff(), 1.0, 1e-6);
  EXPECT_LT(b.relative_residual, 1e-8);
  EXPECT_LT(b.orthonormality_error, 1e-8);
  // Residuals computed independently of the solver's own report.
  const auto C = cotanStiffness(t);
  const auto M = lumpedMass(t);
  for (int l = 0; l < b.size(); ++l) {
    const Eigen::VectorXd r = C * b.vectors.col(l) - b.values[l] * M.cwiseProduct(b.vectors.col(l));
    EXPECT_LT(r.norm(), 1e-6 * std::max(1.0, b.values[l]));
  }
}

TEST(Eigenbasis, BlockLanczosSpectraAndDenseAgree) {
  const Mesh t = unitArea(torus(1.0, 0.3, 40, 24));  // 960 vertices, repeated eigenvalues
  EigenOptions o;
  o.k = 80;
  o.solver = EigenSolver::kBlockLanczos;
  const Eigenbasis a = computeEigenbasis(t, o);
  o.solver = EigenSolver::kSpectra;
  const Eigenbasis b = computeEigenbasis(t, o);
  o.dense_below = 100000;
  const Eigenbasis d = computeEigenbasis(t, o);
  ASSERT_EQ(a.method, "block-lanczos");
  ASSERT_EQ(b.method, "spectra-lanczos");
  ASSERT_EQ(d.method, "dense");
  for (int l = 0; l < o.k; ++l) {
    EXPECT_NEAR(a.values[l], d.values[l], 1e-8 * std::max(1.0, d.values[l])) << l;
    EXPECT_NEAR(b.values[l], d.values[l], 1e-8 * std::max(1.0, d.values[l])) << l;
  }
}

TEST(Eigenbasis, TwoSlicesAgreeWithOneSolve) {
  // 6,300 vertices and k = 120: the sliced solver runs (lower and upper half at once) and
  // must give the one-solve spectrum, with M-orthonormal vectors across the two slices.
  const Mesh t = unitArea(torus(1.0, 0.3, 90, 70));
  const auto C = cotanStiffness(t);
  const auto M = lumpedMass(t);
  BlockLanczosOptions o;
  o.sigma = -0.01;
  const BlockLanczosResult one = blockLanczosSmallest(C, M, 120, o);
  const BlockLanczosResult two = blockLanczosSliced(C, M, 120, o);
  ASSERT_TRUE(one.converged) << one.message;
  ASSERT_TRUE(two.converged) << two.message;
  EXPECT_EQ(two.slices, 2) << "the sliced path fell back to one solve";
  for (int l = 0; l < 120; ++l)
    EXPECT_NEAR(two.values[l], one.values[l], 1e-8 * std::max(1.0, one.values[l])) << l;
  const Eigen::MatrixXd G = two.vectors.transpose() * M.asDiagonal() * two.vectors;
  EXPECT_LT((G - Eigen::MatrixXd::Identity(120, 120)).cwiseAbs().maxCoeff(), 1e-8);
  double worst = 0;
  for (int l = 0; l < 120; ++l)
    worst = std::max(
        worst,
        (C * two.vectors.col(l) - two.values[l] * M.asDiagonal() * two.vectors.col(l)).norm());
  EXPECT_LT(worst, 1e-6);
}

TEST(Eigenbasis, InertiaCountCatchesAMissedEigenvalue) {
  // With block size 1 and a tiny basis the solver cannot see every copy of the torus's
  // repeated eigenvalues; the inertia check must say so rather than return a gap.
  const Mesh t = unitArea(torus(1.0, 0.3, 40, 24));
  const auto C = cotanStiffness(t);
  const auto M = lumpedMass(t);
  BlockLanczosOptions o;
  o.block_size = 1;
  o.sigma = -0.01;
  o.tolerance = 1e-3;
  o.max_basis = 60;
  const BlockLanczosResult r = blockLanczosSmallest(C, M, 40, o);
  EXPECT_FALSE(r.converged);
  EXPECT_FALSE(r.message.empty());
}

TEST(Eigenbasis, ScaleInvariantAfterNormalisation) {
  const Mesh base = icosphere(3);
  std::vector<Eigen::VectorXd> spectra;
  for (double s : {1e-8, 1.0, 1e8}) {
    Mesh m = base;
    m.V *= s;
    const PreparedMesh p = prepareMesh(m);
    EigenOptions o;
    o.k = 20;
    spectra.push_back(computeEigenbasis(p.mesh, o).values);
  }
  for (int l = 1; l < 20; ++l) {
    EXPECT_NEAR(spectra[0][l], spectra[1][l], 1e-7 * spectra[1][l]);
    EXPECT_NEAR(spectra[2][l], spectra[1][l], 1e-7 * spectra[1][l]);
  }
}

TEST(Eigenbasis, KIsCappedAndBadArgumentsThrow) {
  const Mesh t = unitArea(icosphere(0));  // 12 vertices
  EigenOptions o;
  o.k = 150;
  EXPECT_EQ(computeEigenbasis(t, o).size(), 11);
  o.k = 0;
  EXPECT_THROW(computeEigenbasis(t, o), Error);
}

TEST(Eigenbasis, ConcurrentSlicesDoNotChangeTheNumbers) {
  // 6,300 vertices, k = 120: two slices, solved at once or one after the other (each then
  // splitting its own work over the cores): the same numbers, bit for bit.
  const Mesh t = unitArea(torus(1.0, 0.3, 90, 70));
  EigenOptions o;
  o.k = 120;
  const Eigenbasis two = computeEigenbasis(t, o);
  o.concurrent_slices = 1;
  const Eigenbasis one = computeEigenbasis(t, o);
  EXPECT_EQ(two.values, one.values);
  EXPECT_EQ(two.vectors, one.vectors);
  EXPECT_EQ(two.basis_size, one.basis_size);
}

TEST(Eigenbasis, ManyIdenticalComponentsFailWithAReasonAboutThem) {
  // A sphere with 14 identical small pieces (debris): λ = 0 fifteen times and every
  // eigenvalue of a piece fourteen times, more copies than block Lanczos's block (6, then
  // 12 on the retry) is sure to find. The failure must say so, as a numerical failure.
  std::vector<Mesh> pieces = {icosphere(3)};
  for (int c = 0; c < 14; ++c) {
    Mesh p = icosphere(0);
    p.V *= 0.2;
    pieces.push_back(p);
  }
  const Mesh m = unitArea(disjointUnion(pieces));
  ASSERT_GE(m.numVertices(), 800);  // not the dense path
  EigenOptions o;
  o.k = 97;  // below the 150 cap, as the retrieval defaults solve meshes of this size
  std::string message;
  EXPECT_EQ(thrownCode([&] { computeEigenbasis(m, o); }, &message), "numerical_failure");
  EXPECT_NE(message.find("15 connected components"), std::string::npos) << message;
  EXPECT_NE(message.find("12"), std::string::npos) << message;

  // Fifteen pieces of different sizes only repeat λ = 0, which rounding lets the solver
  // find: all fifteen zeros, then the first non-zero eigenvalue.
  pieces.resize(1);
  for (int c = 1; c < 15; ++c) {
    Mesh p = icosphere(0);
    p.V *= 0.1 + 0.03 * c;
    pieces.push_back(p);
  }
  const Eigenbasis b = computeEigenbasis(unitArea(disjointUnion(pieces)), o);
  EXPECT_EQ(b.method, "block-lanczos");
  for (int l = 0; l < 15; ++l) EXPECT_NEAR(b.values[l], 0.0, 1e-8) << l;
  EXPECT_GT(b.values[15], 1.0);
}

TEST(Cancellation, AFiredCancellationStopsEverySolver) {
  const Mesh t = unitArea(torus(1.0, 0.35, 48, 24));  // 1,152 vertices: past dense_below
  const Cancellation cancelled = fired();
  EigenOptions o;
  o.k = 60;
  for (EigenSolver solver : {EigenSolver::kBlockLanczos, EigenSolver::kSpectra}) {
    o.solver = solver;
    EXPECT_EQ(thrownCode([&] { computeEigenbasis(t, o, cancelled); }), "cancelled");
    EXPECT_EQ(computeEigenbasis(t, o, Cancellation()).size(), 60);  // never fires
  }
  o.dense_below = 100000;
  EXPECT_EQ(thrownCode([&] { computeEigenbasis(t, o, cancelled); }), "cancelled");
  const auto C = cotanStiffness(t);
  const auto M = lumpedMass(t);
  BlockLanczosOptions bo;
  bo.sigma = -0.01;
  EXPECT_EQ(thrownCode([&] { blockLanczosSmallest(C, M, 40, bo, cancelled); }), "cancelled");
  EXPECT_EQ(thrownCode([&] { blockLanczosSliced(C, M, 40, bo, 2, 2, cancelled); }), "cancelled");
}

TEST(Cancellation, FiringMidSolveStopsALargeSolve) {
  // 31,250 vertices, k = 150: the sliced path, both slices in an OpenMP region. A deadline
  // 100 ms in must stop it (from inside the region) long before the uncancelled solve ends.
  const Mesh t = unitArea(torus(1.0, 0.3, 250, 125));
  EigenOptions o;
  Stopwatch w;
  const Cancellation soon =
      Cancellation::until(std::chrono::steady_clock::now() + std::chrono::milliseconds(100));
  EXPECT_EQ(thrownCode([&] { computeEigenbasis(t, o, soon); }), "cancelled");
  const double cancelled = w.lap();
  const Eigenbasis b = computeEigenbasis(t, o);
  const double full = w.lap();
  EXPECT_EQ(b.size(), 150);
  EXPECT_EQ(b.method, "block-lanczos");
  std::printf("cancelled after %.2f s; the whole solve takes %.2f s\n", cancelled, full);
  // Loose on purpose (shared machines): the factorization under way when the deadline passes
  // (~0.3 s here) finishes first, then the next check stops the solve.
  EXPECT_LT(cancelled, 0.5 * full);
}

// ../shared/reference/*.json: eigenvalues and HKS of real SHREC meshes from scipy.
TEST(Reference, EigenvaluesAndHksMatchIndependentCode) {
  const auto shared = test::sharedDir();
  const auto ref_dir = shared.empty() ? shared : shared / "reference";
  if (ref_dir.empty() || !std::filesystem::exists(ref_dir) || test::shrecDir().empty())
    GTEST_SKIP() << "../shared/reference or ../shared/data/shrec11-simplified is absent";
  int checked = 0;
  for (const auto& entry : std::filesystem::directory_iterator(ref_dir)) {
    if (entry.path().extension() != ".json") continue;
    nlohmann::json j;
    std::ifstream(entry.path()) >> j;
    SCOPED_TRACE(entry.path().filename().string());
    const PreparedMesh p =
        loadMesh((test::shrecDir() / "meshes" / j["mesh"].get<std::string>()).string());
    EXPECT_EQ(p.mesh.numVertices(), j["vertices"].get<int>());
    EXPECT_NEAR(p.original_area, j["area_before_normalization"].get<double>(), 1e-9);
    const auto ref = j["eigenvalues"].get<std::vector<double>>();
    EigenOptions o;
    o.k = static_cast<int>(ref.size());
    for (int config = 0; config < 3; ++config) {  // dense, block Lanczos, Spectra
      o.dense_below = config == 0 ? 100000 : 0;
      o.solver = config == 2 ? EigenSolver::kSpectra : EigenSolver::kBlockLanczos;
      const Eigenbasis b = computeEigenbasis(p.mesh, o);
      SCOPED_TRACE(b.method);
      for (size_t l = 1; l < ref.size(); ++l)
        EXPECT_NEAR(b.values[static_cast<int>(l)], ref[l], 1e-6 * ref[l]) << "l = " << l;
      EXPECT_NEAR(b.values[0], 0.0, 1e-8);
      const auto verts = j["hks_vertices"].get<std::vector<int>>();
      for (const auto& [tkey, values] : j["hks"].items()) {
        HksOptions ho;
        ho.times = {std::stod(tkey)};
        const Eigen::MatrixXd h = hks(b, ho);
        const auto want = values.get<std::vector<double>>();
        for (size_t i = 0; i < verts.size(); ++i)
          EXPECT_NEAR(h(verts[i], 0), want[i], 1e-6 * want[i]) << "t " << tkey << " v " << verts[i];
      }
    }
    ++checked;
  }
  EXPECT_GT(checked, 0);
}

// The sliced solver (three slices, each shift placed by its inertia count) on the same real
// meshes: scipy's eigenvalues, and the one-solve path's eigenvalues and eigenvectors.
TEST(Reference, SlicedSolverMatchesIndependentCodeAndOneSolve) {
  const auto shared = test::sharedDir();
  const auto ref_dir = shared.empty() ? shared : shared / "reference";
  if (ref_dir.empty() || !std::filesystem::exists(ref_dir) || test::shrecDir().empty())
    GTEST_SKIP() << "../shared/reference or ../shared/data/shrec11-simplified is absent";
  int checked = 0;
  for (const auto& entry : std::filesystem::directory_iterator(ref_dir)) {
    if (entry.path().extension() != ".json") continue;
    nlohmann::json j;
    std::ifstream(entry.path()) >> j;
    SCOPED_TRACE(entry.path().filename().string());
    const PreparedMesh p =
        loadMesh((test::shrecDir() / "meshes" / j["mesh"].get<std::string>()).string());
    const auto ref = j["eigenvalues"].get<std::vector<double>>();
    const int k = static_cast<int>(ref.size());
    const auto C = cotanStiffness(p.mesh);
    const auto M = lumpedMass(p.mesh);
    BlockLanczosOptions o;
    o.sigma = -0.01;
    const BlockLanczosResult three = blockLanczosSliced(C, M, k, o, 3, 2);
    const BlockLanczosResult one = blockLanczosSmallest(C, M, k, o);
    ASSERT_TRUE(three.converged) << three.message;
    ASSERT_TRUE(one.converged) << one.message;
    EXPECT_EQ(three.slices, 3) << "the sliced path fell back to one solve";
    EXPECT_NEAR(three.values[0], 0.0, 1e-8);
    for (int l = 1; l < k; ++l) {
      EXPECT_NEAR(three.values[l], ref[l], 1e-6 * ref[l]) << "l = " << l;
      EXPECT_NEAR(three.values[l], one.values[l], 1e-9 * one.values[l]) << "l = " << l;
    }
    // M-orthonormal, and each vector of a simple eigenvalue the one-solve vector up to sign.
    const Eigen::MatrixXd G = three.vectors.transpose() * M.asDiagonal() * three.vectors;
    EXPECT_LT((G - Eigen::MatrixXd::Identity(k, k)).cwiseAbs().maxCoeff(), 1e-9);
    const Eigen::MatrixXd X = one.vectors.transpose() * M.asDiagonal() * three.vectors;
    int simple = 0;
    for (int l = 1; l + 1 < k; ++l) {
      const double gap =
          std::min(one.values[l] - one.values[l - 1], one.values[l + 1] - one.values[l]);
      if (gap < 1e-3 * one.values[l]) continue;
      ++simple;
      EXPECT_NEAR(std::abs(X(l, l)), 1.0, 1e-7) << "l = " << l;
    }
    EXPECT_GT(simple, k / 2);
    ++checked;
  }
  EXPECT_GT(checked, 0);
}

// After tuneAllocatorForLargeMatrices a block the size of a 50k-vertex eigenbasis comes from
// the heap (glibc's default maps such a block and unmaps it on free), and a freed one is
// kept for the next shape instead of being returned to the kernel.
TEST(Allocator, LargeMatricesComeFromTheKeptHeap) {
#if SHAPE_GLIBC_MALLOC
  if (mallocTunedByEnvironment())
    GTEST_SKIP() << "GLIBC_TUNABLES sets malloc tunables, which win over this setting";
  ASSERT_TRUE(tuneAllocatorForLargeMatrices());
  const size_t bytes = 50000ull * 150 * sizeof(double);  // 60 MB
  const size_t mapped_before = mallinfo2().hblkhd;
  void* block = std::malloc(bytes);
  ASSERT_NE(block, nullptr);
  static_cast<volatile char*>(block)[bytes - 1] = 1;
  EXPECT_EQ(mallinfo2().hblkhd, mapped_before) << "the block was mmap()ed";
  std::free(block);
  const struct mallinfo2 after_free = mallinfo2();
  EXPECT_GE(after_free.fordblks, bytes) << "the freed block went back to the kernel";
#else
  GTEST_SKIP() << "allocator settings are glibc's; this C library or sanitizer keeps its own";
#endif
}

#if SHAPE_GLIBC_MALLOC
// This process's resident bytes, from /proc.
double residentBytes() {
  std::ifstream statm("/proc/self/statm");
  long size = 0, resident = 0;
  statm >> size >> resident;
  return static_cast<double>(resident) * static_cast<double>(sysconf(_SC_PAGESIZE));
}
#endif

// Freed heap that glibc keeps (here between live blocks, so no trim of the heap's top can
// return it) stops being resident once releaseFreeHeap gives its pages back.
TEST(Allocator, ReleaseFreeHeapGivesKeptPagesBack) {
#if SHAPE_GLIBC_MALLOC
  constexpr size_t kBlocks = 40000, kBytes = 4000;  // 160 MB in blocks glibc never maps alone
  std::vector<char*> blocks(kBlocks);
  for (char*& b : blocks) {
    b = static_cast<char*>(std::malloc(kBytes));
    ASSERT_NE(b, nullptr);
    std::memset(b, 1, kBytes);
  }
  char* guard = static_cast<char*>(std::malloc(kBytes));  // above them: the top stays in use
  ASSERT_NE(guard, nullptr);
  guard[0] = 1;
  for (char* b : blocks) std::free(b);
  const double kept = residentBytes();
  EXPECT_TRUE(releaseFreeHeap());
  const double released = residentBytes();
  std::free(guard);
  EXPECT_LT(released, kept - 100e6)
      << "resident " << kept / 1e6 << " MB before, " << released / 1e6 << " MB after";
#else
  GTEST_SKIP() << "releaseFreeHeap is glibc's malloc_trim; this C library or sanitizer keeps "
                  "its own";
#endif
}

// Heap freed by many threads (each of which glibc would give an arena of its own, eight per
// core by default) goes back too: with one arena per core, only the other arenas' tops stay.
TEST(Allocator, HeapFreedByManyThreadsGoesBack) {
#if SHAPE_GLIBC_MALLOC
  if (mallocTunedByEnvironment())
    GTEST_SKIP() << "GLIBC_TUNABLES sets malloc tunables, which win over this setting";
  ASSERT_TRUE(tuneAllocatorForLargeMatrices());
  const int cores = static_cast<int>(std::max(2u, std::thread::hardware_concurrency()));
  if (cores > 4) GTEST_SKIP() << "sized for up to 4 cores (four threads per arena)";
  const double start = residentBytes();
  const int kThreads = 4 * cores;
  constexpr size_t kBlocks = 10000, kBytes = 4000;  // 40 MB per thread, below a heap's 64 MiB
  std::mutex m;
  std::condition_variable cv;
  int allocated = 0;
  bool go = false;
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t)
    threads.emplace_back([&] {
      std::vector<char*> blocks(kBlocks);
      for (char*& b : blocks) {
        b = static_cast<char*>(std::malloc(kBytes));
        if (b) std::memset(b, 1, kBytes);
      }
      {
        // Every thread holds its blocks at once, so each is given an arena while others are
        // busy (glibc hands a thread a fresh arena up to its limit).
        std::unique_lock<std::mutex> lock(m);
        ++allocated;
        cv.notify_all();
        cv.wait(lock, [&] { return go; });
      }
      for (char* b : blocks) std::free(b);
    });
  {
    std::unique_lock<std::mutex> lock(m);
    cv.wait(lock, [&] { return allocated == kThreads; });
    go = true;
  }
  cv.notify_all();
  for (auto& t : threads) t.join();
  const double kept = residentBytes();
  releaseFreeHeap();
  const double released = residentBytes();
  // At most one heap top (64 MiB) in each arena but the main one, and some slack.
  const double allowed = (cores - 1) * 64.0 * (1 << 20) + 32e6;
  EXPECT_LT(released - start, allowed)
      << "resident " << start / 1e6 << " MB at the start, " << kept / 1e6
      << " MB once the threads had freed their blocks, " << released / 1e6 << " MB after";
#else
  GTEST_SKIP() << "releaseFreeHeap is glibc's malloc_trim; this C library or sanitizer keeps "
                  "its own";
#endif
}

}  // namespace
}  // namespace shape
