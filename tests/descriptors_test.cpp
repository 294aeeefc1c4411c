// Point signatures: the SGWS kernels and scales, dimensions, χ², and invariance of every
// signature under rigid motion, uniform scaling and vertex reordering.
#include <gtest/gtest.h>

#include <cmath>

#include "descriptors/descriptor.h"
#include "descriptors/geodesic_spectrum.h"
#include "mesh/prepare_mesh.h"
#include "mesh/primitives.h"
#include "test_util.h"
#include "util/error.h"

namespace shape {
namespace {

TEST(Sgws, KernelIsContinuousAndScalingPeaksAtGamma) {
  const double eps = 1e-9;
  EXPECT_NEAR(sgwsWavelet(1 - eps), sgwsWavelet(1 + eps), 1e-8);
  EXPECT_NEAR(sgwsWavelet(2 - eps), sgwsWavelet(2 + eps), 1e-8);
  EXPECT_DOUBLE_EQ(sgwsWavelet(1), 1.0);
  EXPECT_DOUBLE_EQ(sgwsWavelet(2), 1.0);
  EXPECT_NEAR(sgwsGamma(), 1.384900179, 1e-9);
  EXPECT_NEAR(sgwsGamma(), sgwsWavelet(2 - 1 / std::sqrt(3.0)), 1e-12);
  double peak = 0;
  for (double x = 0; x < 5; x += 1e-4) peak = std::max(peak, sgwsWavelet(x));
  EXPECT_NEAR(peak, sgwsGamma(), 1e-7);
  EXPECT_DOUBLE_EQ(sgwsScaling(0.0, 3.0), sgwsGamma());
  EXPECT_LT(sgwsScaling(3.0, 3.0), 0.2 * sgwsGamma());
}

TEST(Sgws, ScalesOfBothVariants) {
  const double lmax = 400, lmin = lmax / 20;
  SgwsOptions paper, authors;
  authors.scales = SgwsScales::kAuthors;
  EXPECT_EQ(sgwsScales(1, lmax, paper), std::vector<double>{2 / lmin});
  EXPECT_EQ(sgwsScales(1, lmax, authors), std::vector<double>{1 / lmax});
  for (int L = 2; L <= 6; ++L) {
    const auto p = sgwsScales(L, lmax, paper), a = sgwsScales(L, lmax, authors);
    ASSERT_EQ(static_cast<int>(p.size()), L);
    EXPECT_NEAR(p.front(), 2 / lmin, 1e-12);
    EXPECT_NEAR(p.back(), 2 / lmax, 1e-12);
    EXPECT_NEAR(a.front(), 2 / lmin, 1e-12);
    EXPECT_NEAR(a.back(), 1 / lmax, 1e-12);
    for (int i = 1; i < L; ++i)  // geometric spacing
      EXPECT_NEAR(p[i] / p[i - 1], p[1] / p[0], 1e-12);
  }
}

TEST(Sgws, DimensionIsRTimesRPlus3Over2) {
  const Mesh m = [] {
    Mesh s = icosphere(2);
    normalizeArea(s);
    return s;
  }();
  EigenOptions eo;
  eo.k = 40;
  const Eigenbasis b = computeEigenbasis(m, eo);
  for (int R = 1; R <= 6; ++R) {
    SgwsOptions o;
    o.resolution = R;
    EXPECT_EQ(sgwsDimension(o), R * (R + 3) / 2);
    EXPECT_EQ(sgws(b, o).cols(), R * (R + 3) / 2);
    EXPECT_EQ(sgws(b, o).rows(), m.numVertices());
  }
  // R = 2 has 3 distinct functions in the paper's variant: S, W(2/λmin), W(2/λmax).
  SgwsOptions d;
  d.resolution = 2;
  d.drop_duplicates = true;
  EXPECT_EQ(sgwsDimension(d), 3);
  EXPECT_EQ(sgws(b, d).cols(), 3);
}

// A shape with no symmetry (so no repeated eigenvalues that truncation could split).
Mesh bumpySphere() {
  Mesh m = icosphere(3);
  for (int v = 0; v < m.numVertices(); ++v) {
    const Eigen::RowVector3d p = m.V.row(v);
    const double r = 1 + 0.15 * std::sin(3 * p.x() + 1) * std::cos(2 * p.y()) +
                     0.1 * p.z() * p.z() + 0.05 * p.x();
    m.V.row(v) = r * p;
  }
  return m;
}

TEST(Descriptors, InvariantToRigidMotionScaleAndVertexOrder) {
  const Mesh base = bumpySphere();
  const int n = base.numVertices();
  const std::vector<int> perm = test::randomPermutation(n, 7);
  const Mesh moved = test::permuted(
      test::rigidScaled(base, test::randomRotation(3), 37.5, Eigen::RowVector3d(4, -9, 2)), perm);
  EigenOptions eo;
  eo.k = 100;
  const Eigenbasis b0 = computeEigenbasis(prepareMesh(base).mesh, eo);
  const Eigenbasis b1 = computeEigenbasis(prepareMesh(moved).mesh, eo);
  for (DescriptorType t : {DescriptorType::kSgws, DescriptorType::kHks, DescriptorType::kWks,
                           DescriptorType::kSihks}) {
    SCOPED_TRACE(descriptorTypeName(t));
    DescriptorOptions o;
    o.type = t;
    o.sgws.resolution = 4;
    const Eigen::MatrixXd d0 = computeDescriptor(b0, o), d1 = computeDescriptor(b1, o);
    ASSERT_EQ(d0.rows(), n);
    ASSERT_EQ(d0.cols(), d1.cols());
    double worst = 0;
    for (int i = 0; i < n; ++i)  // new vertex i is old vertex perm[i]
      worst = std::max(worst, (d1.row(i) - d0.row(perm[i])).norm() / d0.row(perm[i]).norm());
    EXPECT_LT(worst, 1e-6);
    // And the descriptor is not trivially constant over the shape.
    EXPECT_GT((d0.rowwise() - d0.colwise().mean()).norm(), 1e-3 * d0.norm());
  }
}

// The geodesic distance kernel of a sphere of radius R is diagonal in the spherical harmonics
// (Funk–Hecke): μ_l = 2πR³ ∫ arccos(t) P_l(t) dt over [−1, 1], so μ_0 = 2π²R³, μ_1 = −π²R³/2
// three times, μ_l = 0 for even l ≥ 2 and μ_3 = −π²R³/32 seven times.
TEST(GeodesicSpectrum, SphereMatchesFunkHecke) {
  Mesh sphere = icosphere(3);  // 642 vertices, 1,280 faces
  normalizeArea(sphere);
  const double R = 1 / std::sqrt(4 * M_PI), pi2R3 = M_PI * M_PI * R * R * R;
  GeodesicSpectrumOptions o;
  o.terms = 11;
  o.max_faces = 100000;  // the mesh as it is
  const Eigen::VectorXd mu = geodesicSpectrum(sphere, o);
  ASSERT_EQ(mu.size(), 11);
  // Paths along edges and shortcuts are a little longer than great circles.
  EXPECT_NEAR(mu[0] / (2 * pi2R3), 1.0, 0.04);
  for (int i = 1; i <= 3; ++i) EXPECT_NEAR(mu[i] / (pi2R3 / 2), 1.0, 0.06) << i;
  for (int i = 4; i <= 10; ++i) EXPECT_NEAR(mu[i] / (pi2R3 / 32), 1.0, 0.25) << i;
  for (int i = 1; i < mu.size(); ++i) EXPECT_LE(mu[i], mu[i - 1]);
  // Without the shortcuts the top value would be about 8 % high; a coarser copy of the same
  // sphere (the kernel's own decimation) gives nearly the same values.
  o.max_faces = 600;
  const Eigen::VectorXd coarse = geodesicSpectrum(sphere, o);
  for (int i = 0; i <= 3; ++i) EXPECT_NEAR(coarse[i] / mu[i], 1.0, 0.04) << i;
}

TEST(GeodesicSpectrum, InvariantToRigidMotionScaleAndVertexOrderNotToShape) {
  const Mesh base = bumpySphere();
  const Mesh moved =
      test::permuted(test::rigidScaled(base, test::randomRotation(5), 12.0, {1, 2, 3}),
                     test::randomPermutation(base.numVertices(), 3));
  GeodesicSpectrumOptions o;
  o.terms = 40;
  o.max_faces = 100000;
  const Eigen::VectorXd a = geodesicSpectrum(prepareMesh(base).mesh, o);
  const Eigen::VectorXd b = geodesicSpectrum(prepareMesh(moved).mesh, o);
  ASSERT_EQ(a.size(), 40);
  EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-9 * a[0]);
  // A bent capsule keeps its geodesics, so its leading values (the smaller ones come in
  // near-equal pairs, which bending splits); a torus of the same area does not share them.
  const Mesh capsule_straight = capsule(0.3, 2.0, 24, 40);
  const Mesh capsule_bent = bendMesh(capsule_straight, 1.3, 1.2, 0.3);
  const Eigen::VectorXd s = geodesicSpectrum(prepareMesh(capsule_straight).mesh, o);
  const Eigen::VectorXd t = geodesicSpectrum(prepareMesh(capsule_bent).mesh, o);
  const Eigen::VectorXd u = geodesicSpectrum(prepareMesh(torus(1.0, 0.3, 40, 16)).mesh, o);
  auto logDistance = [](const Eigen::VectorXd& x, const Eigen::VectorXd& y) {
    double d = 0;
    for (int i = 0; i < 4; ++i) d += std::abs(std::log(x[i] / y[i]));
    return d;
  };
  EXPECT_LT(logDistance(s, t), 0.2 * logDistance(s, u));
  // Many pieces that decimation must keep: no terms, and no kernel of their size.
  Mesh pieces;
  const Mesh ico = icosphere(0);  // 12 vertices, 20 faces each
  pieces.V.resize(12 * 400, 3);
  pieces.F.resize(20 * 400, 3);
  for (int p = 0; p < 400; ++p) {  // each at least a tetrahedron: 1,600 vertices
    pieces.V.middleRows(12 * p, 12) = ico.V.rowwise() + Eigen::RowVector3d(3.0 * p, 0, 0);
    pieces.F.middleRows(20 * p, 20) = ico.F.array() + 12 * p;
  }
  o.max_faces = 1000;
  EXPECT_EQ(geodesicSpectrum(prepareMesh(pieces).mesh, o).size(), 0);
  EXPECT_THROW(geodesicSpectrum(base, {0, 1000}), Error);
  EXPECT_THROW(geodesicSpectrum(base, {10, 3}), Error);
}

TEST(Descriptors, ParseNamesAndDimensions) {
  EXPECT_EQ(parseDescriptorType("wks"), DescriptorType::kWks);
  EXPECT_THROW(parseDescriptorType("fpfh"), Error);
  Mesh m = icosphere(2);
  normalizeArea(m);
  EigenOptions eo;
  eo.k = 50;
  const Eigenbasis b = computeEigenbasis(m, eo);
  EXPECT_EQ(hks(b).cols(), 100);
  EXPECT_EQ(wks(b).cols(), 100);
  EXPECT_EQ(sihks(b).cols(), 6);
  // descriptorDimension (used to split fused descriptors without a mesh) agrees.
  for (DescriptorType t : {DescriptorType::kSgws, DescriptorType::kHks, DescriptorType::kWks,
                           DescriptorType::kSihks}) {
    DescriptorOptions d;
    d.type = t;
    d.sgws.resolution = 4;
    d.hks.num_times = 17;
    EXPECT_EQ(descriptorDimension(d), computeDescriptor(b, d).cols()) << descriptorTypeName(t);
  }
  // WKS rows are convex combinations of φ_l² over the energies' normalised kernels; HKS is
  // positive.
  EXPECT_GT(hks(b).minCoeff(), 0);
  EXPECT_GE(wks(b).minCoeff(), 0);
}

}  // namespace
}  // namespace shape
