// JSON form of results (spec/result_json.hpp) and the exact swarm-state round trip
// (spec/swarm_state_json.hpp): a swarm exported to JSON text and restored continues
// bit-identically.

#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <span>
#include <string>
#include <vector>

#include "ehatune/core/batch_evaluator.hpp"
#include "ehatune/core/job.hpp"
#include "ehatune/core/pso.hpp"
#include "ehatune/core/tuning_problem.hpp"
#include "ehatune/core/ziegler_nichols.hpp"
#include "ehatune/wire/core_documents.hpp"
#include "ehatune/wire/documents.hpp"
#include "ehatune/wire/enum_names.hpp"
#include "ehatune/wire/job_spec_json.hpp"
#include "ehatune/wire/result_json.hpp"
#include "ehatune/wire/spec_error.hpp"
#include "ehatune/wire/swarm_state_json.hpp"

#include "bitwise_equality.hpp"

namespace {

using ehatune::test::expect_same_state;
using ehatune::test::same_bits;

using ehatune::BatchEvaluator;
using ehatune::ParticleSwarm;
using ehatune::PsoSettings;
using ehatune::SearchBox;
using ehatune::SimStatus;
using ehatune::SwarmState;
using ehatune::wire::SpecError;
using nlohmann::json;

constexpr double kInf = std::numeric_limits<double>::infinity();

std::set<std::string> keys_of(const json& object) {
  std::set<std::string> keys;
  for (const auto& [key, value] : object.items()) keys.insert(key);
  return keys;
}

/// to_json -> text -> parse -> swarm_state_from_json.
SwarmState through_text(const SwarmState& s) {
  const std::string text = ehatune::wire::to_json(s).dump();
  return ehatune::wire::swarm_state_from_json(ehatune::wire::parse_json_text(text));
}

/// A shifted, rotated-ish quadratic with awkward digits, and a "failure" region, so costs and
/// positions have full-precision bits and some statuses are not ok.
class TestProblem final : public ehatune::Problem {
 public:
  [[nodiscard]] std::size_t dimension() const override { return 3; }
  [[nodiscard]] ehatune::Evaluation evaluate(std::span<const double> x) const override {
    const double a = x[0] - 1.0 / 3.0;
    const double b = x[1] + std::sqrt(2.0);
    const double c = x[2] - 0.1;
    if (x[0] > 4.5) return {ehatune::kFailurePenalty * (2.0 - x[0] / 10.0), SimStatus::diverged};
    return {a * a + 3.0 * b * b + 0.5 * c * c + 0.3 * a * b + std::sin(5.0 * c) * 0.01,
            SimStatus::ok};
  }
};

PsoSettings test_settings() {
  PsoSettings s;
  s.particles = 7;
  s.iterations = 12;
  s.seed = 0xDEADBEEFCAFEULL;
  return s;
}
SearchBox test_box() {
  return SearchBox{{-5.0, -5.0, -5.0}, {5.0, 5.0, 5.0}};
}

// ---------------------------------------------------------------------------------------------
// results

TEST(ResultJson, MetricsWithoutStepFieldsAreNull) {
  ehatune::Metrics m;
  m.rmse = 0.25;
  m.iae = 1.0 / 3.0;
  m.ise = 2.0;
  m.itae = 3.0;
  m.max_abs_error = 0.5;
  m.control_effort = 7.0;
  m.chattering = 8.0;
  m.samples = 500;
  const json j = ehatune::wire::to_json(m);
  EXPECT_EQ(keys_of(j),
            (std::set<std::string>{"rmse", "iae", "ise", "itae", "max_abs_error", "control_effort",
                                   "chattering", "samples", "overshoot", "rise_time",
                                   "settling_time", "steady_state_error", "saturation_fraction"}));
  EXPECT_EQ(j["rmse"].get<double>(), 0.25);
  EXPECT_EQ(j["iae"].get<double>(), 1.0 / 3.0);
  EXPECT_EQ(j["samples"].get<std::size_t>(), 500U);
  EXPECT_TRUE(j["samples"].is_number_unsigned());
  EXPECT_TRUE(j["overshoot"].is_null());
  EXPECT_TRUE(j["rise_time"].is_null());
  EXPECT_TRUE(j["settling_time"].is_null());
  EXPECT_TRUE(j["steady_state_error"].is_null());

  m.overshoot_pct = 12.5;
  m.rise_time = 0.02;
  m.steady_state_error = -1e-5;  // settling_time still absent: never settled
  const json s = ehatune::wire::to_json(m);
  EXPECT_EQ(s["overshoot"].get<double>(), 12.5);
  EXPECT_EQ(s["rise_time"].get<double>(), 0.02);
  EXPECT_TRUE(s["settling_time"].is_null());
  EXPECT_EQ(s["steady_state_error"].get<double>(), -1e-5);
}

TEST(ResultJson, TraceIsColumns) {
  const std::vector<ehatune::TracePoint> trace{{0.0, 0.01, 0.0, 10.0, 0.01},
                                               {0.001, 0.01, 0.002, 9.5, 0.008},
                                               {0.002, 0.01, 0.004, -3.0, 0.006}};
  const json j = ehatune::wire::trace_to_json(trace);
  EXPECT_EQ(keys_of(j), (std::set<std::string>{"t", "x_r", "x_p", "u", "e"}));
  EXPECT_EQ(j["t"], (json{0.0, 0.001, 0.002}));
  EXPECT_EQ(j["x_r"], (json{0.01, 0.01, 0.01}));
  EXPECT_EQ(j["x_p"], (json{0.0, 0.002, 0.004}));
  EXPECT_EQ(j["u"], (json{10.0, 9.5, -3.0}));
  EXPECT_EQ(j["e"], (json{0.01, 0.008, 0.006}));
  const json empty = ehatune::wire::trace_to_json({});
  for (const char* column : {"t", "x_r", "x_p", "u", "e"}) {
    EXPECT_TRUE(empty[column].is_array()) << column;
    EXPECT_TRUE(empty[column].empty()) << column;
  }
}

TEST(ResultJson, GainsInBothForms) {
  ehatune::ControllerParams p;
  p.type = ehatune::ControllerType::smc_pid;
  p.gains = {1020.0, 6.8e4, 3.876};
  p.smc = {12.0, 3.0, 0.5};
  const json j = ehatune::wire::gains_to_json(p);
  EXPECT_EQ(j["controller"], "smc_pid");
  EXPECT_EQ(j["kp"].get<double>(), 1020.0);
  EXPECT_EQ(j["ki"].get<double>(), 6.8e4);
  EXPECT_EQ(j["kd"].get<double>(), 3.876);
  EXPECT_EQ(j["lambda"].get<double>(), 12.0);
  EXPECT_EQ(j["k_s"].get<double>(), 3.0);
  EXPECT_EQ(j["phi"].get<double>(), 0.5);
  EXPECT_EQ(j["standard"]["kp"].get<double>(), 1020.0);
  EXPECT_DOUBLE_EQ(j["standard"]["ti"].get<double>(), 1020.0 / 6.8e4);
  EXPECT_DOUBLE_EQ(j["standard"]["td"].get<double>(), 3.876 / 1020.0);

  // No integral action: ti is infinite, written as null (JSON has no infinity).
  p.type = ehatune::ControllerType::pid;
  p.gains = {800.0, 0.0, 2.0};
  const json pd = ehatune::wire::gains_to_json(p);
  EXPECT_EQ(pd["controller"], "pid");
  EXPECT_TRUE(pd["standard"]["ti"].is_null());
  EXPECT_DOUBLE_EQ(pd["standard"]["td"].get<double>(), 2.0 / 800.0);
  EXPECT_EQ(json::parse(pd.dump()), pd);  // valid JSON text

  // kp = 0 has no standard form.
  p.gains = {0.0, 5.0, 1.0};
  EXPECT_TRUE(ehatune::wire::gains_to_json(p)["standard"].is_null());
}

TEST(ResultJson, IterationReportNamesGbest) {
  const ehatune::ParameterMapping mapping(
      {ehatune::TunedDimension{ehatune::TunedParameter::kp, 10.0, 3000.0, true},
       ehatune::TunedDimension{ehatune::TunedParameter::ki, 0.0, 1e5, false},
       ehatune::TunedDimension{ehatune::TunedParameter::phi, 0.1, 100.0, false}});
  ehatune::IterationReport r;
  r.iteration = 4;
  r.evaluations = 120;
  r.gbest_position = {3.0, 5000.0, 7.5};  // kp in log10 coordinates
  r.gbest_cost = 0.0052;
  r.gbest_status = SimStatus::ok;
  r.best_cost = 0.0053;
  r.mean_cost = std::nullopt;
  r.failed = 30;
  r.diversity = 0.125;
  const json j = ehatune::wire::to_json(r, mapping);
  EXPECT_EQ(keys_of(j), (std::set<std::string>{"iteration", "evaluations", "gbest", "gbest_cost",
                                               "gbest_status", "gbest_feasible", "gbest_violation",
                                               "best_cost", "mean_cost", "failed", "diversity"}));
  EXPECT_EQ(j["iteration"], 4);
  EXPECT_EQ(j["evaluations"], 120);
  EXPECT_EQ(keys_of(j["gbest"]), (std::set<std::string>{"kp", "ki", "phi"}));
  EXPECT_NEAR(j["gbest"]["kp"].get<double>(), 1000.0, 1e-9);  // 10^3, parameter value
  EXPECT_EQ(j["gbest"]["ki"].get<double>(), 5000.0);
  EXPECT_EQ(j["gbest"]["phi"].get<double>(), 7.5);
  EXPECT_EQ(j["gbest_cost"].get<double>(), 0.0052);
  EXPECT_EQ(j["gbest_status"], "ok");
  EXPECT_EQ(j["best_cost"].get<double>(), 0.0053);
  EXPECT_TRUE(j["mean_cost"].is_null());  // every evaluation failed
  EXPECT_EQ(j["failed"], 30);
  EXPECT_EQ(j["diversity"].get<double>(), 0.125);

  r.mean_cost = 0.006;
  r.gbest_status = SimStatus::stroke_limit;
  const json k = ehatune::wire::to_json(r, mapping);
  EXPECT_EQ(k["mean_cost"].get<double>(), 0.006);
  EXPECT_EQ(k["gbest_status"], "stroke_limit");
  // candidate_to_json is the same naming.
  EXPECT_EQ(ehatune::wire::candidate_to_json(mapping, r.gbest_position), j["gbest"]);
}

TEST(ResultJson, ZieglerNichols) {
  ehatune::ZieglerNicholsResult rows = ehatune::ziegler_nichols_rows(1700.0, 0.03);
  rows.envelope_slope = 0.0625;
  rows.envelope_slope_resolution = 0.0078125;
  rows.watch_seconds = 8.0;
  const json found = ehatune::wire::to_json(rows);
  EXPECT_TRUE(found["found"].get<bool>());
  EXPECT_EQ(found["envelope_slope"].get<double>(), 0.0625);
  EXPECT_EQ(found["envelope_slope_resolution"].get<double>(), 0.0078125);
  EXPECT_EQ(found["watch_seconds"].get<double>(), 8.0);
  EXPECT_EQ(found["ku"].get<double>(), 1700.0);
  EXPECT_EQ(found["tu"].get<double>(), 0.03);
  EXPECT_DOUBLE_EQ(found["kp"].get<double>(), 0.6 * 1700.0);
  EXPECT_DOUBLE_EQ(found["ti"].get<double>(), 0.015);
  EXPECT_DOUBLE_EQ(found["td"].get<double>(), 0.00375);
  EXPECT_EQ(keys_of(found["rows"]), (std::set<std::string>{"p", "pi", "pid"}));
  EXPECT_TRUE(found["rows"]["p"]["ti"].is_null());  // P row: no integral action
  EXPECT_EQ(found["rows"]["p"]["ki"].get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(found["rows"]["pid"]["ki"].get<double>(), 0.6 * 1700.0 / 0.015);
  EXPECT_DOUBLE_EQ(found["rows"]["pid"]["kd"].get<double>(), 0.6 * 1700.0 * 0.00375);

  ehatune::ZieglerNicholsResult none;
  none.message = "no sustained oscillation below max_gain";
  none.simulations = 9;
  const json missing = ehatune::wire::to_json(none);
  EXPECT_FALSE(missing["found"].get<bool>());
  EXPECT_EQ(missing["message"], none.message);
  EXPECT_EQ(missing["simulations"], 9);
  EXPECT_FALSE(missing.contains("ku"));
}

TEST(ResultJson, SimulationAndTuningOutcomes) {
  const ehatune::JobSpec spec = ehatune::wire::parse_job_spec_text(
      R"({"simulation": {"duration": 0.02, "trace_points": 10},
          "tuner": {"particles": 3, "iterations": 2}})");
  const ehatune::SimulationOutcome sim = ehatune::run_simulation(spec);
  const json s = ehatune::wire::to_json(sim);
  EXPECT_EQ(keys_of(s), (std::set<std::string>{"status", "message", "time_reached", "plant_steps",
                                               "gains", "cost", "metrics", "trace"}));
  EXPECT_EQ(s["status"], "ok");
  EXPECT_EQ(s["plant_steps"], 2000);
  EXPECT_EQ(s["metrics"]["samples"], 20);
  EXPECT_EQ(s["cost"].get<double>(), sim.result.metrics.rmse);
  EXPECT_LE(s["trace"]["t"].size(), 10U);
  EXPECT_EQ(s["gains"]["kp"].get<double>(), 1020.0);

  ehatune::TuningControl control;
  control.threads = 1;
  const ehatune::TuningOutcome tuned = ehatune::run_tuning(spec, control);
  const json t = ehatune::wire::to_json(tuned, spec);
  for (const char* key :
       {"method", "stop_reason", "gains", "cost", "status", "message", "metrics", "trace",
        "history", "evaluations", "elapsed_seconds", "iterations", "gbest_cost", "gbest_status",
        "feasible", "constraints", "recheck", "warnings"}) {
    EXPECT_TRUE(t.contains(key)) << key;
  }
  EXPECT_EQ(t["method"], "pso");
  EXPECT_EQ(t["stop_reason"], "iterations");
  EXPECT_EQ(t["history"].size(), 2U);
  EXPECT_EQ(t["iterations"], 2);
  EXPECT_EQ(t["evaluations"], 6);
  EXPECT_EQ(keys_of(t["history"][1]["gbest"]), (std::set<std::string>{"kp", "ki", "kd"}));
  EXPECT_FALSE(t.contains("ziegler_nichols"));
  // The reported gains are gbest's.
  EXPECT_EQ(t["gains"]["kp"], t["history"][1]["gbest"]["kp"]);
  EXPECT_EQ(t["gbest_cost"], t["history"][1]["gbest_cost"]);
}

// ---------------------------------------------------------------------------------------------
// swarm state

TEST(SwarmStateJson, InitialStateWithInfiniteCostsRoundTrips) {
  const ParticleSwarm swarm(test_settings(), test_box());
  const SwarmState s = swarm.initial_state();
  ASSERT_EQ(s.iteration, 0U);
  ASSERT_TRUE(std::isinf(s.pbest_costs[0]));
  const json j = ehatune::wire::to_json(s);
  // +inf has no JSON form: null, and back to +inf.
  for (const json& c : j["pbest_costs"]) EXPECT_TRUE(c.is_null());
  EXPECT_TRUE(j["gbest_cost"].is_null());
  const SwarmState back = through_text(s);
  expect_same_state(s, back);
  for (double c : back.pbest_costs) EXPECT_TRUE(std::isinf(c) && c > 0.0);
  EXPECT_TRUE(std::isinf(back.gbest_cost) && back.gbest_cost > 0.0);
}

TEST(SwarmStateJson, AwkwardDoublesAndWordsAreExact) {
  SwarmState s;
  s.iteration = 3;
  s.evaluations = 6;
  s.dimension = 3;
  s.positions = {
      0.1, 1.0 / 3.0, -0.0, 5e-324, std::numeric_limits<double>::max(), -2.2250738585072014e-308};
  s.velocities = {
      std::nextafter(1.0, 2.0), -std::nextafter(0.0, 1.0), 1e300, -1e-300, 123456789.12345678, 0.0};
  s.pbest_positions = s.velocities;
  s.pbest_costs = {kInf, 1.5e100};
  s.pbest_status = {SimStatus::cancelled, SimStatus::diverged};
  s.pbest_violations = {0.0, 1.0 / 7.0};
  s.gbest_violation = 0.1;
  s.stall_reference_violation = 0.3;
  s.gbest_position = {std::sqrt(2.0), -std::sqrt(3.0), std::acos(-1.0)};
  s.gbest_cost = 1.5e100;
  s.gbest_status = SimStatus::stroke_limit;
  s.rng = {{0U, 1U, std::numeric_limits<std::uint64_t>::max(), 0x8000000000000000ULL},
           {0x0123456789ABCDEFULL, 42U, 7U, 0xFFFFFFFF00000000ULL}};
  s.last_improvement = 2;
  s.stall_reference_cost = 0.1 + 0.2;
  const SwarmState back = through_text(s);
  expect_same_state(s, back);
  EXPECT_TRUE(std::signbit(back.positions[2]));  // -0.0 kept
}

TEST(SwarmStateJson, EveryIterationRoundTripsAndResumesBitIdentically) {
  const ParticleSwarm swarm(test_settings(), test_box());
  const TestProblem problem;
  const BatchEvaluator evaluator(2);

  // Uninterrupted run, keeping each state as JSON text.
  std::vector<std::string> checkpoints;
  std::vector<SwarmState> states;
  ehatune::PsoRunControl control;
  control.observer = [&](const ehatune::IterationReport&, const SwarmState& s) {
    checkpoints.push_back(ehatune::wire::to_json(s).dump());
    states.push_back(s);
  };
  const ehatune::PsoResult full = swarm.run(problem, evaluator, control);
  ASSERT_EQ(full.history.size(), 12U);
  ASSERT_EQ(checkpoints.size(), 12U);
  bool saw_failure = false;
  for (const auto& r : full.history) saw_failure = saw_failure || r.failed > 0;
  EXPECT_TRUE(saw_failure) << "the test problem should produce some failed evaluations";

  for (std::size_t k = 0; k < checkpoints.size(); ++k) {
    SCOPED_TRACE("after iteration " + std::to_string(k + 1));
    const SwarmState restored =
        ehatune::wire::swarm_state_from_json(ehatune::wire::parse_json_text(checkpoints[k]));
    expect_same_state(states[k], restored);
  }

  // Resume from iteration 0 (through JSON) and from the middle: the same run, bit for bit.
  for (const std::size_t at : {std::size_t{0}, std::size_t{1}, std::size_t{5}, std::size_t{11}}) {
    SCOPED_TRACE("resumed after iteration " + std::to_string(at));
    ehatune::PsoRunControl resume;
    resume.resume = at == 0 ? through_text(swarm.initial_state())
                            : ehatune::wire::swarm_state_from_json(
                                  ehatune::wire::parse_json_text(checkpoints[at - 1]));
    const ehatune::PsoResult rest = swarm.run(problem, evaluator, resume);
    expect_same_state(full.state, rest.state);
    ASSERT_EQ(rest.history.size(), 12U - at);
    for (std::size_t i = 0; i < rest.history.size(); ++i) {
      const auto& a = full.history[at + i];
      const auto& b = rest.history[i];
      EXPECT_EQ(a.iteration, b.iteration);
      EXPECT_TRUE(same_bits(a.gbest_cost, b.gbest_cost));
      EXPECT_TRUE(same_bits(a.best_cost, b.best_cost));
      EXPECT_TRUE(same_bits(a.gbest_position, b.gbest_position));
      EXPECT_TRUE(same_bits(a.diversity, b.diversity));
    }
  }
}

TEST(SwarmStateJson, TuningJobResumesFromJsonBitIdentically) {
  const ehatune::JobSpec spec = ehatune::wire::parse_job_spec_text(
      R"({"simulation": {"duration": 0.02, "trace_points": 0},
          "tuner": {"particles": 4, "iterations": 4, "log_scale": ["kp"], "seed": 99}})");
  std::string checkpoint;
  ehatune::TuningControl control;
  control.threads = 2;
  control.on_iteration = [&](const ehatune::IterationReport& r, const SwarmState& s) {
    if (r.iteration == 2) checkpoint = ehatune::wire::to_json(s).dump();
  };
  const ehatune::TuningOutcome full = ehatune::run_tuning(spec, control);
  ASSERT_FALSE(checkpoint.empty());
  ehatune::TuningControl resume;
  resume.threads = 1;
  resume.resume = ehatune::wire::swarm_state_from_json(ehatune::wire::parse_json_text(checkpoint));
  const ehatune::TuningOutcome rest = ehatune::run_tuning(spec, resume);
  ASSERT_TRUE(full.swarm && rest.swarm);
  expect_same_state(*full.swarm, *rest.swarm);
  EXPECT_EQ(rest.history.size(), 2U);
  EXPECT_EQ(full.best.controller.gains.kp, rest.best.controller.gains.kp);
  EXPECT_EQ(full.best.evaluation.cost, rest.best.evaluation.cost);
}

