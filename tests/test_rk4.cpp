// RK4 (ehatune::rk4_step) on linear systems x' = A x against the exact solution exp(t A) x0.
//
// Error bound used below. For a linear system one RK4 step is x_{n+1} = R(hA) x_n with
// R(Z) = I + Z + Z^2/2 + Z^3/6 + Z^4/24, the degree-4 Taylor polynomial of exp(Z). With
// alpha = ||A||_2 the one-step defect is
//   ||exp(hA) - R(hA)|| <= sum_{k>=5} (h alpha)^k / k! <= (h alpha)^5 / 120 * exp(h alpha) =: eps.
// When the symmetric part of A is negative semidefinite (logarithmic norm mu_2(A) <= 0),
// ||exp(tA)|| <= 1 and ||R(hA)|| <= 1 + eps, and from
//   R^n - E^n = sum_{j=0}^{n-1} R^(n-1-j) (R - E) E^j
// the global error after n steps is
//   ||x_n - x(n h)|| <= n eps (1 + eps)^(n-1) ||x0||   (~ t h^4 alpha^5 / 120 ||x0||).
// The leading term is proportional to h^4, so halving h divides the error by 16 (1 + O(h)).

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <unsupported/Eigen/MatrixFunctions>

#include "ehatune/core/rk4.hpp"

namespace {

template <int N>
using Mat = Eigen::Matrix<double, N, N>;
template <int N>
using Vec = Eigen::Matrix<double, N, 1>;

/// Integrates x' = A x from x0 over [0, t_end] with n RK4 steps.
template <int N>
Vec<N> integrate(const Mat<N>& a, const Vec<N>& x0, double t_end, int n) {
  const double h = t_end / n;
  const auto f = [&a](const Vec<N>& x) -> Vec<N> { return a * x; };
  Vec<N> x = x0;
  for (int i = 0; i < n; ++i) x = ehatune::rk4_step(x, h, f);
  return x;
}

template <int N>
double global_error(const Mat<N>& a, const Vec<N>& x0, double t_end, int n) {
  const Vec<N> exact = (a * t_end).exp() * x0;
  return (integrate(a, x0, t_end, n) - exact).norm();
}

/// n eps (1 + eps)^(n-1) ||x0||, valid when mu_2(A) <= 0 (see the file comment).
template <int N>
double error_bound(const Mat<N>& a, const Vec<N>& x0, double t_end, int n) {
  const double h = t_end / n;
  const double alpha = a.operatorNorm();
  const double eps = std::pow(h * alpha, 5) / 120.0 * std::exp(h * alpha);
  return n * eps * std::pow(1.0 + eps, n - 1) * x0.norm();
}

template <int N>
double log_norm(const Mat<N>& a) {
  const Mat<N> sym = 0.5 * (a + a.transpose());
  return Eigen::SelfAdjointEigenSolver<Mat<N>>(sym).eigenvalues().maxCoeff();
}

/// Damped oscillator x'' + 2 zeta w x' + w^2 x = 0 in the scaled state (x, x'/w):
/// A = w [[0, 1], [-1, -2 zeta]], whose symmetric part w diag(0, -2 zeta) is <= 0.
Mat<2> oscillator() {
  const double w = 2.0 * std::numbers::pi;  // period 1 s
  const double zeta = 0.1;
  Mat<2> a;
  a << 0.0, w, -w, -2.0 * zeta * w;
  return a;
}

/// A 3x3 system: negative definite symmetric part plus a skew (rotating) part.
Mat<3> three_by_three() {
  Mat<3> a;
  a << -0.5, 2.1, 0.3,   //
      -1.9, -0.3, 1.05,  //
      -0.3, -0.95, -0.2;
  return a;
}

TEST(Rk4, OscillatorMatchesMatrixExponentialWithinBound) {
  const Mat<2> a = oscillator();
  ASSERT_LE(log_norm(a), 1e-12);  // precondition of the bound
  const Vec<2> x0(1.0, 0.0);
  const double t_end = 2.0;
  for (int n : {100, 200, 400}) {
    const double err = global_error(a, x0, t_end, n);
    const double bound = error_bound(a, x0, t_end, n);
    EXPECT_LE(err, bound) << "n = " << n;
    EXPECT_GT(err, 0.0) << "n = " << n;  // the bound is not met trivially by exact arithmetic
  }
}

TEST(Rk4, ThreeByThreeMatchesMatrixExponentialWithinBound) {
  const Mat<3> a = three_by_three();
  ASSERT_LE(log_norm(a), 0.0);
  const Vec<3> x0(1.0, -0.5, 0.25);
  const double t_end = 5.0;
  for (int n : {50, 100, 200}) {
    EXPECT_LE(global_error(a, x0, t_end, n), error_bound(a, x0, t_end, n)) << "n = " << n;
  }
}

TEST(Rk4, HalvingTheStepShrinksTheGlobalErrorSixteenfold) {
  const Vec<2> x2(1.0, 0.0);
  const double r2 =
      global_error(oscillator(), x2, 2.0, 100) / global_error(oscillator(), x2, 2.0, 200);
  EXPECT_GE(r2, 14.0);
  EXPECT_LE(r2, 18.0);
  std::printf("measured: oscillator error ratio h/(h/2) = %.4f\n", r2);

  const Vec<3> x3(1.0, -0.5, 0.25);
  const double r3 =
      global_error(three_by_three(), x3, 5.0, 50) / global_error(three_by_three(), x3, 5.0, 100);
  EXPECT_GE(r3, 14.0);
  EXPECT_LE(r3, 18.0);
  std::printf("measured: 3x3 error ratio h/(h/2) = %.4f\n", r3);
}

TEST(Rk4, OneStepIsTheFourthOrderTaylorPolynomial) {
  // For x' = A x the RK4 step is exactly R(hA) x (up to rounding).
  const Mat<3> a = three_by_three();
  const Vec<3> x0(0.3, 0.7, -1.1);
  const double h = 0.1;
  const Mat<3> z = h * a;
  const Mat<3> r = Mat<3>::Identity() + z + z * z / 2.0 + z * z * z / 6.0 + z * z * z * z / 24.0;
  const Vec<3> step = ehatune::rk4_step(x0, h, [&a](const Vec<3>& x) -> Vec<3> { return a * x; });
  EXPECT_LE((step - r * x0).norm(), 1e-14 * x0.norm());
}

}  // namespace
