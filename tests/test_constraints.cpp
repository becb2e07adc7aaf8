// Constraints (Deb's rules), saturation_fraction and the h/10 re-check (issue 11, docs MODEL.md
// "Constraints, scenarios, polish, re-check, identification"): the ranking, the spec keys and
// their errors, constrained jobs on the paper rig (feasible and impossible), determinism across
// thread counts and through a JSON checkpoint. About 1.5 s in all (short paper-rig jobs).

#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "ehatune/core/job.hpp"
#include "ehatune/core/metrics.hpp"
#include "ehatune/core/objective.hpp"
#include "ehatune/core/pso.hpp"
#include "ehatune/wire/job_spec_json.hpp"
#include "ehatune/wire/result_json.hpp"
#include "ehatune/wire/spec_error.hpp"
#include "ehatune/wire/swarm_state_json.hpp"

#include "bitwise_equality.hpp"

namespace {

using ehatune::better;
using ehatune::Constraint;
using ehatune::JobSpec;
using ehatune::Metric;
using ehatune::SimStatus;
using ehatune::Standing;
using ehatune::SwarmState;
using ehatune::TuningControl;
using ehatune::TuningOutcome;
using ehatune::wire::parse_job_spec_text;
using ehatune::wire::SpecError;
using nlohmann::json;

constexpr double kInf = std::numeric_limits<double>::infinity();

TEST(DebOrder, FeasibleBeforeInfeasibleThenCostOrViolation) {
  const Standing feasible_cheap{1.0, 0.0, SimStatus::ok};
  const Standing feasible_dear{2.0, 0.0, SimStatus::ok};
  const Standing slightly_off{0.5, 0.1, SimStatus::ok};
  const Standing far_off{0.1, 2.0, SimStatus::ok};
  const Standing failed_early{2e100, 0.0, SimStatus::diverged};
  const Standing failed_late{1.1e100, 0.0, SimStatus::stroke_limit};
  const Standing empty{kInf, 0.0, SimStatus::ok};
  EXPECT_TRUE(better(feasible_cheap, feasible_dear));
  EXPECT_FALSE(better(feasible_dear, feasible_cheap));
  EXPECT_TRUE(better(feasible_dear, slightly_off));  // feasible first, whatever the cost
  EXPECT_FALSE(better(slightly_off, feasible_dear));
  EXPECT_TRUE(better(slightly_off, far_off));  // infeasible by violation, not cost
  EXPECT_FALSE(better(far_off, slightly_off));
  EXPECT_TRUE(better(far_off, failed_late));  // any successful run beats a failed one
  EXPECT_TRUE(better(failed_late, failed_early));
  EXPECT_TRUE(better(failed_early, empty));
  EXPECT_TRUE(better(far_off, empty));
  // Ties keep the incumbent.
  EXPECT_FALSE(better(feasible_cheap, feasible_cheap));
  EXPECT_FALSE(better(Standing{0.2, 0.1, SimStatus::ok}, slightly_off));
}

TEST(Constraints, ViolationIsScaledByTheLimit) {
  EXPECT_EQ(ehatune::violation(Constraint{Metric::overshoot, true, 3.0}, 4.5), 0.5);
  EXPECT_EQ(ehatune::violation(Constraint{Metric::overshoot, true, 3.0}, 2.0), 0.0);
  EXPECT_EQ(ehatune::violation(Constraint{Metric::overshoot, true, 0.0}, 0.25), 0.25);
  EXPECT_EQ(ehatune::violation(Constraint{Metric::rmse, false, -2.0}, -3.0), 0.5);
  EXPECT_EQ(ehatune::violation(Constraint{Metric::rmse, false, 2.0}, 3.0), 0.0);
}

TEST(Constraints, SaturationFractionCountsSamplesAtTheRails) {
  ehatune::MetricsAccumulator acc(1e-3, 4, std::nullopt);
  acc.add(0.000, 0.0, 0.01, 10.0, true);
  acc.add(0.001, 0.0, 0.01, 3.0, false);
  acc.add(0.002, 0.0, 0.01, -10.0, true);
  acc.add(0.003, 0.0, 0.01, 1.0, false);
  EXPECT_EQ(acc.finish().saturation_fraction, 0.5);
  // A run whose command is pinned at the rails the whole time, and one that never gets there.
  JobSpec hard = parse_job_spec_text(
      R"({"simulation": {"duration": 0.05}, "plant": {"u_max": 0.01},
          "controller": {"type": "pid", "gains": {"kp": 1000, "ki": 0, "kd": 0}}})");
  EXPECT_EQ(ehatune::run_simulation(hard).result.metrics.saturation_fraction, 1.0);
  JobSpec soft = parse_job_spec_text(
      R"({"simulation": {"duration": 0.05},
          "controller": {"type": "pid", "gains": {"kp": 1, "ki": 0, "kd": 0}}})");
  EXPECT_EQ(ehatune::run_simulation(soft).result.metrics.saturation_fraction, 0.0);
}