TEST(SwarmStateJson, MalformedDocumentsNameTheirPath) {
  const ParticleSwarm swarm(test_settings(), test_box());
  const json good = ehatune::wire::to_json(swarm.initial_state());
  ASSERT_NO_THROW((void)ehatune::wire::swarm_state_from_json(good));

  struct Case {
    std::string name;
    json document;
    std::string code;
    std::string path;
  };
  const auto with = [&](const std::string& pointer, const json& value) {
    json d = good;
    d[json::json_pointer(pointer)] = value;
    return d;
  };
  const auto without = [&](const std::string& key) {
    json d = good;
    d.erase(key);
    return d;
  };
  json extra = good;
  extra["colour"] = "blue";
  const std::vector<Case> cases{
      {"not an object", json::array(), "wrong_type", ""},
      {"unknown key", extra, "unknown_key", "/colour"},
      {"missing positions", without("positions"), "missing_key", "/positions"},
      {"positions not an array", with("/positions", 5), "wrong_type", "/positions"},
      {"position not a number", with("/positions/1", "x"), "wrong_type", "/positions/1"},
      {"infinite velocity", with("/velocities/2", kInf), "invalid_value", "/velocities/2"},
      {"cost not a number", with("/pbest_costs/0", true), "wrong_type", "/pbest_costs/0"},
      {"unknown status", with("/pbest_status/3", "exploded"), "invalid_value", "/pbest_status/3"},
      {"status not a string", with("/pbest_status/0", 1), "wrong_type", "/pbest_status/0"},
      {"missing statuses", without("pbest_status"), "missing_key", "/pbest_status"},
      {"unknown gbest status", with("/gbest_status", "meh"), "invalid_value", "/gbest_status"},
      {"negative iteration", with("/iteration", -1), "out_of_range", "/iteration"},
      {"fractional evaluations", with("/evaluations", 2.5), "wrong_type", "/evaluations"},
      {"missing rng", without("rng"), "missing_key", "/rng"},
      {"missing iteration", without("iteration"), "missing_key", "/iteration"},
      {"missing dimension", without("dimension"), "missing_key", "/dimension"},
      {"rng of three words", with("/rng/1", json{1, 2, 3}), "wrong_type", "/rng/1"},
      {"negative rng word", with("/rng/0/2", -5), "wrong_type", "/rng/0/2"},
      {"fractional rng word", with("/rng/0/0", 0.5), "wrong_type", "/rng/0/0"},
      {"string gbest cost", with("/gbest_cost", "inf"), "wrong_type", "/gbest_cost"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    try {
      (void)ehatune::wire::swarm_state_from_json(c.document);
      ADD_FAILURE() << "accepted";
    } catch (const SpecError& e) {
      EXPECT_EQ(e.code(), c.code);
      EXPECT_EQ(e.path(), c.path);
      EXPECT_NE(std::string(e.what()).find(c.path.empty() ? "/" : c.path), std::string::npos)
          << e.what();
    }
  }
  // Text beyond the range of a double.
  try {
    (void)ehatune::wire::parse_json_text(R"({"positions": [1, 1e400]})");
    ADD_FAILURE() << "accepted";
  } catch (const SpecError& e) {
    EXPECT_EQ(e.path(), "/positions/1");
  }
  // A well-formed document whose state does not fit the swarm (one particle short) is refused by
  // the core when resuming.
  SwarmState other = swarm.initial_state();
  other.rng.pop_back();
  ehatune::PsoRunControl resume;
  resume.resume = through_text(other);
  const TestProblem problem;
  EXPECT_THROW((void)swarm.run(problem, BatchEvaluator(1), resume), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// readers (wire/documents: plain values, no engine) of the result documents

namespace doc = ehatune::wire::doc;

/// A result in the shape of /work/notes/contract.md, every optional part present.
json contract_result() {
  return json::parse(R"({
    "method": "identify", "stop_reason": "stalled", "cost": 1.3e-7, "status": "ok",
    "message": "", "evaluations": 140, "elapsed_seconds": 0.5,
    "gains": {"controller": "smc_pid", "kp": 400, "ki": 9e4, "kd": 2.3, "lambda": 10,
              "k_s": 10, "phi": 15, "standard": {"kp": 400, "ti": null, "td": 0.00575}},
    "metrics": {"rmse": 1e-4, "iae": 1e-5, "ise": 1e-9, "itae": 1e-6, "max_abs_error": 1e-3,
                "control_effort": 2.0, "chattering": 0.5, "saturation_fraction": 0.25,
                "samples": 100, "overshoot": 1.5, "rise_time": 0.01, "settling_time": 0.05,
                "steady_state_error": null},
    "trace": {"t": [0, 0.001], "x_r": [0, 0.001], "x_p": [0, null], "u": [0, 1], "e": [0, 0]},
    "history": [
      {"iteration": 1, "evaluations": 4, "gbest": {"M": 50}, "gbest_cost": 2e-7,
       "gbest_status": "ok", "gbest_feasible": true, "gbest_violation": 0, "best_cost": 2e-7,
       "mean_cost": null, "failed": 0, "diversity": 0.5, "phase": "pso"},
      {"iteration": 2, "evaluations": 6, "gbest": {"M": 49.9}, "gbest_cost": 1.3e-7,
       "gbest_status": "ok", "best_cost": 1.3e-7, "failed": 0, "diversity": 0,
       "phase": "polish", "step": "contract"}],
    "feasible": false,
    "constraints": {"overshoot": {"max": {"value": 1.5, "limit": 1.0, "margin": -0.5,
                                          "violation": 0.5}},
                    "rmse": {"max": {"value": 1e-4, "limit": 1e-3, "margin": 9e-4,
                                     "violation": 0}}},
    "recheck": {"step": 1e-6, "cost": 1.3e-7, "cost_fine": 1.4e-7, "rel": 0.077,
                "tolerance": 1e-3, "status_fine": "diverged", "exceeded": true},
    "warnings": ["no feasible gains found: these violate the constraints least", "recheck: x"],
    "aggregate": {"method": "cvar", "alpha": 0.25, "cost": 1.2e-3, "count": 2},
    "scenarios": [
      {"index": 0, "source": "list", "plant": {"M": 40}, "cost": 1e-3, "status": "ok",
       "message": "", "metrics": {"rmse": 1e-3, "iae": 0, "ise": 0, "itae": 0,
       "max_abs_error": 0, "control_effort": 0, "chattering": 0, "saturation_fraction": 0,
       "samples": 10, "overshoot": null, "rise_time": null, "settling_time": null,
       "steady_state_error": null},
       "feasible": true, "constraints": {"rmse": {"min": {"value": 1e-3, "limit": 1e-4,
                                                          "margin": 9e-4, "violation": 0}}}},
      {"index": 1, "source": "uncertainty", "plant": {"M": 61.5, "beta": 7e8}, "cost": 2e-3,
       "status": "stroke_limit", "message": "stroke", "metrics": {"rmse": 2e-3, "iae": 0,
       "ise": 0, "itae": 0, "max_abs_error": 0, "control_effort": 0, "chattering": 0,
       "saturation_fraction": 0, "samples": 10}, "feasible": false, "constraints": {}}],
    "polish": {"method": "nelder_mead", "budget": 200, "evaluations": 137,
               "cost_before": 2e-7, "cost_after": 1.3e-7, "stop": "converged"},
    "identification": {"mode": "closed_loop", "samples": 3,
                       "parameters": {"M": 49.97, "B": 4003.1}, "fit_rmse": 1.3e-7,
                       "residual": {"t": [0, 1, 2], "x_p_measured": [0, 1, 2],
                                    "x_p_simulated": [0, 1.1, 2], "residual": [0, 0.1, 0]}},
    "plant": {"M": 49.97, "B": 4003.1, "beta": 7e8},
    "ziegler_nichols": {"found": true, "simulations": 30, "plant_steps": 3000, "ku": 2000,
                        "tu": 0.02, "envelope_slope": 0.01, "watch_seconds": 2.5,
                        "envelope_slope_resolution": 0.004,
                        "rows": {"p": {"kp": 1000, "ki": 0, "kd": 0, "ti": null, "td": 0},
                                 "pi": {"kp": 900, "ki": 54000, "kd": 0, "ti": 0.0167, "td": 0},
                                 "pid": {"kp": 1200, "ki": 120000, "kd": 3, "ti": 0.01,
                                         "td": 0.0025}}}
  })");
}

TEST(ResultDocuments, EveryPartOfTheContractReadsAsTypedValues) {
  const doc::TuningResult r = doc::tuning_result_from_json(contract_result());
  EXPECT_EQ(r.method, "identify");
  EXPECT_EQ(r.gains.controller, doc::ControllerType::smc_pid);
  EXPECT_EQ(r.gains.standard->ti, kInf);  // null: no integral action
  EXPECT_EQ(r.metrics.overshoot, 1.5);
  EXPECT_FALSE(r.metrics.steady_state_error.has_value());
  ASSERT_EQ(r.trace.size(), 2U);
  EXPECT_TRUE(std::isnan(r.trace[1].x_p));  // a non-finite sample is null in JSON
  ASSERT_EQ(r.history.size(), 2U);
  EXPECT_EQ(r.history[0].phase, doc::Phase::pso);
  EXPECT_FALSE(r.history[0].step.has_value());
  EXPECT_EQ(r.history[0].gbest_feasible, true);
  EXPECT_EQ(r.history[1].phase, doc::Phase::polish);
  EXPECT_EQ(r.history[1].step, doc::PolishStep::contract);
  EXPECT_FALSE(r.history[1].gbest_feasible.has_value());

  EXPECT_EQ(r.feasible, false);
  ASSERT_EQ(r.constraints.size(), 2U);  // in key order
  EXPECT_EQ(r.constraints[0].metric, "overshoot");
  EXPECT_EQ(r.constraints[0].bound, doc::Bound::max);
  EXPECT_EQ(r.constraints[0].value, 1.5);
  EXPECT_EQ(r.constraints[0].limit, 1.0);
  EXPECT_EQ(r.constraints[0].margin, -0.5);
  EXPECT_EQ(r.constraints[0].violation, 0.5);
  EXPECT_EQ(r.constraints[1].metric, "rmse");
  ASSERT_TRUE(r.recheck.has_value());
  EXPECT_EQ(r.recheck->cost_fine, 1.4e-7);
  EXPECT_EQ(r.recheck->status_fine, doc::SimStatus::diverged);
  EXPECT_TRUE(r.recheck->exceeded);
  ASSERT_EQ(r.warnings.size(), 2U);
  EXPECT_EQ(r.warnings[1], "recheck: x");

  ASSERT_TRUE(r.aggregate.has_value());
  EXPECT_EQ(r.aggregate->method, doc::AggregateMethod::cvar);
  EXPECT_EQ(r.aggregate->alpha, 0.25);
  EXPECT_EQ(r.aggregate->count, 2U);
  ASSERT_EQ(r.scenarios.size(), 2U);
  EXPECT_EQ(r.scenarios[0].source, doc::ScenarioSource::list);
  EXPECT_EQ(r.scenarios[0].plant, json({{"M", 40}}));
  ASSERT_EQ(r.scenarios[0].constraints.size(), 1U);
  EXPECT_EQ(r.scenarios[0].constraints[0].bound, doc::Bound::min);
  EXPECT_EQ(r.scenarios[1].source, doc::ScenarioSource::uncertainty);
  EXPECT_EQ(r.scenarios[1].status, doc::SimStatus::stroke_limit);
  EXPECT_EQ(r.scenarios[1].message, "stroke");
  EXPECT_EQ(r.scenarios[1].feasible, false);
  EXPECT_EQ(r.scenarios[1].metrics.rmse, 2e-3);

  ASSERT_TRUE(r.polish.has_value());
  EXPECT_EQ(r.polish->method, "nelder_mead");
  EXPECT_EQ(r.polish->budget, 200U);
  EXPECT_EQ(r.polish->evaluations, 137U);
  EXPECT_EQ(r.polish->stop, doc::PolishStop::converged);

  ASSERT_TRUE(r.identification.has_value());
  EXPECT_EQ(r.identification->mode, doc::IdentificationMode::closed_loop);
  EXPECT_EQ(r.identification->samples, 3U);
  ASSERT_EQ(r.identification->parameters.size(), 2U);
  EXPECT_EQ(r.identification->parameters[0].name, "B");  // key order
  EXPECT_EQ(r.identification->parameters[1].value, 49.97);
  EXPECT_EQ(r.identification->residual, (std::vector<double>{0, 0.1, 0}));
  EXPECT_EQ(r.plant.at("beta"), 7e8);

  ASSERT_TRUE(r.ziegler_nichols.has_value());
  EXPECT_EQ(r.ziegler_nichols->envelope_slope, 0.01);
  EXPECT_EQ(r.ziegler_nichols->watch_seconds, 2.5);
  EXPECT_EQ(r.ziegler_nichols->envelope_slope_resolution, 0.004);
  EXPECT_EQ(r.ziegler_nichols->p.standard.ti, kInf);
  EXPECT_EQ(r.ziegler_nichols->pid.parallel.kd, 3.0);
}

TEST(ResultDocuments, AJobWithoutTheFeaturesReadsAsEmptyParts) {
  json j = contract_result();
  for (const char* key : {"feasible", "constraints", "recheck", "warnings", "aggregate",
                          "scenarios", "polish", "identification", "plant", "ziegler_nichols"}) {
    j.erase(key);
  }
  for (json& e : j["history"]) {
    e.erase("phase");
    e.erase("step");
  }
  const doc::TuningResult r = doc::tuning_result_from_json(j);
  EXPECT_FALSE(r.feasible.has_value());
  EXPECT_TRUE(r.constraints.empty());
  EXPECT_FALSE(r.recheck.has_value());
  EXPECT_TRUE(r.warnings.empty());
  EXPECT_FALSE(r.aggregate.has_value());
  EXPECT_TRUE(r.scenarios.empty());
  EXPECT_FALSE(r.polish.has_value());
  EXPECT_FALSE(r.identification.has_value());
  EXPECT_TRUE(r.plant.is_null());
  EXPECT_FALSE(r.ziegler_nichols.has_value());
  EXPECT_FALSE(r.history[1].phase.has_value());
}

TEST(ResultDocuments, AMisshapenPartNamesItsPath) {
  struct Case {
    const char* pointer;  ///< where the bad value goes
    json value;
    std::string path;  ///< the reported path
  };
  const std::vector<Case> cases{
      {"/constraints/rmse/max/margin", "wide", "/constraints/rmse/max/margin"},
      {"/constraints/rmse/above", json::object(), "/constraints/rmse/above"},
      {"/recheck/status_fine", "melted", "/recheck/status_fine"},
      {"/aggregate/method", "median", "/aggregate/method"},
      {"/scenarios/1/source", "dream", "/scenarios/1/source"},
      {"/scenarios/0/metrics/rmse", "x", "/scenarios/0/metrics/rmse"},
      {"/polish/stop", "bored", "/polish/stop"},
      {"/history/1/step", "jump", "/history/1/step"},
      {"/identification/mode", "psychic", "/identification/mode"},
      {"/identification/parameters/M", "heavy", "/identification/parameters/M"},
      {"/identification/residual/residual", json::array({0, 1}),
       "/identification/residual/residual"},
      {"/warnings/0", 7, "/warnings/0"},
      {"/trace/u", json::array({0}), "/trace/u"},
      {"/gains/controller", "fuzzy", "/gains/controller"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.pointer);
    json j = contract_result();
    j[json::json_pointer(c.pointer)] = c.value;
    try {
      (void)doc::tuning_result_from_json(j);
      ADD_FAILURE() << "accepted";
    } catch (const doc::DocumentError& e) {
      EXPECT_EQ(e.path(), c.path) << e.what();
    }
  }
}

TEST(ResultDocuments, ARealResultReadsBackAsItsValues) {
  // Written by wire from a real job with a constraint it cannot meet, read by the client's
  // reader: constraints with margins, feasible, the re-check and the warning.
  const ehatune::JobSpec spec = ehatune::wire::parse_job_spec_text(
      R"({"simulation": {"duration": 0.02, "trace_points": 10},
          "tuner": {"particles": 3, "iterations": 2,
                    "constraints": {"rmse": {"max": 1e-12}, "chattering": {"max": 1e9}}}})");
  ehatune::TuningControl control;
  control.threads = 1;
  const ehatune::TuningOutcome tuned = ehatune::run_tuning(spec, control);
  const json written = ehatune::wire::to_json(tuned, spec);
  const doc::TuningResult r = doc::tuning_result_from_json(written);
  EXPECT_EQ(r.cost, tuned.best.evaluation.cost);
  EXPECT_EQ(r.gains.parallel.kp, tuned.best.controller.gains.kp);
  EXPECT_EQ(r.metrics.rmse, tuned.best.result.metrics.rmse);
  EXPECT_EQ(r.history.size(), tuned.history.size());
  EXPECT_EQ(r.feasible, false);
  ASSERT_EQ(r.constraints.size(), 2U);
  EXPECT_EQ(r.constraints[0].metric, "chattering");
  EXPECT_EQ(r.constraints[0].violation, 0.0);
  EXPECT_GT(r.constraints[0].margin, 0.0);
  EXPECT_EQ(r.constraints[1].metric, "rmse");
  EXPECT_EQ(r.constraints[1].value, tuned.best.result.metrics.rmse);
  EXPECT_EQ(r.constraints[1].limit, 1e-12);
  EXPECT_GT(r.constraints[1].violation, 0.0);
  ASSERT_TRUE(r.recheck.has_value());
  EXPECT_EQ(r.recheck->exceeded, tuned.recheck->exceeded());
  EXPECT_FALSE(r.warnings.empty());
  // The engine's values back from the document.
  const ehatune::Metrics m = ehatune::wire::to_core(r.metrics);
  EXPECT_EQ(m.rmse, tuned.best.result.metrics.rmse);
  EXPECT_EQ(m.overshoot_pct, tuned.best.result.metrics.overshoot_pct);
  EXPECT_EQ(ehatune::wire::to_core(r.status), tuned.best.result.status);
  EXPECT_EQ(ehatune::wire::to_core(r.gains.controller), tuned.best.controller.type);

  // A Ziegler-Nichols result, written and read back into the engine's type.
  const ehatune::ZieglerNicholsResult zn = ehatune::ziegler_nichols_rows(2000.0, 0.02);
  const ehatune::ZieglerNicholsResult back =
      ehatune::wire::to_core(doc::ziegler_nichols_from_json(ehatune::wire::to_json(zn)));
  EXPECT_EQ(back.ku, zn.ku);
  EXPECT_EQ(back.pid.parallel.ki, zn.pid.parallel.ki);
  EXPECT_EQ(back.pi.standard.ti, zn.pi.standard.ti);
  EXPECT_EQ(back.p.standard.ti, kInf);
  // The watch of a real experiment (ZN's result document), through the reader and back.
  ehatune::ZieglerNicholsResult watched = zn;
  watched.envelope_slope = 0.012;
  watched.envelope_slope_resolution = 0.004;
  watched.watch_seconds = 2.5;
  const doc::ZieglerNichols read = doc::ziegler_nichols_from_json(ehatune::wire::to_json(watched));
  EXPECT_EQ(read.envelope_slope, 0.012);
  EXPECT_EQ(read.envelope_slope_resolution, 0.004);
  EXPECT_EQ(read.watch_seconds, 2.5);
  EXPECT_EQ(ehatune::wire::to_core(read).watch_seconds, 2.5);
  EXPECT_EQ(ehatune::wire::to_core(read).envelope_slope_resolution, 0.004);
}

TEST(EnumNames, EveryCoreNameIsTheTables) {
  using ehatune::wire::enum_name;
  for (std::size_t i = 0; i < ehatune::wire::kSimStatusNames.size(); ++i) {
    const auto v = static_cast<SimStatus>(i);
    EXPECT_EQ(ehatune::to_string(v), ehatune::wire::kSimStatusNames[i]);
    EXPECT_EQ(ehatune::wire::name(v), ehatune::wire::kSimStatusNames[i]);
    EXPECT_EQ(ehatune::wire::sim_status_named(ehatune::wire::kSimStatusNames[i]), v);
    EXPECT_EQ(doc::to_string(static_cast<doc::SimStatus>(i)), ehatune::wire::kSimStatusNames[i]);
  }
  for (std::size_t i = 0; i < ehatune::wire::kControllerTypeNames.size(); ++i) {
    const auto v = static_cast<ehatune::ControllerType>(i);
    EXPECT_EQ(ehatune::to_string(v), ehatune::wire::kControllerTypeNames[i]);
    EXPECT_EQ(ehatune::wire::controller_type_named(ehatune::wire::kControllerTypeNames[i]), v);
  }
  for (std::size_t i = 0; i < ehatune::wire::kStopReasonNames.size(); ++i) {
    const auto v = static_cast<ehatune::StopReason>(i);
    EXPECT_EQ(ehatune::to_string(v), ehatune::wire::kStopReasonNames[i]);
    EXPECT_EQ(ehatune::wire::stop_reason_named(ehatune::wire::kStopReasonNames[i]), v);
  }
  // The enums of this session's documents: core's to_string (its messages), the writers' name()
  // and the readers' doc enums all spell each value as its table.
  const auto same = [](const auto& table, auto core_value, auto doc_value) {
    for (std::size_t i = 0; i < table.size(); ++i) {
      const auto c = static_cast<decltype(core_value)>(i);
      EXPECT_EQ(ehatune::to_string(c), table[i]);
      EXPECT_EQ(ehatune::wire::name(c), table[i]);
      EXPECT_EQ(doc::to_string(static_cast<decltype(doc_value)>(i)), table[i]);
    }
  };
  same(ehatune::wire::kPhaseNames, ehatune::TuningPhase{}, doc::Phase{});
  same(ehatune::wire::kPolishStepNames, ehatune::PolishStep{}, doc::PolishStep{});
  same(ehatune::wire::kPolishStopNames, ehatune::PolishStop{}, doc::PolishStop{});
  same(ehatune::wire::kAggregateNames, ehatune::Aggregate{}, doc::AggregateMethod{});
  same(ehatune::wire::kScenarioSourceNames, ehatune::ScenarioSource{}, doc::ScenarioSource{});
  same(ehatune::wire::kIdentificationModeNames, ehatune::IdentificationMode{},
       doc::IdentificationMode{});
  for (std::size_t i = 0; i < ehatune::wire::kTuningMethodNames.size(); ++i) {
    const auto v = static_cast<ehatune::TuningMethod>(i);
    EXPECT_EQ(ehatune::to_string(v), ehatune::wire::kTuningMethodNames[i]);
    EXPECT_EQ(ehatune::wire::name(v), ehatune::wire::kTuningMethodNames[i]);
  }
  EXPECT_EQ(ehatune::wire::name(static_cast<SimStatus>(99)), "unknown");
  EXPECT_FALSE(ehatune::wire::sim_status_named("melted").has_value());
}

TEST(ResultDocuments, RealRobustAndIdentificationResultsReadBack) {
  ehatune::TuningControl control;
  control.threads = 1;
  // Robust: two listed scenarios and one drawn, the worst of them, a constraint.
  const ehatune::JobSpec robust = ehatune::wire::parse_job_spec(json::parse(R"({
      "simulation": {"duration": 0.02, "trace_points": 10},
      "scenarios": [{"M": 40}, {"M": 80, "beta": 5e8}],
      "uncertainty": {"M": [40, 80], "samples": 1},
      "objective": {"aggregate": "worst"},
      "tuner": {"particles": 3, "iterations": 2, "constraints": {"rmse": {"max": 1}}}})"));
  const ehatune::TuningOutcome r_out = ehatune::run_tuning(robust, control);
  const doc::TuningResult r = doc::tuning_result_from_json(ehatune::wire::to_json(r_out, robust));
  ASSERT_TRUE(r.aggregate.has_value());
  EXPECT_EQ(r.aggregate->method, doc::AggregateMethod::worst);
  EXPECT_EQ(r.aggregate->count, 3U);
  EXPECT_EQ(r.aggregate->cost, r.cost);
  ASSERT_EQ(r.scenarios.size(), 3U);
  EXPECT_EQ(r.scenarios[0].source, doc::ScenarioSource::list);
  EXPECT_EQ(r.scenarios[0].plant, json({{"M", 40}}));
  EXPECT_EQ(r.scenarios[2].source, doc::ScenarioSource::uncertainty);
  double worst = 0.0;
  for (const doc::ScenarioResult& sc : r.scenarios) {
    worst = std::max(worst, sc.cost);
    EXPECT_EQ(sc.feasible, true);
    ASSERT_EQ(sc.constraints.size(), 1U);
    EXPECT_EQ(sc.constraints[0].metric, "rmse");
    EXPECT_EQ(sc.constraints[0].value, sc.metrics.rmse);
  }
  EXPECT_EQ(worst, r.cost);
  EXPECT_EQ(r.feasible, true);

  // Identification of M from a run of the rig itself (open loop: the command it applied).
  const ehatune::JobSpec run =
      ehatune::wire::parse_job_spec(json::parse(R"({"simulation": {"duration": 0.02}})"));
  const ehatune::SimulationOutcome sim = ehatune::run_simulation(run);
  const json trace = ehatune::wire::trace_to_json(sim.result.trace);
  json spec = json::parse(R"({"simulation": {"duration": 0.02},
      "tuner": {"method": "identify", "identify": {"M": [30, 80]},
                "particles": 3, "iterations": 2}})");
  spec["data"] = {{"t", trace["t"]}, {"u", trace["u"]}, {"x_p", trace["x_p"]}};
  const ehatune::JobSpec identify = ehatune::wire::parse_job_spec(spec);
  const ehatune::TuningOutcome i_out = ehatune::run_tuning(identify, control);
  const doc::TuningResult i = doc::tuning_result_from_json(ehatune::wire::to_json(i_out, identify));
  EXPECT_EQ(i.method, "identify");
  ASSERT_TRUE(i.identification.has_value());
  EXPECT_EQ(i.identification->mode, doc::IdentificationMode::open_loop);
  EXPECT_EQ(i.identification->samples, trace["t"].size());
  ASSERT_EQ(i.identification->parameters.size(), 1U);
  EXPECT_EQ(i.identification->parameters[0].name, "M");
  EXPECT_GE(i.identification->parameters[0].value, 30.0);
  EXPECT_LE(i.identification->parameters[0].value, 80.0);
  EXPECT_EQ(i.identification->fit_rmse, i.cost);
  EXPECT_EQ(i.identification->residual.size(), i.identification->t.size());
  ASSERT_TRUE(i.plant.is_object());
  EXPECT_EQ(i.plant.at("M"), i.identification->parameters[0].value);
}

}  // namespace
