// simulate() (MODEL.md "Closed loop"): zero-order-hold loop on EhaPlant and on LinearPlant,
// failure statuses and their cost, trace decimation, config validation, cancellation.

#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <utility>

#include "ehatune/core/controller.hpp"
#include "ehatune/core/eha_plant.hpp"
#include "ehatune/core/linear_plant.hpp"
#include "ehatune/core/objective.hpp"
#include "ehatune/core/rig_params.hpp"
#include "ehatune/core/simulator.hpp"

namespace {

using ehatune::Controller;
using ehatune::ControllerParams;
using ehatune::ControllerType;
using ehatune::EhaPlant;
using ehatune::PidGains;
using ehatune::RigParams;
using ehatune::SimConfig;
using ehatune::SimResult;
using ehatune::SimStatus;
using ehatune::StepReference;

ControllerParams pid(double kp, double ki = 0.0, double kd = 0.0, double u_max = 10.0) {
  ControllerParams p;
  p.type = ControllerType::pid;
  p.gains = PidGains{kp, ki, kd};
  p.u_max = u_max;
  return p;
}

ControllerParams smc(double kp, double ki, double kd) {
  ControllerParams p;
  p.type = ControllerType::smc_pid;
  p.gains = PidGains{kp, ki, kd};
  p.nominal = ehatune::derive_nominal(RigParams{});
  return p;
}

TEST(Simulator, ProportionalControlReachesTheStep) {
  // The rig integrates (velocity ~ c/b per volt), so P control has no steady-state error; with
  // kp = 500 the loop time constant is 1/(kp c/b) ~ 0.04 s, settled well before 0.5 s.
  const EhaPlant plant{RigParams{}};
  const SimConfig cfg;  // 0.5 s, T_c 1e-3, h 1e-5
  const SimResult r =
      simulate(plant, Controller(pid(500.0), cfg.control_period), StepReference{0.01, 0.0}, cfg);
  ASSERT_EQ(r.status, SimStatus::ok) << r.message;
  EXPECT_TRUE(r.message.empty());
  EXPECT_NEAR(r.time_reached, 0.5, 1e-12);
  EXPECT_EQ(r.plant_steps, 50000U);
  EXPECT_EQ(r.metrics.samples, 500U);
  ASSERT_TRUE(r.metrics.steady_state_error.has_value());
  EXPECT_LT(std::abs(*r.metrics.steady_state_error), 1e-6);  // 1e-4 of the step
  ASSERT_TRUE(r.metrics.settling_time.has_value());
  EXPECT_LT(*r.metrics.settling_time, 0.3);
  EXPECT_GT(r.metrics.rmse, 0.0);
  std::printf("measured: P(500) step: sse %.3g m, settling %.4g s, rmse %.6g m\n",
              *r.metrics.steady_state_error, *r.metrics.settling_time, r.metrics.rmse);
}

/// Checks a failed run: status, penalty cost and no NaN anywhere.
void expect_failure_costs_penalty(const SimResult& r, double duration) {
  EXPECT_TRUE(r.status == SimStatus::diverged || r.status == SimStatus::stroke_limit)
      << "status " << ehatune::to_string(r.status);
  EXPECT_FALSE(r.message.empty());
  EXPECT_GE(r.time_reached, 0.0);
  EXPECT_LT(r.time_reached, duration);
  const ehatune::Evaluation ev = ehatune::evaluate_cost(ehatune::Objective{}, r, duration);
  EXPECT_TRUE(std::isfinite(ev.cost));
  // kFailurePenalty (2 - t_reached / T)
  EXPECT_GE(ev.cost, ehatune::kFailurePenalty);
  EXPECT_DOUBLE_EQ(ev.cost, ehatune::kFailurePenalty * (2.0 - r.time_reached / duration));
  EXPECT_EQ(ev.status, r.status);
  EXPECT_FALSE(std::isnan(r.metrics.rmse));
  EXPECT_FALSE(std::isnan(r.metrics.iae));
  EXPECT_FALSE(std::isnan(r.metrics.control_effort));
}

TEST(Simulator, HugeGainsOnTheRigAreABoundedRelayNotAFailure) {
  // Saturation at +-u_max turns a huge-gain loop into a relay: the piston speed is bounded by
  // (c/b) u_max ~ 0.49 m/s and the command always pushes towards the target, so the piston
  // chatters around it. These runs are legitimately ok, with a finite cost below the penalty.
  const EhaPlant plant{RigParams{}};
  const SimConfig cfg;
  for (const ControllerParams& p : {pid(1e7), pid(1e7, 1e9, 1e3), smc(1e7, 1e9, 1e-3)}) {
    SimResult r;
    ASSERT_NO_THROW(
        r = simulate(plant, Controller(p, cfg.control_period), StepReference{0.01, 0.0}, cfg));
    EXPECT_EQ(r.status, SimStatus::ok) << r.message;
    EXPECT_LT(r.metrics.max_abs_error, 0.011);  // never far from the 0.01 m step
    const ehatune::Evaluation ev = ehatune::evaluate_cost(ehatune::Objective{}, r, cfg.duration);
    EXPECT_EQ(ev.status, SimStatus::ok);
    EXPECT_TRUE(std::isfinite(ev.cost));
    EXPECT_LT(ev.cost, 0.011);
    std::printf("measured: %s kp %.3g ki %.3g kd %.3g -> %s, rmse %.6g\n",
                std::string(ehatune::to_string(p.type)).c_str(), p.gains.kp, p.gains.ki, p.gains.kd,
                std::string(ehatune::to_string(r.status)).c_str(), r.metrics.rmse);
  }
}

TEST(Simulator, AbsurdGainsThatFailCostThePenalty) {
  const EhaPlant plant{RigParams{}};
  const SimConfig cfg;
  // Positive feedback: the PID drives the piston into the end stop (~0.25 s at ~0.4 m/s).
  SimResult r;
  ASSERT_NO_THROW(r = simulate(plant, Controller(pid(-1e7), cfg.control_period),
                               StepReference{0.01, 0.0}, cfg));
  EXPECT_EQ(r.status, SimStatus::stroke_limit);
  expect_failure_costs_penalty(r, cfg.duration);
  std::printf("measured: PID kp=-1e7 -> %s (%s)\n",
              std::string(ehatune::to_string(r.status)).c_str(), r.message.c_str());

  // SMC with a huge surface and a reaching gain of the wrong sign.
  ControllerParams bad_smc = smc(1e7, 0.0, 1e-3);
  bad_smc.smc.lambda = -1e6;
  ASSERT_NO_THROW(
      r = simulate(plant, Controller(bad_smc, cfg.control_period), StepReference{0.01, 0.0}, cfg));
  EXPECT_EQ(r.status, SimStatus::stroke_limit);
  expect_failure_costs_penalty(r, cfg.duration);

  // An open-loop unstable plant x' = 1000 x + u overflows: diverged.
  Eigen::Matrix<double, 1, 1> a;
  a << 1000.0;
  const ehatune::LinearPlant<1> unstable(a, Eigen::Matrix<double, 1, 1>(1.0),
                                         Eigen::Matrix<double, 1, 1>(1.0));
  const SimConfig one_second{1.0, 1e-3, 1e-4};
  ASSERT_NO_THROW(
      r = simulate(unstable, Controller(pid(1.0), 1e-3), StepReference{1.0, 0.0}, one_second));
  EXPECT_EQ(r.status, SimStatus::diverged);
  expect_failure_costs_penalty(r, one_second.duration);
}

TEST(Simulator, NonFiniteMetricOfAnOkRunCostsThePenalty) {
  // P gain 1e7 on 1/(s+1)^3 with a 1e300 V "limit": the loop is violently unstable, the position
  // saturates near 1e298 (finite, no stroke on this plant), and sum e^2 overflows. The simulator
  // reports ok; the objective turns the infinite RMSE into a diverged penalty.
  const auto plant = ehatune::triple_lag_plant();
  const SimConfig cfg{10.0, 1e-3, 1e-4};
  const SimResult r = simulate(plant, Controller(pid(1e7, 0.0, 0.0, 1e300), cfg.control_period),
                               StepReference{1.0, 0.0}, cfg);
  EXPECT_EQ(r.status, SimStatus::ok);
  EXPECT_TRUE(std::isinf(r.metrics.rmse));
  const ehatune::Evaluation ev = ehatune::evaluate_cost(ehatune::Objective{}, r, cfg.duration);
  EXPECT_EQ(ev.status, SimStatus::diverged);
  EXPECT_TRUE(std::isfinite(ev.cost));
  EXPECT_GE(ev.cost, ehatune::kFailurePenalty);
}

TEST(Simulator, TraceDecimationRespectsTracePoints) {
  const EhaPlant plant{RigParams{}};
  const SimConfig cfg{0.1, 1e-3, 1e-5};  // N = 100
  const Controller c(pid(500.0), cfg.control_period);
  for (std::size_t max_points : {1U, 7U, 33U, 99U, 100U, 250U}) {
    ehatune::SimOptions opt;
    opt.trace_points = max_points;
    const SimResult r = simulate(plant, c, StepReference{0.01, 0.0}, cfg, opt);
    ASSERT_EQ(r.status, SimStatus::ok);
    const std::size_t stride = ehatune::trace_stride(100, max_points);
    EXPECT_LE(r.trace.size(), max_points) << "max " << max_points;
    EXPECT_EQ(r.trace.size(), (100 + stride - 1) / stride) << "max " << max_points;
    ASSERT_FALSE(r.trace.empty());
    EXPECT_EQ(r.trace.front().t, 0.0);
    for (std::size_t i = 1; i < r.trace.size(); ++i) {
      EXPECT_NEAR(r.trace[i].t - r.trace[i - 1].t, static_cast<double>(stride) * 1e-3, 1e-12);
    }
    for (const auto& p : r.trace) EXPECT_NEAR(p.e, p.x_r - p.x_p, 1e-15);
  }
  EXPECT_EQ(ehatune::trace_stride(100, 7), 15U);  // ceil(100/7)
  EXPECT_EQ(ehatune::trace_stride(100, 100), 1U);
  const SimResult none = simulate(plant, c, StepReference{0.01, 0.0}, cfg);
  EXPECT_TRUE(none.trace.empty());
}

TEST(Simulator, ValidateRejectsIncommensurateTiming) {
  EXPECT_NO_THROW(ehatune::validate(SimConfig{}));
  EXPECT_NO_THROW(ehatune::validate(SimConfig{0.3, 1e-3, 1e-4}));
  try {
    ehatune::validate(SimConfig{0.5, 1e-3, 3e-4});  // T_c / h = 3.33
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("control_period / step"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ehatune::validate(SimConfig{0.5, 1e-5, 1e-3}), std::invalid_argument);  // h > T_c
  EXPECT_THROW(ehatune::validate(SimConfig{0.5005, 1e-3, 1e-5}), std::invalid_argument);
  EXPECT_THROW(ehatune::validate(SimConfig{0.0, 1e-3, 1e-5}), std::invalid_argument);
  EXPECT_THROW(ehatune::validate(SimConfig{0.5, -1e-3, 1e-5}), std::invalid_argument);
  const EhaPlant plant{RigParams{}};
  EXPECT_THROW((void)simulate(plant, Controller(pid(1.0), 1e-3), StepReference{},
                              SimConfig{0.5, 1e-3, 3e-4}),
               std::invalid_argument);
}

TEST(Simulator, CancelledBeforeTheStart) {
  const EhaPlant plant{RigParams{}};
  ehatune::SimOptions opt;
  opt.cancel.emplace();
  opt.cancel->cancel();
  const SimResult r =
      simulate(plant, Controller(pid(500.0), 1e-3), StepReference{}, SimConfig{}, opt);
  EXPECT_EQ(r.status, SimStatus::cancelled);
  EXPECT_EQ(r.time_reached, 0.0);
  EXPECT_EQ(r.plant_steps, 0U);
  EXPECT_EQ(r.metrics.samples, 0U);
  const ehatune::Evaluation ev = ehatune::evaluate_cost(ehatune::Objective{}, r, 0.5);
  EXPECT_EQ(ev.status, SimStatus::cancelled);
  EXPECT_GE(ev.cost, ehatune::kFailurePenalty);
}

/// A plant that raises a cancel token once its derivative has been evaluated `limit` times.
class CancellingPlant {
 public:
  using State = EhaPlant::State;
  CancellingPlant(const EhaPlant& inner, ehatune::CancelToken token, std::size_t limit)
      : inner_(inner), token_(std::move(token)), limit_(limit) {}
  [[nodiscard]] State initial_state() const { return inner_.initial_state(); }
  [[nodiscard]] State derivative(const State& x, double u) const {
    if (++calls_ == limit_) token_.cancel();
    return inner_.derivative(x, u);
  }
  [[nodiscard]] double position(const State& x) const { return EhaPlant::position(x); }
  [[nodiscard]] double velocity(const State& x) const { return EhaPlant::velocity(x); }
  [[nodiscard]] double acceleration(const State& x) const { return inner_.acceleration(x); }
  [[nodiscard]] bool at_stroke_limit(const State& x) const { return inner_.at_stroke_limit(x); }

 private:
  const EhaPlant& inner_;
  ehatune::CancelToken token_;
  std::size_t limit_;
  mutable std::size_t calls_ = 0;
};

TEST(Simulator, CancelledDuringTheRunStopsAtTheNextSample) {
  // 4 derivative calls per RK4 step, 100 steps per period: the 1001st call is in period 2 (k = 2),
  // so the check at t_3 = 3 ms stops the run.
  const EhaPlant inner{RigParams{}};
  ehatune::SimOptions opt;
  opt.cancel.emplace();
  const CancellingPlant plant(inner, *opt.cancel, 1001);
  const SimResult r =
      simulate(plant, Controller(pid(500.0), 1e-3), StepReference{}, SimConfig{}, opt);
  EXPECT_EQ(r.status, SimStatus::cancelled);
  EXPECT_NEAR(r.time_reached, 3e-3, 1e-15);
  EXPECT_EQ(r.plant_steps, 300U);
  EXPECT_EQ(r.metrics.samples, 3U);
}

TEST(Simulator, LinearPlantProportionalSteadyStateError) {
  // 1/(s+1)^3 under P control: DC loop gain K, so e_ss = A / (1 + K) (the hold does not change the
  // DC gain). Closed-loop poles -1 - K^(1/3), -1 + K^(1/3) e^(+-i pi/3): slowest decay
  // 1 - K^(1/3)/2 (0.37 1/s at K = 2), so the transient is ~1e-9 over the last 10 % of 60 s.
  const auto plant = ehatune::triple_lag_plant();
  const SimConfig cfg{60.0, 1e-3, 1e-4};
  const double amplitude = 0.5;
  for (double k : {0.5, 2.0, 4.0}) {
    const SimResult r = simulate(plant, Controller(pid(k, 0.0, 0.0, 1e9), cfg.control_period),
                                 StepReference{amplitude, 0.0}, cfg);
    ASSERT_EQ(r.status, SimStatus::ok) << r.message;
    ASSERT_TRUE(r.metrics.steady_state_error.has_value());
    const double decay = 1.0 - std::cbrt(k) / 2.0;
    const double transient = amplitude * 10.0 * std::exp(-decay * 54.0);
    EXPECT_NEAR(*r.metrics.steady_state_error, amplitude / (1.0 + k), 1e-8 + transient)
        << "K = " << k;
  }
}

TEST(Simulator, StatusNames) {
  EXPECT_EQ(ehatune::to_string(SimStatus::ok), "ok");
  EXPECT_EQ(ehatune::to_string(SimStatus::diverged), "diverged");
  EXPECT_EQ(ehatune::to_string(SimStatus::stroke_limit), "stroke_limit");
  EXPECT_EQ(ehatune::to_string(SimStatus::cancelled), "cancelled");
}

}  // namespace
