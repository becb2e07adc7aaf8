// Closed-loop Ziegler-Nichols (MODEL.md "Ziegler-Nichols"): the ultimate gain and period on an
// analytic plant and on the reference rig, the table rows, and the oscillation estimator.

#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <cstdio>
#include <numbers>
#include <stdexcept>
#include <vector>

#include "ehatune/core/controller.hpp"
#include "ehatune/core/eha_plant.hpp"
#include "ehatune/core/linear_plant.hpp"
#include "ehatune/core/rig_params.hpp"
#include "ehatune/core/ziegler_nichols.hpp"

namespace {

using ehatune::ZieglerNicholsResult;
using ehatune::ZieglerNicholsSettings;

void expect_rel_near(double actual, double expected, double rel, const char* what) {
  EXPECT_NEAR(actual, expected, rel * std::abs(expected)) << what;
}

TEST(ZieglerNichols, TripleLagUltimateGainAndPeriod) {
  // 1/(s+1)^3: the phase is -180 deg at w_u = tan(60 deg) = sqrt(3), where |G| = 1/(1+3)^(3/2), so
  // Ku = 8 and Tu = 2 pi / sqrt(3) = 3.628 s.
  // The zero-order hold adds a lag w T_c / 2. With the plant's phase slope -3/(1+w^2) = -0.75 s
  // and d ln|G|/dw = -3w/(1+w^2) = -1.3 s at w_u, the crossover moves down by 1.15 T_c and Ku falls
  // by 1.5 T_c relative: 0.15 % at T_c = 1e-3 (1.5 % at 1e-2, too close to the 2 % tolerance).
  ZieglerNicholsSettings s;
  s.sim = ehatune::SimConfig{100.0, 1e-3, 1e-4};
  s.step_amplitude = 1.0;
  s.u_max = 1e9;
  const ZieglerNicholsResult r = ehatune::ziegler_nichols(ehatune::triple_lag_plant(), s);
  ASSERT_TRUE(r.found) << r.message;
  expect_rel_near(r.ku, 8.0, 0.02, "Ku");
  expect_rel_near(r.tu, 2.0 * std::numbers::pi / std::sqrt(3.0), 0.02, "Tu");
  // Sharper: the hold as a delay T_c/2 gives 3 atan(w) + w T_c/2 = pi at w = 1.730897, so
  // Ku = (1 + w^2)^(3/2) = 7.98802 and Tu = 2 pi / w = 3.63002 (bisection tolerance 1e-4).
  expect_rel_near(r.ku, 7.98802, 5e-4, "Ku with the hold");
  expect_rel_near(r.tu, 3.63002, 5e-4, "Tu with the hold");
  // At the reported Ku (1e-4 above the true one) the envelope barely grows.
  EXPECT_GE(r.envelope_slope, 0.0);
  EXPECT_LT(r.envelope_slope, 0.01);
  EXPECT_GT(r.simulations, 0U);
  EXPECT_EQ(r.plant_steps % 1000000U, 0U);  // whole runs of 1e6 steps (none hits a stroke)
  std::printf("measured: triple lag Ku %.6g (8), Tu %.6g (%.6g), %zu simulations\n", r.ku, r.tu,
              2.0 * std::numbers::pi / std::sqrt(3.0), r.simulations);
}

TEST(ZieglerNichols, ReferenceRigLandsOnPaperTableI) {
  // Paper Table I: kp 1020, ti 0.0150 s, td 0.0038 s.
  const ZieglerNicholsResult r =
      ehatune::ziegler_nichols(ehatune::EhaPlant(ehatune::RigParams{}), ZieglerNicholsSettings{});
  ASSERT_TRUE(r.found) << r.message;
  std::printf("measured: rig Ku %.6g, Tu %.6g s; PID kp %.6g ti %.6g td %.6g\n", r.ku, r.tu,
              r.pid.standard.kp, r.pid.standard.ti, r.pid.standard.td);
  expect_rel_near(r.pid.standard.kp, 1020.0, 0.05, "kp");
  expect_rel_near(r.pid.standard.ti, 0.0150, 0.05, "ti");
  expect_rel_near(r.pid.standard.td, 0.0038, 0.05, "td");
  // Rows: PID 0.6 Ku, Tu/2, Tu/8; parallel ki = kp/ti, kd = kp td.
  EXPECT_DOUBLE_EQ(r.pid.standard.kp, 0.6 * r.ku);
  EXPECT_DOUBLE_EQ(r.pid.standard.ti, r.tu / 2.0);
  EXPECT_DOUBLE_EQ(r.pid.standard.td, r.tu / 8.0);
  EXPECT_DOUBLE_EQ(r.pid.parallel.kp, r.pid.standard.kp);
  EXPECT_DOUBLE_EQ(r.pid.parallel.ki, r.pid.standard.kp / r.pid.standard.ti);
  EXPECT_DOUBLE_EQ(r.pid.parallel.kd, r.pid.standard.kp * r.pid.standard.td);
  // Paper's parallel row: 1020, 6.8e4, 3.876.
  expect_rel_near(r.pid.parallel.ki, 6.8e4, 0.10, "ki");
  expect_rel_near(r.pid.parallel.kd, 3.876, 0.10, "kd");
  // P: 0.5 Ku; PI: 0.45 Ku, Tu/1.2.
  EXPECT_DOUBLE_EQ(r.p.standard.kp, 0.5 * r.ku);
  EXPECT_TRUE(std::isinf(r.p.standard.ti));
  EXPECT_EQ(r.p.parallel.ki, 0.0);
  EXPECT_EQ(r.p.parallel.kd, 0.0);
  EXPECT_DOUBLE_EQ(r.pi.standard.kp, 0.45 * r.ku);
  EXPECT_DOUBLE_EQ(r.pi.standard.ti, r.tu / 1.2);
  EXPECT_EQ(r.pi.parallel.kd, 0.0);
  EXPECT_DOUBLE_EQ(r.pi.parallel.ki, 0.45 * r.ku / (r.tu / 1.2));
}

TEST(ZieglerNichols, RowsOfTheClassicTable) {
  const ZieglerNicholsResult r = ehatune::ziegler_nichols_rows(2000.0, 0.03);
  EXPECT_TRUE(r.found);
  EXPECT_DOUBLE_EQ(r.pid.standard.kp, 1200.0);
  EXPECT_DOUBLE_EQ(r.pid.standard.ti, 0.015);
  EXPECT_DOUBLE_EQ(r.pid.standard.td, 0.00375);
  EXPECT_DOUBLE_EQ(r.pid.parallel.ki, 1200.0 / 0.015);
  EXPECT_DOUBLE_EQ(r.pid.parallel.kd, 1200.0 * 0.00375);
  EXPECT_DOUBLE_EQ(r.p.standard.kp, 1000.0);
  EXPECT_DOUBLE_EQ(r.pi.standard.kp, 900.0);
  EXPECT_DOUBLE_EQ(r.pi.standard.ti, 0.025);
}

/// e(t) = exp(sigma t) cos(w t) sampled every dt for `n` samples.
std::vector<double> damped_cosine(double sigma, double period, double dt, std::size_t n) {
  std::vector<double> e(n);
  const double w = 2.0 * std::numbers::pi / period;
  for (std::size_t k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) * dt;
    e[k] = std::exp(sigma * t) * std::cos(w * t + 0.3);
  }
  return e;
}

