// The feature structural graph descriptor: invariances, noise, and the three uses
// (registration, correspondence, segmentation) on shapes made here with known answers.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <numeric>
#include <queue>
#include <random>

#include "fsg/fsg_apps.h"
#include "fsg/fsg_descriptor.h"
#include "mesh/prepare_mesh.h"
#include "mesh/primitives.h"
#include "spectral/eigenbasis.h"
#include "test_util.h"
#include "util/cancel.h"
#include "util/error.h"

namespace shape {
namespace {

// A capsule along z with bumps placed mirror-symmetrically about the plane y = 0 (like the
// left and right of a body), so the only symmetry left is that mirror.
Mesh bumpyCapsule(int nu, int nv) {
  Mesh m = capsule(0.3, 2.0, nu, nv);
  struct Bump {
    double theta, z, height;
  };
  const Bump bumps[] = {{0.0, 0.7, 0.25}, {1.2, -0.2, 0.18}, {-1.2, -0.2, 0.18},
                        {2.6, 0.4, 0.12}, {-2.6, 0.4, 0.12}, {3.14159, -0.8, 0.2}};
  for (int v = 0; v < m.numVertices(); ++v) {
    const double x = m.V(v, 0), y = m.V(v, 1), z = m.V(v, 2);
    const double r = std::hypot(x, y), theta = std::atan2(y, x);
    double grow = 0;
    for (const Bump& b : bumps) {
      double dt = std::remainder(theta - b.theta, 2 * M_PI) * 0.3;
      grow += b.height * std::exp(-(dt * dt + (z - b.z) * (z - b.z)) / (2 * 0.12 * 0.12));
    }
    if (r > 1e-9) {
      m.V(v, 0) += grow * x / r;
      m.V(v, 1) += grow * y / r;
    }
  }
  return m;
}

// A palm (sphere) with five finger-like protrusions fanned in the xz-plane; the middle one
// (index 2) is the longest. Returns the tip vertex of each finger in *tips.
Mesh handLike(std::vector<int>* tips, std::vector<Eigen::Vector3d>* dirs) {
  Mesh m = icosphere(4);
  const double angle[5] = {-1.1, -0.55, 0.0, 0.55, 1.1}, length[5] = {0.8, 1.3, 1.7, 1.4, 1.0};
  dirs->clear();
  for (double a : angle) dirs->push_back(Eigen::Vector3d(std::sin(a), 0, std::cos(a)));
  for (int v = 0; v < m.numVertices(); ++v) {
    const Eigen::Vector3d n = m.V.row(v).transpose().normalized();
    double r = 1;
    for (int f = 0; f < 5; ++f) {
      const double t = std::acos(std::clamp(n.dot((*dirs)[f]), -1.0, 1.0));
      r += length[f] * std::exp(-t * t / (2 * 0.09 * 0.09));
    }
    m.V.row(v) = (r * n).transpose();
  }
  tips->assign(5, 0);
  for (int f = 0; f < 5; ++f) {
    double best = -1e9;
    for (int v = 0; v < m.numVertices(); ++v) {  // the farthest vertex along the finger
      const Eigen::Vector3d p = m.V.row(v).transpose();
      if (std::acos(std::clamp(p.normalized().dot((*dirs)[f]), -1.0, 1.0)) < 0.2 && p.norm() > best)
        best = p.norm(), (*tips)[f] = v;
    }
  }
  return m;
}

struct Described {
  PreparedMesh pm;
  Eigenbasis basis;
  Eigen::MatrixXd descriptor;
};

Described describeMesh(const Mesh& raw, const FsgOptions& o = {}, int k = 100) {
  Described d;
  d.pm = prepareMesh(raw);
  EigenOptions e;
  e.k = k;
  d.basis = computeEigenbasis(d.pm.mesh, e);
  d.descriptor = fsgDescriptor(d.basis, o);
  return d;
}

// Geodesic distances from a vertex along mesh edges (Dijkstra).
Eigen::VectorXd edgeGeodesic(const Mesh& m, int source) {
  const int n = m.numVertices();
  std::vector<std::vector<std::pair<int, double>>> adj(n);
  for (int f = 0; f < m.numFaces(); ++f)
    for (int c = 0; c < 3; ++c) {
      const int a = m.F(f, c), b = m.F(f, (c + 1) % 3);
      const double w = (m.V.row(a) - m.V.row(b)).norm();
      adj[a].push_back({b, w});
      adj[b].push_back({a, w});
    }
  Eigen::VectorXd d = Eigen::VectorXd::Constant(n, 1e300);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> q;
  d[source] = 0;
  q.push({0, source});
  while (!q.empty()) {
    auto [dist, v] = q.top();
    q.pop();
    if (dist > d[v]) continue;
    for (auto [w, len] : adj[v])
      if (dist + len < d[w]) {
        d[w] = dist + len;
        q.push({d[w], w});
      }
  }
  return d;
}

TEST(Fsg, BiharmonicEmbeddingAndNeighbourhoods) {
  const Described d = describeMesh(bumpyCapsule(24, 40));
  const Eigen::MatrixXd E = biharmonicEmbedding(d.basis);
  EXPECT_EQ(E.cols(), d.basis.size() - 1);  // one constant pair dropped
  // D(i,j)² = Σ_{l≥2} (φ_l(i) - φ_l(j))² / λ_l², checked term by term for one pair.
  double direct = 0;
  for (int l = 1; l < d.basis.size(); ++l)
    direct += std::pow((d.basis.vectors(3, l) - d.basis.vectors(77, l)) / d.basis.values[l], 2);
  EXPECT_NEAR((E.row(3) - E.row(77)).squaredNorm(), direct, 1e-12 * direct);
  // The diameter estimate equals the brute-force maximum.
  double brute = 0;
  for (int i = 0; i < E.rows(); ++i)
    brute = std::max(brute, (E.rowwise() - E.row(i)).rowwise().norm().maxCoeff());
  EXPECT_NEAR(biharmonicDiameter(E), brute, 1e-9 * brute);
  // The radius search returns exactly the brute-force neighbourhood.
  for (int v : {0, 10, 400}) {
    std::vector<int> expected;
    for (int j = 0; j < E.rows(); ++j)
      if ((E.row(v) - E.row(j)).norm() <= 0.1 * brute) expected.push_back(j);
    EXPECT_EQ(neighbourhood(E, v, 0.1 * brute), expected) << v;
    EXPECT_GT(expected.size(), 1u);
    EXPECT_LT(expected.size(), static_cast<size_t>(E.rows()));
  }
  FsgOptions o;
  EXPECT_EQ(d.descriptor.cols(), fsgDimension(d.basis, o));
  EXPECT_EQ(d.descriptor.cols(), 2 * (2 * 16 + 8));
  EXPECT_TRUE(d.descriptor.allFinite());
}

TEST(Fsg, InvariantUnderRigidMotionScaleAndVertexOrder) {
  const Mesh base = bumpyCapsule(22, 36);
  const Described a = describeMesh(base);
  const std::vector<int> perm = test::randomPermutation(base.numVertices(), 5);
  const Mesh moved = test::permuted(
      test::rigidScaled(base, test::randomRotation(3), 37.5, Eigen::Vector3d(1, -2, 3)), perm);
  const Described b = describeMesh(moved);
  int close = 0;
  double worst = 0;
  // New vertex i is old vertex perm[i].
  for (int i = 0; i < base.numVertices(); ++i) {
    const double rel = (a.descriptor.row(perm[i]) - b.descriptor.row(i)).norm() /
                       std::max(1e-12, a.descriptor.row(perm[i]).norm());
    worst = std::max(worst, rel);
    close += rel < 1e-6;
  }
  std::cout << "vertices within 1e-6: " << close << " / " << base.numVertices()
            << ", worst relative difference " << worst << "\n";
  EXPECT_GE(close, static_cast<int>(0.99 * base.numVertices()));
}

TEST(Fsg, RobustToNoise) {
  const Mesh base = bumpyCapsule(24, 40);
  Mesh noisy = base;
  const double diag = (base.V.colwise().maxCoeff() - base.V.colwise().minCoeff()).norm();
  std::mt19937 rng(11);
  std::normal_distribution<double> g(0, 0.005 * diag);
  for (int v = 0; v < noisy.numVertices(); ++v)
    for (int c = 0; c < 3; ++c) noisy.V(v, c) += g(rng);
  const Described a = describeMesh(base), b = describeMesh(noisy);
  double change = 0, spread = 0;
  std::uniform_int_distribution<int> pick(0, base.numVertices() - 1);
  for (int v = 0; v < base.numVertices(); ++v) {
    change += (a.descriptor.row(v) - b.descriptor.row(v)).norm();
    spread += (a.descriptor.row(v) - a.descriptor.row(pick(rng))).norm();
  }
  std::cout << "noise changes a descriptor by " << change / spread
            << " of the distance between random points\n";
  EXPECT_LT(change / spread, 0.35);
}

TEST(Fsg, RegistrationOnAHandLikeShape) {
  std::vector<int> tips;
  std::vector<Eigen::Vector3d> dirs;
  const Mesh hand = handLike(&tips, &dirs);
  FsgOptions o;
  // Small: a tip's own cap (the 24 nearest vertices); large: most of the hand.
  o.scales = {0.03, 0.6};
  const Described d = describeMesh(hand, o);
  const int middle = tips[2];
  const Eigen::MatrixXd D = registrationDistances(d.descriptor, d.basis, o, middle);
  const int n = static_cast<int>(D.rows());
  auto rank = [&](int scale, int v) {
    int r = 0;
    for (int w = 0; w < n; ++w) r += D(w, scale) < D(v, scale);
    return r;
  };
  // Small scale: every finger tip is among the most similar 5 % of the vertices.
  for (int f = 0; f < 5; ++f) {
    std::cout << "small scale: tip " << f << " rank " << rank(0, tips[f]) << " of " << n << "\n";
    EXPECT_LT(rank(0, tips[f]), n / 20) << "finger " << f;
  }
  // Large scale: of the five fingers the chosen one ranks first, the other tips falling out
  // of the most similar quarter of the vertices.
  for (int f : {0, 1, 3, 4}) {
    std::cout << "large scale: tip " << f << " rank " << rank(1, tips[f]) << "\n";
    EXPECT_GT(rank(1, tips[f]), n / 4) << "finger " << f;
  }
}

TEST(Fsg, CorrespondenceBetweenPosesAndConsistentSegments) {
  const Mesh a_raw = bumpyCapsule(24, 44);
  const Mesh b_raw = bendMesh(a_raw, 0.0, 1.0, 0.6);
  const Described a = describeMesh(a_raw), b = describeMesh(b_raw);
  ASSERT_EQ(a.pm.mesh.numVertices(), b.pm.mesh.numVertices());
  const std::vector<int> points = farthestPoints(a.pm.mesh.V, 50);
  const auto matches = correspond(a.descriptor, b.descriptor, points);
  ASSERT_EQ(matches.size(), 50u);
  // The mirror partner of a vertex: nearest to its reflection through y = 0.
  auto mirror = [&](int v) {
    Eigen::RowVector3d p = a.pm.mesh.V.row(v);
    p.y() = -p.y();
    Eigen::Index m = 0;
    (a.pm.mesh.V.rowwise() - p).rowwise().squaredNorm().minCoeff(&m);
    return static_cast<int>(m);
  };
  const double tol = 0.05;  // × sqrt(area), area 1
  int correct = 0, mirrored = 0;
  for (const auto& m : matches) {
    const Eigen::VectorXd g = edgeGeodesic(a.pm.mesh, m.b);
    if (g[m.a] <= tol)
      ++correct;
    else if (g[mirror(m.a)] <= tol)
      ++mirrored;
  }
  std::cout << "correspondences within 0.05 sqrt(area): " << correct << " / 50, mirror-symmetric "
            << mirrored << ", wrong " << 50 - correct - mirrored << "\n";
  EXPECT_GE(correct + mirrored, 24);
  EXPECT_GE(correct, 12);

  // Segments of the two poses agree on most vertices once their labels are matched.
  SegmentOptions so;
  const Eigen::VectorXi la = segment(a.descriptor, a.pm.mesh.V, so);
  const Eigen::VectorXi lb = segment(b.descriptor, b.pm.mesh.V, so);
  Eigen::MatrixXi overlap = Eigen::MatrixXi::Zero(so.k, so.k);
  for (int v = 0; v < la.size(); ++v) ++overlap(la[v], lb[v]);
  std::vector<int> p(so.k);
  std::iota(p.begin(), p.end(), 0);
  int best = 0;
  do {
    int s = 0;
    for (int c = 0; c < so.k; ++c) s += overlap(c, p[c]);
    best = std::max(best, s);
  } while (std::next_permutation(p.begin(), p.end()));
  const double agreement = static_cast<double>(best) / la.size();
  std::cout << "segment agreement between poses: " << agreement << "\n";
  EXPECT_GE(agreement, 0.7);
}

using test::thrownCode;

TEST(Fsg, CancellationStopsTheDescriptorAndItsUses) {
  const Described d = describeMesh(bumpyCapsule(24, 40));
  Cancellation cancelled([] { return false; });
  cancelled.cancel();
  const FsgOptions o;
  EXPECT_EQ(thrownCode([&] { fsgDescriptor(d.basis, o, cancelled); }), "cancelled");
  EXPECT_EQ(fsgDescriptor(d.basis, o, Cancellation()), d.descriptor);  // never fires
  // Firing part-way, inside the parallel loop over vertices (checked every 32 of them, polled
  // at every check with interval 0): the third poll says stop.
  std::atomic<int> polls{0};
  const Cancellation third([&] { return ++polls >= 3; }, std::chrono::milliseconds(0));
  EXPECT_EQ(thrownCode([&] { fsgDescriptor(d.basis, o, third); }), "cancelled");
  EXPECT_GE(polls.load(), 3);
  EXPECT_EQ(thrownCode([&] { segment(d.descriptor, d.pm.mesh.V, SegmentOptions{}, cancelled); }),
            "cancelled");
  EXPECT_EQ(thrownCode([&] {
              correspond(d.descriptor, d.descriptor, {0, 5, 9}, cancelled);
            }),
            "cancelled");
  EXPECT_EQ(thrownCode([&] { fsgShape(d.pm, o, 50, cancelled); }), "cancelled");
}

}  // namespace
}  // namespace shape