void expect_rejected(const std::string& text, const std::string& code, const std::string& path) {
  SCOPED_TRACE(text);
  try {
    (void)parse_job_spec_text(text);
    ADD_FAILURE() << "accepted";
  } catch (const SpecError& e) {
    EXPECT_EQ(e.code(), code) << e.what();
    EXPECT_EQ(e.path(), path) << e.what();
  }
}

TEST(ConstraintsSpec, ParsesNormalisesAndNamesTheFaultyPath) {
  const JobSpec s = parse_job_spec_text(
      R"({"tuner": {"constraints": {"settling_time": {"max": 0.2},
                                    "overshoot": {"max": 3, "min": 0.5}},
                    "recheck_tolerance": 0.01}})");
  ASSERT_EQ(s.objective.constraints.size(), 3U);
  EXPECT_EQ(s.objective.constraints[0].metric, Metric::overshoot);
  EXPECT_EQ(s.objective.constraints[2].metric, Metric::settling_time);
  EXPECT_EQ(s.tuner.recheck_tolerance, 0.01);
  const json n = ehatune::wire::to_json(s);
  EXPECT_EQ(n["tuner"]["constraints"],
            (json{{"overshoot", {{"max", 3.0}, {"min", 0.5}}}, {"settling_time", {{"max", 0.2}}}}));
  // The normalised spec reads back to the same constraints.
  const JobSpec back = parse_job_spec_text(n.dump());
  EXPECT_EQ(ehatune::wire::to_json(back), n);
  // Defaults: none, re-check at 1e-3.
  const JobSpec d = parse_job_spec_text("{}");
  EXPECT_TRUE(d.objective.constraints.empty());
  EXPECT_EQ(d.tuner.recheck_tolerance, 1e-3);

  expect_rejected(R"({"tuner": {"constraints": {"overshot": {"max": 3}}}})", "invalid_value",
                  "/tuner/constraints/overshot");
  expect_rejected(R"({"tuner": {"constraints": {"overshoot": {}}}})", "missing_key",
                  "/tuner/constraints/overshoot/max");
  expect_rejected(R"({"tuner": {"constraints": {"overshoot": {"max": 1, "min": 2}}}})",
                  "invalid_value", "/tuner/constraints/overshoot/min");
  expect_rejected(R"({"tuner": {"constraints": {"overshoot": {"below": 2}}}})", "unknown_key",
                  "/tuner/constraints/overshoot/below");
  expect_rejected(R"({"tuner": {"constraints": {"overshoot": {"max": "3"}}}})", "wrong_type",
                  "/tuner/constraints/overshoot/max");
  expect_rejected(R"({"tuner": {"constraints": {"overshoot": {"max": 1e999}}}})", "invalid_value",
                  "/tuner/constraints/overshoot/max");
  expect_rejected(R"({"tuner": {"constraints": [1]}})", "wrong_type", "/tuner/constraints");
  expect_rejected(R"({"reference": {"type": "sine", "amplitude": 0.01, "frequency": 1},
                      "tuner": {"constraints": {"rise_time": {"max": 0.1}}}})",
                  "invalid_value", "/tuner/constraints/rise_time");
  expect_rejected(R"({"tuner": {"recheck_tolerance": -1}})", "out_of_range",
                  "/tuner/recheck_tolerance");
  // Not step-only: fine with a sine.
  EXPECT_NO_THROW((void)parse_job_spec_text(
      R"({"reference": {"type": "sine", "amplitude": 0.01, "frequency": 1},
          "tuner": {"constraints": {"saturation_fraction": {"max": 0.1}}}})"));
}