TEST(ZieglerNichols, EstimateOscillationOfSyntheticSignals) {
  // Extrema of exp(sigma t) cos(w t + phi) are pi/w apart and their magnitudes grow by
  // exp(sigma pi/w), so ln(peak-to-peak) has slope sigma exactly.
  const double dt = 1e-3;
  struct Case {
    double sigma;
    double period;
  };
  for (const Case c :
       {Case{-0.5, 0.8}, Case{-0.05, 1.3}, Case{0.0, 1.0}, Case{0.2, 0.5}, Case{1.0, 2.0}}) {
    const auto e = damped_cosine(c.sigma, c.period, dt, 10000);  // 10 s
    const ehatune::Oscillation osc = ehatune::estimate_oscillation(e, dt);
    ASSERT_TRUE(osc.oscillating) << "sigma " << c.sigma;
    EXPECT_NEAR(osc.period, c.period, 1e-4 * c.period) << "sigma " << c.sigma;
    EXPECT_NEAR(osc.growth_rate, c.sigma, 1e-3) << "period " << c.period;
    if (c.sigma < 0.0) {
      EXPECT_LT(osc.growth_rate, 0.0);
    }
    if (c.sigma > 0.0) {
      EXPECT_GT(osc.growth_rate, 0.0);
    }
  }
}

