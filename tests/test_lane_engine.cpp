// The lane engine (lane_engine.hpp): candidates in SIMD lanes give the scalar path's bits on
// every Highway target this CPU supports, whichever lane or group they run in; statuses,
// times and penalties stay per lane; the regularised root's Newton method is accurate to
// rounding. Wall time: about 2 s (short runs of 0.1 s simulated).

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "bitwise_equality.hpp"
#include "ehatune/core/batch_evaluator.hpp"
#include "ehatune/core/job.hpp"
#include "ehatune/core/lane_engine.hpp"
#include "ehatune/core/simulator.hpp"

namespace {

using namespace ehatune;
using ehatune::test::same_bits;

bool same_optional(const std::optional<double>& a, const std::optional<double>& b) {
  return a.has_value() == b.has_value() && (!a || same_bits(*a, *b));
}

/// Every field of two runs, doubles bit for bit.
void expect_same_run(const SimResult& a, const SimResult& b, const std::string& what) {
  EXPECT_EQ(a.status, b.status) << what;
  EXPECT_EQ(a.message, b.message) << what;
  EXPECT_TRUE(same_bits(a.time_reached, b.time_reached)) << what;
  EXPECT_EQ(a.plant_steps, b.plant_steps) << what;
  const Metrics& m = a.metrics;
  const Metrics& n = b.metrics;
  EXPECT_TRUE(same_bits(m.rmse, n.rmse)) << what << ": rmse " << m.rmse << " vs " << n.rmse;
  EXPECT_TRUE(same_bits(m.iae, n.iae)) << what;
  EXPECT_TRUE(same_bits(m.ise, n.ise)) << what;
  EXPECT_TRUE(same_bits(m.itae, n.itae)) << what;
  EXPECT_TRUE(same_bits(m.max_abs_error, n.max_abs_error)) << what;
  EXPECT_TRUE(same_bits(m.control_effort, n.control_effort)) << what;
  EXPECT_TRUE(same_bits(m.chattering, n.chattering)) << what;
  EXPECT_EQ(m.samples, n.samples) << what;
  EXPECT_TRUE(same_optional(m.overshoot_pct, n.overshoot_pct)) << what;
  EXPECT_TRUE(same_optional(m.rise_time, n.rise_time)) << what;
  EXPECT_TRUE(same_optional(m.settling_time, n.settling_time)) << what;
  EXPECT_TRUE(same_optional(m.steady_state_error, n.steady_state_error)) << what;
  ASSERT_EQ(a.trace.size(), b.trace.size()) << what;
  for (std::size_t i = 0; i < a.trace.size(); ++i) {
    EXPECT_TRUE(same_bits(a.trace[i].x_p, b.trace[i].x_p) && same_bits(a.trace[i].u, b.trace[i].u))
        << what << " trace " << i;
  }
}

SimConfig short_run() {
  SimConfig c;
  c.duration = 0.1;
  return c;
}

/// Rigs the lanes carry: the reference rig, one with friction and leakage, one whose stroke
/// (5 mm) is shorter than the 10 mm step (end stop), one whose valve is far too fast for
/// h = 1e-5 (RK4 unstable: the state blows up to non-finite).
std::vector<EhaPlant> rigs() {
  RigParams friction;
  friction.F_c = 200.0;
  friction.F_s = 300.0;
  friction.C_i = 2e-12;
  friction.C_e = 1e-13;
  friction.M = 80.0;
  RigParams short_stroke;
  short_stroke.x_s = 0.005;
  RigParams unstable;
  unstable.w_n = 2e6;
  unstable.x_s = 1e300;  // no end stop in reach: the state overflows to non-finite
  return {EhaPlant(RigParams{}), EhaPlant(friction), EhaPlant(short_stroke), EhaPlant(unstable)};
}

ControllerParams params(ControllerType type, double kp, double ki, double kd) {
  ControllerParams p;
  p.type = type;
  p.gains = PidGains{kp, ki, kd};
  p.nominal = derive_nominal(RigParams{});
  return p;
}

/// A mix of PID and SMC candidates on all rigs: healthy, chattering, sluggish, failing.
struct Candidates {
  std::vector<EhaPlant> plants = rigs();
  std::vector<Controller> controllers;
  std::vector<LaneCandidate> lanes;
  explicit Candidates(double tc) {
    const std::vector<ControllerParams> gains = {
        params(ControllerType::smc_pid, 1020.0, 6.8e4, 3.876),
        params(ControllerType::pid, 1020.0, 6.8e4, 3.876),
        params(ControllerType::smc_pid, 2500.0, 1e3, 0.5),
        params(ControllerType::pid, 300.0, 0.0, 0.0),
        params(ControllerType::smc_pid, 50.0, 9e4, 19.0),
        params(ControllerType::pid, 2900.0, 9e4, 0.02),
    };
    for (const ControllerParams& p : gains) controllers.emplace_back(p, tc);
    // 24 lanes: two groups (16 + 8), every rig with every controller.
    for (std::size_t r = 0; r < plants.size(); ++r)
      for (std::size_t c = 0; c < controllers.size(); ++c)
        lanes.push_back(LaneCandidate{&plants[r], &controllers[c]});
  }
};

// The same candidates through the scalar path and through every target, in two orders.
TEST(LaneEngine, EveryTargetAndTheScalarPathGiveTheSameBits) {
  const SimConfig cfg = short_run();
  const Candidates cand(cfg.control_period);
  const Reference ref = StepReference{0.01, 0.0};
  SimOptions opt;
  opt.trace_points = 50;
  std::vector<SimResult> scalar;
  for (const LaneCandidate& l : cand.lanes) {
    scalar.push_back(detail::simulate_scalar(*l.plant, *l.controller, ref, cfg, opt));
  }
  const std::vector<std::int64_t> targets = lane_targets::available();
  ASSERT_FALSE(targets.empty());
  std::printf("targets:");
  for (std::int64_t t : targets) std::printf(" %s", lane_targets::name(t).c_str());
  std::printf(" (dispatching to %s, group width %zu)\n", lane_target_name().c_str(),
              lane_group_width());
  for (std::int64_t target : targets) {
    lane_targets::force(target);
    const std::string name = lane_targets::name(target);
    ASSERT_EQ(lane_target_name(), name);
    std::vector<SimResult> lanes(cand.lanes.size());
    simulate_lanes(cand.lanes, ref, cfg, opt, lanes);
    for (std::size_t i = 0; i < lanes.size(); ++i) {
      expect_same_run(lanes[i], scalar[i], name + " lane " + std::to_string(i));
    }
    // Reversed: every candidate in another lane and group.
    std::vector<LaneCandidate> reversed(cand.lanes.rbegin(), cand.lanes.rend());
    std::vector<SimResult> back(reversed.size());
    simulate_lanes(reversed, ref, cfg, opt, back);
    for (std::size_t i = 0; i < back.size(); ++i) {
      expect_same_run(back[back.size() - 1 - i], scalar[i],
                      name + " reversed lane " + std::to_string(i));
    }
  }
  lane_targets::force(0);
  // simulate() is a group of one in the lane engine.
  for (std::size_t i = 0; i < cand.lanes.size(); i += 5) {
    const LaneCandidate& l = cand.lanes[i];
    expect_same_run(simulate(*l.plant, *l.controller, ref, cfg, opt), scalar[i],
                    "simulate " + std::to_string(i));
  }
}

// A sine reference (SMC reads x_r''') through the lanes, against the scalar path.
TEST(LaneEngine, SineReferenceMatchesScalarPath) {
  const SimConfig cfg = short_run();
  const Candidates cand(cfg.control_period);
  const Reference ref = SineReference{0.005, 5.0};
  std::vector<SimResult> lanes(cand.lanes.size());
  simulate_lanes(cand.lanes, ref, cfg, {}, lanes);
  for (std::size_t i = 0; i < lanes.size(); ++i) {
    const LaneCandidate& l = cand.lanes[i];
    expect_same_run(lanes[i], detail::simulate_scalar(*l.plant, *l.controller, ref, cfg),
                    "sine lane " + std::to_string(i));
  }
}

// One group mixing healthy, end-stop and diverging lanes: each keeps its own status, time and
// penalty, and the healthy lanes are unaffected by their neighbours.
TEST(LaneEngine, MixedGroupKeepsStatusTimeAndPenaltyPerLane) {
  const SimConfig cfg = short_run();
  const std::vector<EhaPlant> plants = rigs();
  const Controller smc(params(ControllerType::smc_pid, 1020.0, 6.8e4, 3.876), cfg.control_period);
  const Reference ref = StepReference{0.01, 0.0};
  // healthy, end stop, diverging, healthy with friction, end stop, diverging, healthy
  const std::vector<std::size_t> rig_of = {0, 2, 3, 1, 2, 3, 0};
  std::vector<LaneCandidate> lanes;
  for (std::size_t r : rig_of) lanes.push_back(LaneCandidate{&plants[r], &smc});
  std::vector<SimResult> out(lanes.size());
  simulate_lanes(lanes, ref, cfg, {}, out);
  const Objective objective;
  for (std::size_t i = 0; i < lanes.size(); ++i) {
    const SimResult alone = detail::simulate_scalar(*lanes[i].plant, smc, ref, cfg);
    expect_same_run(out[i], alone, "lane " + std::to_string(i));
    const Evaluation e = evaluate_cost(objective, out[i], cfg.duration);
    switch (rig_of[i]) {
      case 0:
      case 1:
        EXPECT_EQ(out[i].status, SimStatus::ok) << i;
        EXPECT_EQ(out[i].plant_steps, 10000u) << i;
        EXPECT_LT(e.cost, 0.01) << i;
        break;
      case 2:
        EXPECT_EQ(out[i].status, SimStatus::stroke_limit) << i << ": " << out[i].message;
        break;
      case 3:
        EXPECT_EQ(out[i].status, SimStatus::diverged) << i << ": " << out[i].message;
        break;
    }
    if (out[i].status != SimStatus::ok) {
      EXPECT_LT(out[i].time_reached, cfg.duration) << i;
      EXPECT_GT(out[i].time_reached, 0.0) << i;
      EXPECT_LT(out[i].plant_steps, 10000u) << i;
      EXPECT_EQ(e.status, out[i].status);
      EXPECT_TRUE(same_bits(e.cost, kFailurePenalty * (2.0 - out[i].time_reached / cfg.duration)))
          << i;
    }
  }
  // Same rig, same controller: the same run wherever it sits in the group.
  EXPECT_TRUE(same_bits(out[0].metrics.rmse, out[6].metrics.rmse));
  EXPECT_TRUE(same_bits(out[1].time_reached, out[4].time_reached));
  EXPECT_TRUE(same_bits(out[2].time_reached, out[5].time_reached));
}

// A raised cancel token stops every lane of the group: cancelled at t = 0, the default penalty.
TEST(LaneEngine, CancelledGroupReportsEveryLaneCancelled) {
  const SimConfig cfg = short_run();
  const Candidates cand(cfg.control_period);
  SimOptions opt;
  opt.cancel = CancelToken();
  opt.cancel->cancel();
  std::vector<SimResult> out(cand.lanes.size());
  simulate_lanes(cand.lanes, StepReference{0.01, 0.0}, cfg, opt, out);
  for (const SimResult& r : out) {
    EXPECT_EQ(r.status, SimStatus::cancelled);
    EXPECT_EQ(r.time_reached, 0.0);
    EXPECT_EQ(r.plant_steps, 0u);
  }
}

TEST(LaneEngine, RejectsMismatchedSpans) {
  const SimConfig cfg = short_run();
  const Candidates cand(cfg.control_period);
  std::vector<SimResult> out(2);
  EXPECT_THROW(simulate_lanes(cand.lanes, StepReference{}, cfg, {}, out), std::invalid_argument);
  const std::vector<LaneCandidate> null_lane(1);
  std::vector<SimResult> one(1);
  EXPECT_THROW(simulate_lanes(null_lane, StepReference{}, cfg, {}, one), std::invalid_argument);
}

// The tuning problem's batch (lanes) equals evaluate() per candidate, for any thread count.
TEST(LaneEngine, TuningBatchEqualsSingleEvaluationsForAnyThreadCount) {
  JobSpec spec;
  spec.simulation = short_run();
  const ControllerTuningProblem<EhaPlant> problem = make_tuning_problem(spec);
  EXPECT_EQ(problem.preferred_batch(), lane_group_width());
  // 30 candidates across the box, kd = 0 (unusable SMC) among them.
  std::vector<double> xs;
  for (std::size_t i = 0; i < 30; ++i) {
    const double f = static_cast<double>(i) / 29.0;
    xs.insert(xs.end(), {1.0 + 2999.0 * f, 1e5 * (1.0 - f), i == 7 ? 0.0 : 0.01 + 19.99 * f * f});
  }
  std::vector<Evaluation> single;
  for (std::size_t i = 0; i < 30; ++i) {
    single.push_back(problem.evaluate(std::span<const double>(xs).subspan(i * 3, 3)));
  }
  EXPECT_EQ(single[7].status, SimStatus::diverged);
  for (std::size_t threads : {1u, 2u, 8u}) {
    const BatchEvaluator evaluator(threads);
    std::vector<Evaluation> batch(30);
    evaluator.evaluate(problem, xs, batch);
    for (std::size_t i = 0; i < 30; ++i) {
      EXPECT_TRUE(same_bits(batch[i].cost, single[i].cost))
          << threads << " threads, candidate " << i;
      EXPECT_EQ(batch[i].status, single[i].status);
      EXPECT_EQ(batch[i].plant_steps, single[i].plant_steps);
    }
  }
}

// inverse_fourth_root against a long-double reference over whole exponent periods of the
// plant's range (delta^2 = 1e8 to (10 Ps)^2), and r(dp) against MODEL.md's exact formula.
TEST(LaneEngine, NewtonRootIsAccurateToRounding) {
  double worst = 0.0;
  for (int i = 0; i <= 200000; ++i) {
    const double x = 1e8 * std::pow(1e8, static_cast<double>(i) / 200000.0);
    const long double exact = std::pow(static_cast<long double>(x), -0.25L);
    const double rel = static_cast<double>(std::fabs((inverse_fourth_root(x) - exact) / exact));
    worst = std::max(worst, rel);
  }
  std::printf("inverse_fourth_root: worst relative error %.3g\n", worst);
  EXPECT_LT(worst, 4e-16);
  const EhaPlant plant{RigParams{}};
  double worst_r = 0.0;
  for (int i = -2000; i <= 2000; ++i) {
    const double dp = 2e7 * std::sinh(static_cast<double>(i) / 200.0) / std::sinh(10.0);
    const double exact = dp / std::sqrt(std::sqrt(dp * dp + 1e8));
    if (exact == 0.0) {
      EXPECT_EQ(plant.regularised_root(dp), 0.0);
      continue;
    }
    worst_r = std::max(worst_r, std::abs(plant.regularised_root(dp) - exact) / std::abs(exact));
  }
  std::printf("regularised_root: worst relative deviation from dp/sqrt(sqrt(dp^2+delta^2)) %.3g\n",
              worst_r);
  EXPECT_LT(worst_r, 8e-16);
}

}  // namespace