/// A short PSO job on the paper rig (0.2 s) with the given tuner additions.
JobSpec small_job(const std::string& tuner_extra, int particles = 8, int iterations = 6) {
  return parse_job_spec_text(R"({"simulation": {"duration": 0.2, "trace_points": 0},
      "tuner": {"seed": 7, "particles": )" +
                             std::to_string(particles) + ", \"iterations\": " +
                             std::to_string(iterations) + tuner_extra + "}}");
}

TuningOutcome tune(const JobSpec& spec, std::size_t threads) {
  TuningControl control;
  control.threads = threads;
  return ehatune::run_tuning(spec, control);
}

TEST(ConstrainedJob, OvershootAtMostThreePercentIsMetByTheReturnedGains) {
  const JobSpec spec = small_job(R"(, "constraints": {"overshoot": {"max": 3}})", 30, 30);
  const TuningOutcome out = tune(spec, 2);
  ASSERT_TRUE(out.swarm);
  EXPECT_EQ(out.swarm->gbest_violation, 0.0);
  const json r = ehatune::wire::to_json(out, spec);
  EXPECT_TRUE(r["feasible"].get<bool>()) << r["constraints"].dump();
  const json& c = r["constraints"]["overshoot"]["max"];
  EXPECT_EQ(c["limit"], 3.0);
  EXPECT_LE(c["value"].get<double>(), 3.0);
  EXPECT_EQ(c["margin"].get<double>(), 3.0 - c["value"].get<double>());
  // Simulating the returned gains again meets the constraint.
  JobSpec again = spec;
  again.controller.gains = out.best.controller.gains;
  const auto run = ehatune::run_simulation(again);
  ASSERT_EQ(run.result.status, SimStatus::ok);
  ASSERT_TRUE(run.result.metrics.overshoot_pct);
  EXPECT_LE(*run.result.metrics.overshoot_pct, 3.0);
  EXPECT_EQ(run.evaluation.violation, 0.0);
  // History entries carry the global best's feasibility.
  EXPECT_TRUE(r["history"].back()["gbest_feasible"].get<bool>());
  EXPECT_EQ(r["history"].back()["gbest_violation"], 0.0);
}

TEST(ConstrainedJob, ImpossibleConstraintEndsInfeasibleWithTheLeastViolation) {
  // A 10-90 % rise in 1 microsecond is out of reach for the rig.
  const JobSpec spec = small_job(R"(, "constraints": {"rise_time": {"max": 1e-6}})");
  const TuningOutcome out = tune(spec, 2);
  ASSERT_TRUE(out.swarm);
  const SwarmState& s = *out.swarm;
  EXPECT_GT(s.gbest_violation, 0.0);
  for (std::size_t p = 0; p < s.particles(); ++p) {
    if (s.pbest_status[p] == SimStatus::ok) {
      EXPECT_LE(s.gbest_violation, s.pbest_violations[p]);
    }
  }
  EXPECT_EQ(out.best.evaluation.violation, s.gbest_violation);  // the final run is the gbest's
  const json r = ehatune::wire::to_json(out, spec);
  EXPECT_FALSE(r["feasible"].get<bool>());
  EXPECT_EQ(r["constraints"]["rise_time"]["max"]["violation"].get<double>(), s.gbest_violation);
  EXPECT_LT(r["constraints"]["rise_time"]["max"]["margin"].get<double>(), 0.0);
  EXPECT_FALSE(r["warnings"].empty());
  EXPECT_FALSE(r["history"].back()["gbest_feasible"].get<bool>());
  // The violation of the global best never grows over the run.
  for (std::size_t i = 1; i < out.history.size(); ++i)
    EXPECT_LE(out.history[i].gbest_violation, out.history[i - 1].gbest_violation);
}