TEST(ZieglerNichols, EstimateOscillationNeedsExtrema) {
  std::vector<double> decay(1000);
  for (std::size_t k = 0; k < decay.size(); ++k)
    decay[k] = std::exp(-0.01 * static_cast<double>(k));
  EXPECT_FALSE(ehatune::estimate_oscillation(decay, 1e-3).oscillating);
  EXPECT_FALSE(ehatune::estimate_oscillation(std::vector<double>{}, 1e-3).oscillating);
  // Two periods hold 4 interior extrema, fewer than the 2 skipped + 3 the fit needs.
  EXPECT_FALSE(ehatune::estimate_oscillation(damped_cosine(0.0, 1.0, 1e-2, 200), 1e-2).oscillating);
}

TEST(ZieglerNichols, SettingsAreValidated) {
  ZieglerNicholsSettings s;
  s.step_amplitude = 0.0;
  EXPECT_THROW((void)ehatune::ziegler_nichols(ehatune::triple_lag_plant(), s),
               std::invalid_argument);
  s = ZieglerNicholsSettings{};
  s.initial_gain = 2e9;  // above max_gain
  EXPECT_THROW((void)ehatune::ziegler_nichols(ehatune::triple_lag_plant(), s),
               std::invalid_argument);
}

TEST(ZieglerNichols, ReportsFailureWhenNoGainOscillates) {
  // A first-order lag 1/(s+1) is stable at every gain: no Ku.
  Eigen::Matrix<double, 1, 1> a;
  a << -1.0;
  const ehatune::LinearPlant<1> lag(a, Eigen::Matrix<double, 1, 1>(1.0),
                                    Eigen::Matrix<double, 1, 1>(1.0));
  ZieglerNicholsSettings s;
  s.sim = ehatune::SimConfig{1.0, 1e-2, 1e-3};
  s.step_amplitude = 1.0;
  s.u_max = 1e12;
  s.max_gain = 64.0;
  const ZieglerNicholsResult r = ehatune::ziegler_nichols(lag, s);
  EXPECT_FALSE(r.found);
  EXPECT_FALSE(r.message.empty());
  EXPECT_EQ(r.simulations, 7U);  // gains 1, 2, 4, .., 64
}

}  // namespace

namespace {

TEST(ZieglerNichols, ACancelledSearchStopsAtItsNextProbe) {
  ehatune::ZieglerNicholsSettings settings;
  ehatune::CancelToken cancel;
  cancel.cancel();
  settings.cancel = cancel;
  const ehatune::ZieglerNicholsResult r =
      ehatune::ziegler_nichols(ehatune::EhaPlant(ehatune::RigParams{}), settings);
  EXPECT_FALSE(r.found);
  EXPECT_EQ(r.message, "cancelled");
  EXPECT_EQ(r.simulations, 1u);
  EXPECT_EQ(r.plant_steps, 0u);
}

}  // namespace
