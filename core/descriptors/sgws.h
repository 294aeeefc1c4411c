// Spectral graph wavelet signature (Li & Ben Hamza 2013, eqs. 14-18; SPEC §2) with the cubic
// spline wavelet kernel of Hammond, Vandergheynst, Gribonval 2011.
//
//   g(x) = x² (x < 1),  -5 + 11x - 6x² + x³ (1 <= x <= 2),  4 / x² (x > 2)
//   h(x) = γ exp(-(x / (0.6 λ_min))⁴),  γ = max g = g(2 - 1/√3) = 1 + 2/(3√3)
//   W(t, j) = Σ_l g(t λ_l) φ_l(j)²,  S(j) = Σ_l h(λ_l) φ_l(j)²  (constant pair included)
//   s_L(j) = [S(j), W(t_1, j), ..., W(t_L, j)],  SGWS_R(j) = s_1(j) ‖ ... ‖ s_R(j)
//
// with λ_max = the largest computed eigenvalue and λ_min = λ_max / 20.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "spectral/eigenbasis.h"

namespace shape {

enum class SgwsScales {
  kPaper,    // t from 2/λ_min down to 2/λ_max; a single scale is 2/λ_min (the paper's text)
  kAuthors,  // t from 2/λ_min down to 1/λ_max; a single scale is 1/λ_max (authors' MATLAB)
};

struct SgwsOptions {
  int resolution = 2;  // R, 1..6 in the paper; dimension R(R+3)/2
  SgwsScales scales = SgwsScales::kPaper;
  double lambda_min_ratio = 20.0;  // λ_min = λ_max / ratio
  bool drop_duplicates = false;    // drop repeated columns (S at every level, repeated
                                   // scales); the paper keeps them
};

// The kernels, exposed for tests.
double sgwsWavelet(double x);
double sgwsScaling(double lambda, double lambda_min);
double sgwsGamma();

// The L scales of resolution level L, descending.
std::vector<double> sgwsScales(int level, double lambda_max, const SgwsOptions& options = {});

// Number of columns sgws() returns for these options.
int sgwsDimension(const SgwsOptions& options);

// #V by sgwsDimension(options).
Eigen::MatrixXd sgws(const Eigenbasis& basis, const SgwsOptions& options = {});

}  // namespace shape
