// Closed-loop Ziegler-Nichols (MODEL.md "Ziegler-Nichols"): the ultimate gain and period on an
// analytic plant and on the reference rig, the table rows, and the oscillation estimator; on a
// heavy rig, the watch that extends until the envelope's log-slope is resolved to 0.01/s
// (MODEL.md "Ziegler-Nichols: how long to watch") against a long reference run.

#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <cstdio>
#include <limits>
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
  std::printf(
      "measured: rig Ku %.6g, Tu %.6g s; PID kp %.6g ti %.6g td %.6g; slope %.3g +- %.3g /s "
      "watched %g s\n",
      r.ku, r.tu, r.pid.standard.kp, r.pid.standard.ti, r.pid.standard.td, r.envelope_slope,
      r.envelope_slope_resolution, r.watch_seconds);
  // Near Ku the reference rig's envelope is resolved within the job's 0.5 s: no longer watch.
  EXPECT_DOUBLE_EQ(r.watch_seconds, 0.5);
  EXPECT_LE(r.envelope_slope_resolution, 0.01);
  EXPECT_GE(r.envelope_slope, 0.0);
  EXPECT_LE(r.envelope_slope, r.envelope_slope_resolution);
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

namespace {

using ehatune::ControllerParams;
using ehatune::EhaPlant;
using ehatune::RigParams;
using ehatune::SimConfig;

/// A rig 14 times the reference mass: near Ku its envelope settles for seconds, so a 2 s watch
/// reads a decay of a few % per second as sustained (the "heavier rig").
RigParams heavy_rig() {
  RigParams rig;
  rig.M = 700.0;
  return rig;
}

/// The heavy rig's ZN timing: a 2 s job; h = 1e-4 resolves its slow loop (Tu about 0.10 s) as
/// h = 1e-5 does (Ku equal to 6 digits) at a tenth of the cost.
SimConfig heavy_sim() {
  return SimConfig{2.0, 1e-3, 1e-4};
}

/// The envelope's log-slope of a P-only step run of `duration` at `gain`, fitted here without the
/// library's estimator: sample extrema of e (no refinement), peak-to-peak between neighbours,
/// the first four extrema (the step transient) skipped, least squares of ln(peak-to-peak) on the
/// midpoint times [1/s].
double long_run_slope(const RigParams& rig, double gain, double duration) {
  ControllerParams p;
  p.type = ehatune::ControllerType::pid;
  p.gains = ehatune::PidGains{gain, 0.0, 0.0};
  p.u_max = rig.u_max;
  SimConfig sim = heavy_sim();
  sim.duration = duration;
  ehatune::SimOptions options;
  options.trace_points = ehatune::sample_count(sim);
  const ehatune::SimResult r = ehatune::simulate(EhaPlant(rig), ehatune::Controller(p, 1e-3),
                                                 ehatune::StepReference{1e-3, 0.0}, sim, options);
  EXPECT_EQ(r.status, ehatune::SimStatus::ok) << "gain " << gain;
  std::vector<double> t_ext;
  std::vector<double> e_ext;
  for (std::size_t k = 1; k + 1 < r.trace.size(); ++k) {
    const double e0 = r.trace[k - 1].e;
    const double e1 = r.trace[k].e;
    const double e2 = r.trace[k + 1].e;
    if ((e1 > e0 && e1 >= e2) || (e1 < e0 && e1 <= e2)) {
      t_ext.push_back(r.trace[k].t);
      e_ext.push_back(e1);
    }
  }
  double st = 0.0;
  double sl = 0.0;
  double stt = 0.0;
  double stl = 0.0;
  double n = 0.0;
  for (std::size_t i = 5; i < e_ext.size(); ++i) {
    const double t = 0.5 * (t_ext[i] + t_ext[i - 1]);
    const double l = std::log(std::abs(e_ext[i] - e_ext[i - 1]));
    st += t;
    sl += l;
    stt += t * t;
    stl += t * l;
    n += 1.0;
  }
  EXPECT_GT(n, 100.0) << "gain " << gain;  // a 30 s run holds hundreds of half periods
  return (n * stl - st * sl) / (n * stt - st * st);
}

TEST(ZieglerNichols, HeavyRigWatchesUntilTheSlopeIsResolvedAndMatchesALongRun) {
  const RigParams rig = heavy_rig();
  ZieglerNicholsSettings watch_duration;  // the old experiment: every probe watches 2 s
  watch_duration.sim = heavy_sim();
  watch_duration.max_watch = watch_duration.sim.duration;
  const ZieglerNicholsResult old = ehatune::ziegler_nichols(EhaPlant(rig), watch_duration);
  ASSERT_TRUE(old.found) << old.message;
  EXPECT_DOUBLE_EQ(old.watch_seconds, 2.0);

  ZieglerNicholsSettings settings;  // max_watch 20 s by default
  settings.sim = heavy_sim();
  const ZieglerNicholsResult r = ehatune::ziegler_nichols(EhaPlant(rig), settings);
  ASSERT_TRUE(r.found) << r.message;

  // The reference: 30 s runs, the gain where their envelope slope crosses zero, by bisection in
  // [0.95, 1.05] x Ku to 1e-4.
  constexpr double kLong = 30.0;
  double lo = 0.95 * r.ku;
  double hi = 1.05 * r.ku;
  ASSERT_LT(long_run_slope(rig, lo, kLong), 0.0);
  ASSERT_GT(long_run_slope(rig, hi, kLong), 0.0);
  while (hi / lo - 1.0 > 1e-4) {
    const double mid = std::sqrt(lo * hi);
    (long_run_slope(rig, mid, kLong) >= 0.0 ? hi : lo) = mid;
  }
  const double reference = std::sqrt(lo * hi);
  std::printf(
      "measured: heavy rig (M 700 kg, 2 s job) Ku %.6g (2 s watch: %.6g, %+.2f %%), 30 s reference "
      "%.6g (%+.3f %%); slope %.2e +- %.2e /s watched %g s; %zu runs, %zu plant steps (2 s watch: "
      "%zu)\n",
      r.ku, old.ku, 100.0 * (old.ku / reference - 1.0), reference, 100.0 * (r.ku / reference - 1.0),
      r.envelope_slope, r.envelope_slope_resolution, r.watch_seconds, r.simulations, r.plant_steps,
      old.plant_steps);
  // The 2 s watch was more than 1 % low: at its Ku the oscillation still decays.
  EXPECT_LT(old.ku, 0.99 * reference);
  EXPECT_LT(long_run_slope(rig, old.ku, kLong), 0.0);
  // The longer watch: within 0.5 % of the long run's crossing.
  expect_rel_near(r.ku, reference, 0.005, "Ku against the 30 s reference");
  // The slope at Ku is resolved to 0.01/s and within its resolution of 0, on the sustained side.
  EXPECT_LE(r.envelope_slope_resolution, settings.slope_resolution);
  EXPECT_GE(r.envelope_slope, 0.0);
  EXPECT_LE(r.envelope_slope, r.envelope_slope_resolution);
  EXPECT_GT(r.watch_seconds, settings.sim.duration);
  EXPECT_LE(r.watch_seconds, settings.max_watch);
  // Within the job's plant-step budget.
  EXPECT_LE(static_cast<double>(r.plant_steps),
            ehatune::ziegler_nichols_plant_steps(settings.sim, settings.max_watch));
  EXPECT_GT(r.plant_steps, old.plant_steps);
}

TEST(ZieglerNichols, TheStepBudgetStopsTheLongerWatchesFirst) {
  ZieglerNicholsSettings settings;
  settings.sim = heavy_sim();
  // 40 runs of the job's 2 s (it takes 57 unbounded): the bracketing fits, the 8 s watches
  // near Ku do not all.
  const double run = 2.0 / 1e-4;
  settings.max_plant_steps = 40.0 * run;
  const ZieglerNicholsResult tight = ehatune::ziegler_nichols(EhaPlant(heavy_rig()), settings);
  ASSERT_TRUE(tight.found) << tight.message;
  EXPECT_LE(static_cast<double>(tight.plant_steps), settings.max_plant_steps);
  // The result says the slope was not resolved.
  EXPECT_GT(tight.envelope_slope_resolution, settings.slope_resolution);

  // A budget below the first probe: not found, with the reason.
  settings.max_plant_steps = 0.5 * run;
  const ZieglerNicholsResult none = ehatune::ziegler_nichols(EhaPlant(heavy_rig()), settings);
  EXPECT_FALSE(none.found);
  EXPECT_NE(none.message.find("budget"), std::string::npos) << none.message;
  EXPECT_EQ(none.simulations, 0U);
  EXPECT_EQ(none.plant_steps, 0U);
}

TEST(ZieglerNichols, SlopeStandardErrorOfSyntheticSignals) {
  const double dt = 1e-3;
  // A pure exponential envelope: the fit is exact.
  const ehatune::Oscillation exact =
      ehatune::estimate_oscillation(damped_cosine(-0.05, 0.5, dt, 4000), dt);
  ASSERT_TRUE(exact.oscillating);
  EXPECT_LT(exact.growth_rate_error, 1e-4);
  EXPECT_GT(exact.fitted, 10U);
  // An envelope that bends (a fast decay riding on a slow one) leaves residuals: the error grows,
  // and it shrinks as the watch gets longer.
  const auto bent = [&](std::size_t n) {
    std::vector<double> e(n);
    const double w = 2.0 * std::numbers::pi / 0.5;
    for (std::size_t k = 0; k < n; ++k) {
      const double t = static_cast<double>(k) * dt;
      e[k] = (std::exp(-0.02 * t) + 2.0 * std::exp(-2.0 * t)) * std::cos(w * t + 0.3);
    }
    return ehatune::estimate_oscillation(e, dt);
  };
  const ehatune::Oscillation short_watch = bent(2000);
  const ehatune::Oscillation long_watch = bent(16000);
  EXPECT_GT(short_watch.growth_rate_error, 0.01);
  EXPECT_LT(long_watch.growth_rate_error, short_watch.growth_rate_error);
  EXPECT_FALSE(short_watch.decayed_to_noise);
  // A decay into rounding noise is flagged: the fit stops there.
  const ehatune::Oscillation gone =
      ehatune::estimate_oscillation(damped_cosine(-40.0, 0.5, dt, 4000), dt);
  EXPECT_TRUE(gone.decayed_to_noise);
  // Below three fitted amplitudes the error is unknown.
  EXPECT_EQ(ehatune::Oscillation{}.growth_rate_error, std::numeric_limits<double>::infinity());
}

TEST(ZieglerNichols, WatchSettingsAreValidated) {
  ZieglerNicholsSettings s;
  s.max_watch = 0.0;
  EXPECT_THROW((void)ehatune::ziegler_nichols(ehatune::triple_lag_plant(), s),
               std::invalid_argument);
  s = ZieglerNicholsSettings{};
  s.slope_resolution = -0.01;
  EXPECT_THROW((void)ehatune::ziegler_nichols(ehatune::triple_lag_plant(), s),
               std::invalid_argument);
  s = ZieglerNicholsSettings{};
  s.max_plant_steps = -1.0;
  EXPECT_THROW((void)ehatune::ziegler_nichols(ehatune::triple_lag_plant(), s),
               std::invalid_argument);
  // The budget: 64 runs of the shortest watch plus 16 of the longest.
  const SimConfig sim{0.5, 1e-3, 1e-5};
  EXPECT_DOUBLE_EQ(ehatune::ziegler_nichols_plant_steps(sim, 20.0), 64.0 * 5e4 + 16.0 * 2e6);
  EXPECT_DOUBLE_EQ(ehatune::ziegler_nichols_plant_steps(sim, 0.1), 80.0 * 5e4);
}

}  // namespace