TEST(ConstrainedJob, BitIdenticalAcrossThreadsAndThroughAJsonCheckpoint) {
  const JobSpec spec =
      small_job(R"(, "constraints": {"overshoot": {"max": 0.5}, "settling_time": {"max": 0.05}})");
  const TuningOutcome one = tune(spec, 1);
  const TuningOutcome two = tune(spec, 2);
  ehatune::test::expect_same_state(*one.swarm, *two.swarm);
  ehatune::test::expect_same_history(one.history, two.history);

  // Export after iteration 3 as JSON text, resume in a fresh run.
  std::string checkpoint;
  TuningControl first;
  first.threads = 2;
  first.on_iteration = [&](const ehatune::IterationReport& r, const SwarmState& st) {
    if (r.iteration == 3) checkpoint = ehatune::wire::to_json(st).dump();
  };
  (void)ehatune::run_tuning(spec, first);
  ASSERT_FALSE(checkpoint.empty());
  TuningControl resumed;
  resumed.threads = 1;
  resumed.resume = ehatune::wire::swarm_state_from_json(ehatune::wire::parse_json_text(checkpoint));
  const TuningOutcome rest = ehatune::run_tuning(spec, resumed);
  ehatune::test::expect_same_state(*one.swarm, *rest.swarm);
  ASSERT_EQ(rest.history.size(), 3U);
  for (std::size_t i = 0; i < 3; ++i)
    ehatune::test::expect_same_report(one.history[3 + i], rest.history[i]);
}

TEST(ConstrainedJob, CheckpointsWithoutViolationsReadAsFeasible) {
  const JobSpec spec = small_job("");
  const TuningOutcome out = tune(spec, 1);
  json j = ehatune::wire::to_json(*out.swarm);
  j.erase("pbest_violations");
  j.erase("gbest_violation");
  j.erase("stall_reference_violation");
  const SwarmState old = ehatune::wire::swarm_state_from_json(j);
  ehatune::test::expect_same_state(*out.swarm, old);  // unconstrained: every violation is 0
}

TEST(Recheck, FinalGainsAtATenthOfTheStep) {
  const JobSpec spec = small_job("");
  const TuningOutcome out = tune(spec, 2);
  ASSERT_TRUE(out.recheck);
  const ehatune::Recheck& r = *out.recheck;
  EXPECT_EQ(r.step, spec.simulation.step / 10.0);
  EXPECT_EQ(r.cost, out.best.evaluation.cost);
  // The fine run is a separate simulation of the same gains at h/10.
  JobSpec fine = spec;
  fine.simulation.step = spec.simulation.step / 10.0;
  fine.controller.gains = out.best.controller.gains;
  EXPECT_EQ(r.cost_fine, ehatune::run_simulation(fine).evaluation.cost);
  EXPECT_EQ(r.rel, std::abs(r.cost_fine - r.cost) / r.cost);
  EXPECT_GT(r.rel, 0.0);  // not the same number: h/10 really ran
  EXPECT_LT(r.rel, 1e-2);
  const json j = ehatune::wire::to_json(out, spec);
  EXPECT_EQ(j["recheck"]["cost_fine"], r.cost_fine);
  EXPECT_EQ(j["recheck"]["exceeded"], r.rel > 1e-3);

  // A tolerance below the difference warns; 0 switches the re-check off.
  const JobSpec strict = small_job(R"(, "recheck_tolerance": 1e-300)");
  const json w = ehatune::wire::to_json(tune(strict, 2), strict);
  EXPECT_TRUE(w["recheck"]["exceeded"].get<bool>());
  ASSERT_EQ(w["warnings"].size(), 1U);
  EXPECT_NE(w["warnings"][0].get<std::string>().find("recheck"), std::string::npos);
  const JobSpec off = small_job(R"(, "recheck_tolerance": 0)");
  const TuningOutcome none = tune(off, 2);
  EXPECT_FALSE(none.recheck);
  EXPECT_FALSE(ehatune::wire::to_json(none, off).contains("recheck"));
  // The re-check adds fields only: the tuning itself is the same.
  ehatune::test::expect_same_state(*out.swarm, *none.swarm);
}

}  // namespace
