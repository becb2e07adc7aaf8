// The JSON job spec (spec/job_spec_json.hpp): `{}` is the paper scenario, parse(to_json(s)) == s,
// every bad spec is rejected with the JSON pointer of the offending value and a stable code, and
// the normalised spec lists every section and key.

#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <variant>
#include <vector>

#include "ehatune/core/job.hpp"
#include "ehatune/wire/job_spec_json.hpp"
#include "ehatune/wire/spec_error.hpp"

namespace {

using ehatune::JobLimits;
using ehatune::JobSpec;
using ehatune::Metric;
using ehatune::RigParams;
using ehatune::TunedDimension;
using ehatune::TunedParameter;
using ehatune::wire::parse_job_spec;
using ehatune::wire::parse_job_spec_text;
using ehatune::wire::SpecError;
using nlohmann::json;

// ---------------------------------------------------------------------------------------------
// helpers

struct RigMember {
  const char* name;
  double RigParams::*member;
};
const std::vector<RigMember>& rig_members() {
  static const std::vector<RigMember> members{
      {"Ps", &RigParams::Ps},       {"Pr", &RigParams::Pr},     {"beta", &RigParams::beta},
      {"A", &RigParams::A},         {"x_s", &RigParams::x_s},   {"V_line", &RigParams::V_line},
      {"M", &RigParams::M},         {"B", &RigParams::B},       {"K_s", &RigParams::K_s},
      {"w_n", &RigParams::w_n},     {"zeta", &RigParams::zeta}, {"K_v", &RigParams::K_v},
      {"u_max", &RigParams::u_max}, {"C_i", &RigParams::C_i},   {"C_e", &RigParams::C_e},
      {"delta", &RigParams::delta}, {"F_c", &RigParams::F_c},   {"F_s", &RigParams::F_s},
      {"v_s", &RigParams::v_s},     {"v_t", &RigParams::v_t},
  };
  return members;
}

/// Field-by-field equality of two specs (doubles compared exactly).
void expect_same_spec(const JobSpec& a, const JobSpec& b) {
  EXPECT_EQ(a.name, b.name);
  for (const RigMember& m : rig_members())
    EXPECT_EQ(a.plant.rig.*m.member, b.plant.rig.*m.member) << m.name;
  ASSERT_EQ(a.plant.nominal.has_value(), b.plant.nominal.has_value());
  if (a.plant.nominal) {
    EXPECT_EQ(a.plant.nominal->a, b.plant.nominal->a);
    EXPECT_EQ(a.plant.nominal->b, b.plant.nominal->b);
    EXPECT_EQ(a.plant.nominal->c, b.plant.nominal->c);
  }
  EXPECT_EQ(a.controller.type, b.controller.type);
  EXPECT_EQ(a.controller.gains.kp, b.controller.gains.kp);
  EXPECT_EQ(a.controller.gains.ki, b.controller.gains.ki);
  EXPECT_EQ(a.controller.gains.kd, b.controller.gains.kd);
  EXPECT_EQ(a.controller.smc.lambda, b.controller.smc.lambda);
  EXPECT_EQ(a.controller.smc.k_s, b.controller.smc.k_s);
  EXPECT_EQ(a.controller.smc.phi, b.controller.smc.phi);
  ASSERT_EQ(a.reference.index(), b.reference.index());
  if (const auto* s = std::get_if<ehatune::StepReference>(&a.reference)) {
    const auto& t = std::get<ehatune::StepReference>(b.reference);
    EXPECT_EQ(s->amplitude, t.amplitude);
    EXPECT_EQ(s->t0, t.t0);
  } else {
    const auto& s2 = std::get<ehatune::SineReference>(a.reference);
    const auto& t = std::get<ehatune::SineReference>(b.reference);
    EXPECT_EQ(s2.amplitude, t.amplitude);
    EXPECT_EQ(s2.frequency, t.frequency);
  }
  EXPECT_EQ(a.simulation.duration, b.simulation.duration);
  EXPECT_EQ(a.simulation.control_period, b.simulation.control_period);
  EXPECT_EQ(a.simulation.step, b.simulation.step);
  EXPECT_EQ(a.trace_points, b.trace_points);
  EXPECT_EQ(a.objective.weights, b.objective.weights);
  const auto& ta = a.tuner;
  const auto& tb = b.tuner;
  EXPECT_EQ(ta.method, tb.method);
  EXPECT_EQ(ta.pso.particles, tb.pso.particles);
  EXPECT_EQ(ta.pso.iterations, tb.pso.iterations);
  EXPECT_EQ(ta.pso.w_max, tb.pso.w_max);
  EXPECT_EQ(ta.pso.w_min, tb.pso.w_min);
  EXPECT_EQ(ta.pso.c1, tb.pso.c1);
  EXPECT_EQ(ta.pso.c2, tb.pso.c2);
  EXPECT_EQ(ta.pso.velocity_clamp, tb.pso.velocity_clamp);
  EXPECT_EQ(ta.pso.seed, tb.pso.seed);
  EXPECT_EQ(ta.pso.stall_iterations, tb.pso.stall_iterations);
  EXPECT_EQ(ta.pso.stall_tolerance, tb.pso.stall_tolerance);
  EXPECT_EQ(ta.pso.max_seconds, tb.pso.max_seconds);
  ASSERT_EQ(ta.dimensions.size(), tb.dimensions.size());
  for (std::size_t i = 0; i < ta.dimensions.size(); ++i) {
    EXPECT_EQ(ta.dimensions[i].parameter, tb.dimensions[i].parameter) << i;
    EXPECT_EQ(ta.dimensions[i].lower, tb.dimensions[i].lower) << i;
    EXPECT_EQ(ta.dimensions[i].upper, tb.dimensions[i].upper) << i;
    EXPECT_EQ(ta.dimensions[i].log_scale, tb.dimensions[i].log_scale) << i;
  }
  EXPECT_EQ(ta.initial, tb.initial);
  EXPECT_EQ(ta.zn_step_amplitude, tb.zn_step_amplitude);
}

/// parse(to_json(s)) and parse_text(to_json(s).dump()) both give s back, and to_json is a fixed
/// point of the round trip.
void expect_round_trip(const JobSpec& s) {
  const json normalised = ehatune::wire::to_json(s);
  SCOPED_TRACE(normalised.dump());
  const JobSpec back = parse_job_spec(normalised);
  expect_same_spec(s, back);
  const JobSpec from_text = parse_job_spec_text(normalised.dump());
  expect_same_spec(s, from_text);
  EXPECT_EQ(ehatune::wire::to_json(back), normalised);
  EXPECT_NO_THROW(ehatune::wire::validate(s));
}

std::set<std::string> keys_of(const json& object) {
  std::set<std::string> keys;
  for (const auto& [key, value] : object.items()) keys.insert(key);
  return keys;
}

/// `[[[ ... ]]]` nested `depth` deep.
std::string nested_arrays(std::size_t depth) {
  return std::string(depth, '[') + std::string(depth, ']');
}

// ---------------------------------------------------------------------------------------------
// (a) defaults

TEST(JobSpecDefaults, EmptyObjectIsThePaperScenario) {
  const JobSpec s = parse_job_spec_text("{}");
  EXPECT_EQ(s.name, "");
  // Reference rig, nominal model derived.
  const RigParams rig{};
  for (const RigMember& m : rig_members())
    EXPECT_EQ(s.plant.rig.*m.member, rig.*m.member) << m.name;
  EXPECT_FALSE(s.plant.nominal.has_value());
  // Step of 0.01 m at t = 0.
  const auto* step = std::get_if<ehatune::StepReference>(&s.reference);
  ASSERT_NE(step, nullptr);
  EXPECT_EQ(step->amplitude, 0.01);
  EXPECT_EQ(step->t0, 0.0);
  // 0.5 s, T_c 1e-3, h 1e-5.
  EXPECT_EQ(s.simulation.duration, 0.5);
  EXPECT_EQ(s.simulation.control_period, 1e-3);
  EXPECT_EQ(s.simulation.step, 1e-5);
  EXPECT_EQ(s.trace_points, 500U);
  // Cost = RMSE.
  ASSERT_EQ(s.objective.weights.size(), 1U);
  EXPECT_EQ(s.objective.weights[0].first, Metric::rmse);
  EXPECT_EQ(s.objective.weights[0].second, 1.0);
  // SMC with the ZN surface of Table I and the default switching part.
  EXPECT_EQ(s.controller.type, ehatune::ControllerType::smc_pid);
  EXPECT_EQ(s.controller.gains.kp, 1020.0);
  EXPECT_EQ(s.controller.gains.ki, 6.8e4);
  EXPECT_EQ(s.controller.gains.kd, 3.876);
  EXPECT_EQ(s.controller.smc.lambda, 10.0);
  EXPECT_EQ(s.controller.smc.k_s, 10.0);
  EXPECT_EQ(s.controller.smc.phi, 15.0);
  // PSO 30 x 100 with the MODEL.md settings over kp, ki, kd.
  EXPECT_EQ(s.tuner.method, ehatune::TuningMethod::pso);
  EXPECT_EQ(s.tuner.pso.particles, 30U);
  EXPECT_EQ(s.tuner.pso.iterations, 100U);
  EXPECT_EQ(s.tuner.pso.w_max, 0.9);
  EXPECT_EQ(s.tuner.pso.w_min, 0.4);
  EXPECT_EQ(s.tuner.pso.c1, 2.0);
  EXPECT_EQ(s.tuner.pso.c2, 2.0);
  EXPECT_EQ(s.tuner.pso.velocity_clamp, 0.2);
  EXPECT_EQ(s.tuner.pso.stall_iterations, 0U);
  EXPECT_EQ(s.tuner.pso.max_seconds, 0.0);
  ASSERT_EQ(s.tuner.dimensions.size(), 3U);
  const TunedParameter order[] = {TunedParameter::kp, TunedParameter::ki, TunedParameter::kd};
  const double lower[] = {1.0, 0.0, 0.01};
  const double upper[] = {3000.0, 1e5, 20.0};
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(s.tuner.dimensions[i].parameter, order[i]);
    EXPECT_EQ(s.tuner.dimensions[i].lower, lower[i]);
    EXPECT_EQ(s.tuner.dimensions[i].upper, upper[i]);
    EXPECT_FALSE(s.tuner.dimensions[i].log_scale);
  }
  EXPECT_TRUE(s.tuner.initial.empty());
  EXPECT_EQ(s.tuner.zn_step_amplitude, 1e-3);
  // The same as the value-initialised JobSpec, field by field.
  expect_same_spec(s, JobSpec{});
  // 30 x 100 x 50 000 plant steps (+ the final run).
  EXPECT_DOUBLE_EQ(ehatune::plant_steps_per_job(s), 1.5e8 + 5e4);
}

// ---------------------------------------------------------------------------------------------
// (b) round trip

TEST(JobSpecRoundTrip, DefaultSpec) {
  expect_round_trip(JobSpec{});
}

TEST(JobSpecRoundTrip, LogScaleAndExtraDimensions) {
  const JobSpec s = parse_job_spec_text(R"({
    "tuner": {"tune": ["kd", "kp", "ki", "lambda", "phi"],
              "bounds": {"kp": [10, 3000], "ki": [1, 1e5], "lambda": [0, 50], "phi": [0.5, 40]},
              "log_scale": ["ki", "kp", "phi"]}})");
  ASSERT_EQ(s.tuner.dimensions.size(), 5U);
  // Canonical order, whatever the order of "tune".
  EXPECT_EQ(s.tuner.dimensions[0].parameter, TunedParameter::kp);
  EXPECT_EQ(s.tuner.dimensions[1].parameter, TunedParameter::ki);
  EXPECT_EQ(s.tuner.dimensions[2].parameter, TunedParameter::kd);
  EXPECT_EQ(s.tuner.dimensions[3].parameter, TunedParameter::lambda);
  EXPECT_EQ(s.tuner.dimensions[4].parameter, TunedParameter::phi);
  EXPECT_TRUE(s.tuner.dimensions[0].log_scale);
  EXPECT_TRUE(s.tuner.dimensions[1].log_scale);
  EXPECT_FALSE(s.tuner.dimensions[2].log_scale);
  EXPECT_FALSE(s.tuner.dimensions[3].log_scale);
  EXPECT_TRUE(s.tuner.dimensions[4].log_scale);
  EXPECT_EQ(s.tuner.dimensions[2].lower, 0.01);  // default kd box kept
  EXPECT_EQ(s.tuner.dimensions[3].upper, 50.0);
  expect_round_trip(s);
}

TEST(JobSpecRoundTrip, InitialParticles) {
  const JobSpec s = parse_job_spec_text(R"({
    "tuner": {"particles": 5, "iterations": 7, "seed": 18446744073709551615,
              "initial": [{"kp": 1020, "ki": 68000, "kd": 3.876},
                          {"kd": 0.1, "ki": 0, "kp": 2999.5}]}})");
  ASSERT_EQ(s.tuner.initial.size(), 2U);
  EXPECT_EQ(s.tuner.initial[0], (std::vector<double>{1020.0, 68000.0, 3.876}));
  EXPECT_EQ(s.tuner.initial[1], (std::vector<double>{2999.5, 0.0, 0.1}));  // dimension order
  EXPECT_EQ(s.tuner.pso.seed, std::numeric_limits<std::uint64_t>::max());
  expect_round_trip(s);
}

TEST(JobSpecRoundTrip, SineReference) {
  const JobSpec s = parse_job_spec_text(R"({
    "name": "sine tracking",
    "reference": {"type": "sine", "amplitude": -0.02, "frequency": 2.5},
    "objective": {"metric": "itae"},
    "simulation": {"duration": 2, "control_period": 2e-3, "step": 2e-5, "trace_points": 0}})");
  const auto* sine = std::get_if<ehatune::SineReference>(&s.reference);
  ASSERT_NE(sine, nullptr);
  EXPECT_EQ(sine->amplitude, -0.02);
  EXPECT_EQ(sine->frequency, 2.5);
  ASSERT_EQ(s.objective.weights.size(), 1U);
  EXPECT_EQ(s.objective.weights[0].first, Metric::itae);
  EXPECT_EQ(s.trace_points, 0U);
  expect_round_trip(s);
}

TEST(JobSpecRoundTrip, WeightedObjective) {
  const JobSpec s = parse_job_spec_text(R"({
    "objective": {"weights": {"settling_time": 0.5, "rmse": 1, "control_effort": 1e-6,
                              "overshoot": 0}}})");
  // Canonical (declaration) order, zero weights kept.
  const std::vector<std::pair<Metric, double>> expected{{Metric::rmse, 1.0},
                                                        {Metric::control_effort, 1e-6},
                                                        {Metric::overshoot, 0.0},
                                                        {Metric::settling_time, 0.5}};
  EXPECT_EQ(s.objective.weights, expected);
  expect_round_trip(s);
}

TEST(JobSpecRoundTrip, StandardFormGainsBecomeParallel) {
  const JobSpec s = parse_job_spec_text(R"({
    "controller": {"type": "pid", "gains": {"kp": 1020, "ti": 0.015, "td": 0.0038}}})");
  EXPECT_EQ(s.controller.type, ehatune::ControllerType::pid);
  EXPECT_EQ(s.controller.gains.kp, 1020.0);
  EXPECT_DOUBLE_EQ(s.controller.gains.ki, 1020.0 / 0.015);   // 6.8e4
  EXPECT_DOUBLE_EQ(s.controller.gains.kd, 1020.0 * 0.0038);  // 3.876
  EXPECT_NEAR(s.controller.gains.ki, 6.8e4, 1e-6);
  EXPECT_NEAR(s.controller.gains.kd, 3.876, 1e-12);
  expect_round_trip(s);

  // ti null (or absent) is no integral action; td absent is no derivative action.
  const JobSpec p = parse_job_spec_text(R"({
    "controller": {"type": "pid", "gains": {"kp": 500, "ti": null}}})");
  EXPECT_EQ(p.controller.gains.kp, 500.0);
  EXPECT_EQ(p.controller.gains.ki, 0.0);
  EXPECT_EQ(p.controller.gains.kd, 0.0);
  expect_round_trip(p);

  // SMC in standard form: kd = kp td > 0.
  const JobSpec smc = parse_job_spec_text(R"({"controller": {"gains": {"kp": 800, "td": 0.005}}})");
  EXPECT_EQ(smc.controller.gains.ki, 0.0);
  EXPECT_DOUBLE_EQ(smc.controller.gains.kd, 4.0);
  expect_round_trip(smc);
}

TEST(JobSpecRoundTrip, NominalOverrideAndEverythingElse) {
  const JobSpec s = parse_job_spec_text(R"({
    "name": "a \"quoted\" / name",
    "plant": {"M": 80, "B": 3000, "Ps": 2.1e7, "Pr": 5e5, "C_i": 1e-13, "F_c": 20, "F_s": 30,
              "nominal": {"a": 50, "b": 4e4, "c": -2000.5}},
    "controller": {"type": "smc_pid", "lambda": -3, "k_s": 0, "phi": 0.25,
                   "gains": {"kp": 1500, "ki": 0.5, "kd": 1e-3}},
    "reference": {"type": "step", "amplitude": -0.05, "t0": 0.1},
    "simulation": {"duration": 0.3, "control_period": 5e-4, "step": 5e-6, "trace_points": 17},
    "tuner": {"method": "ziegler_nichols", "particles": 3, "iterations": 2, "w_max": 1.2,
              "w_min": -0.1, "c1": 0, "c2": 1.5, "velocity_clamp": 1, "seed": 0,
              "stop": {"stall_iterations": 2, "stall_tolerance": 1e-3, "max_seconds": 12.5},
              "ziegler_nichols": {"step_amplitude": -2e-3}}})");
  ASSERT_TRUE(s.plant.nominal.has_value());
  EXPECT_EQ(s.plant.nominal->a, 50.0);
  EXPECT_EQ(s.plant.nominal->b, 4e4);
  EXPECT_EQ(s.plant.nominal->c, -2000.5);
  EXPECT_EQ(ehatune::effective_nominal(s.plant).c, -2000.5);
  EXPECT_EQ(s.tuner.method, ehatune::TuningMethod::ziegler_nichols);
  EXPECT_EQ(s.tuner.zn_step_amplitude, -2e-3);
  expect_round_trip(s);

  // A partial nominal override fills the rest from the rig.
  const JobSpec partial = parse_job_spec_text(R"({"plant": {"nominal": {"c": 1000}}})");
  const ehatune::NominalModel derived = ehatune::derive_nominal(RigParams{});
  ASSERT_TRUE(partial.plant.nominal.has_value());
  EXPECT_EQ(partial.plant.nominal->a, derived.a);
  EXPECT_EQ(partial.plant.nominal->b, derived.b);
  EXPECT_EQ(partial.plant.nominal->c, 1000.0);
  expect_round_trip(partial);
  // nominal: null is the derived model.
  EXPECT_FALSE(parse_job_spec_text(R"({"plant": {"nominal": null}})").plant.nominal.has_value());
}

TEST(JobSpecRoundTrip, SpecBuiltInCode) {
  JobSpec s;
  s.name = "built";
  s.plant.rig.M = 65.0;
  s.controller.gains = {900.0, 1.0 / 3.0, 0.1 + 0.2};
  s.reference = ehatune::SineReference{0.015, 0.7};
  s.objective.weights = {{Metric::iae, 2.0}};
  s.tuner.pso.particles = 8;
  s.tuner.pso.iterations = 9;
  s.tuner.dimensions = {TunedDimension{TunedParameter::kp, 1e-3, 4000.0, true},
                        TunedDimension{TunedParameter::kd, 0.001, 50.0, true}};
  s.tuner.initial = {{1234.5678901234567, 0.1}, {4000.0, 50.0}, {1e-3, 0.001}};
  expect_round_trip(s);
}

// ---------------------------------------------------------------------------------------------
// (c) bad specs, table-driven

struct BadSpec {
  std::string name;
  std::string text;
  std::string code;
  std::string path;
};

std::string three_initial() {
  return R"({"tuner": {"particles": 2, "initial": [{"kp": 500, "ki": 0, "kd": 1},)"
         R"({"kp": 600, "ki": 0, "kd": 1}, {"kp": 700, "ki": 0, "kd": 1}]}})";
}

const std::vector<BadSpec>& bad_specs() {
  static const std::vector<BadSpec> cases{
      // unknown keys, one per level
      {"unknown root key", R"({"foo": 1})", "unknown_key", "/foo"},
      {"stop at the root", R"({"stop": {}})", "unknown_key", "/stop"},
      {"key needing escape", R"({"a/b~c": 1})", "unknown_key", "/a~1b~0c"},
      {"unknown plant key", R"({"plant": {"mass": 50}})", "unknown_key", "/plant/mass"},
      {"unknown nominal key", R"({"plant": {"nominal": {"d": 1}}})", "unknown_key",
       "/plant/nominal/d"},
      {"unknown controller key", R"({"controller": {"gain": 1}})", "unknown_key",
       "/controller/gain"},
      {"unknown gains key", R"({"controller": {"gains": {"kp": 1, "kx": 1}}})", "unknown_key",
       "/controller/gains/kx"},
      {"step key on a sine", R"({"reference": {"type": "sine", "t0": 0}})", "unknown_key",
       "/reference/t0"},
      {"sine key on a step", R"({"reference": {"frequency": 1}})", "unknown_key",
       "/reference/frequency"},
      {"unknown simulation key", R"({"simulation": {"dt": 1e-5}})", "unknown_key",
       "/simulation/dt"},
      {"unknown objective key", R"({"objective": {"metric": "rmse", "scale": 2}})", "unknown_key",
       "/objective/scale"},
      {"unknown tuner key", R"({"tuner": {"swarm": 30}})", "unknown_key", "/tuner/swarm"},
      {"unknown bounds key", R"({"tuner": {"bounds": {"gain": [1, 2]}}})", "invalid_value",
       "/tuner/bounds/gain"},
      {"unknown stop key", R"({"tuner": {"stop": {"patience": 3}}})", "unknown_key",
       "/tuner/stop/patience"},
      {"unknown ZN key", R"({"tuner": {"ziegler_nichols": {"amplitude": 1e-3}}})", "unknown_key",
       "/tuner/ziegler_nichols/amplitude"},
      {"unknown initial-particle key",
       R"({"tuner": {"initial": [{"kp": 500, "ki": 0, "kd": 1, "lambda": 1}]}})", "unknown_key",
       "/tuner/initial/0/lambda"},
      {"unknown weight metric", R"({"objective": {"weights": {"mse": 1}}})", "invalid_value",
       "/objective/weights/mse"},
      // wrong types
      {"root is an array", R"([])", "wrong_type", ""},
      {"root is a number", R"(5)", "wrong_type", ""},
      {"string for a number", R"({"plant": {"Ps": "10e6"}})", "wrong_type", "/plant/Ps"},
      {"number for an object", R"({"simulation": 0.5})", "wrong_type", "/simulation"},
      {"array for an object", R"({"controller": {"gains": [1020, 68000, 3.876]}})", "wrong_type",
       "/controller/gains"},
      {"null for an object", R"({"plant": null})", "wrong_type", "/plant"},
      {"bool for an integer", R"({"tuner": {"particles": true}})", "wrong_type",
       "/tuner/particles"},
      {"bool for a number", R"({"reference": {"amplitude": true}})", "wrong_type",
       "/reference/amplitude"},
      {"fraction for an integer", R"({"tuner": {"iterations": 2.5}})", "wrong_type",
       "/tuner/iterations"},
      {"number for a string", R"({"name": 5})", "wrong_type", "/name"},
      {"string for a list", R"({"tuner": {"tune": "kp"}})", "wrong_type", "/tuner/tune"},
      {"number in the tune list", R"({"tuner": {"tune": ["kp", 1]}})", "wrong_type",
       "/tuner/tune/1"},
      {"string bound", R"({"tuner": {"bounds": {"kp": ["1", 2]}}})", "wrong_type",
       "/tuner/bounds/kp/0"},
      {"object for an initial particle", R"({"tuner": {"initial": {}}})", "wrong_type",
       "/tuner/initial"},
      {"array initial particle", R"({"tuner": {"initial": [[500, 0, 1]]}})", "wrong_type",
       "/tuner/initial/0"},
      {"number for the metric", R"({"objective": {"metric": 5}})", "wrong_type",
       "/objective/metric"},
      // non-finite numbers: nlohmann refuses 1e400 while parsing (number overflow)
      {"overflowing number", R"({"plant": {"M": 1e400}})", "invalid_value", "/plant/M"},
      {"overflowing bound", R"({"tuner": {"bounds": {"kp": [1, -1e400]}}})", "invalid_value",
       "/tuner/bounds/kp/1"},
      {"overflowing initial value", R"({"tuner": {"initial": [{"kp": 1e999, "ki": 0, "kd": 1}]}})",
       "invalid_value", "/tuner/initial/0/kp"},
      {"overflowing root", R"(1e400)", "invalid_value", ""},
      // physical parameters
      {"zero mass", R"({"plant": {"M": 0}})", "out_of_range", "/plant/M"},
      {"negative bulk modulus", R"({"plant": {"beta": -7e8}})", "out_of_range", "/plant/beta"},
      {"negative leakage", R"({"plant": {"C_i": -1e-12}})", "out_of_range", "/plant/C_i"},
      {"zero half stroke", R"({"plant": {"x_s": 0}})", "out_of_range", "/plant/x_s"},
      {"return at supply pressure", R"({"plant": {"Pr": 1e7}})", "invalid_value", "/plant/Pr"},
      {"return above supply pressure", R"({"plant": {"Ps": 1e6, "Pr": 2e6}})", "invalid_value",
       "/plant/Pr"},
      {"nominal c zero", R"({"plant": {"nominal": {"c": 0}}})", "invalid_value",
       "/plant/nominal/c"},
      // bounds
      {"inverted bounds", R"({"tuner": {"bounds": {"kp": [3000, 1]}}})", "invalid_value",
       "/tuner/bounds/kp/1"},
      {"empty bounds", R"({"tuner": {"bounds": {"kp": [5, 5]}}})", "invalid_value",
       "/tuner/bounds/kp/1"},
      {"one bound", R"({"tuner": {"bounds": {"ki": [0]}}})", "invalid_value", "/tuner/bounds/ki"},
      {"three bounds", R"({"tuner": {"bounds": {"kd": [0.1, 1, 2]}}})", "invalid_value",
       "/tuner/bounds/kd"},
      {"bounds not an array", R"({"tuner": {"bounds": {"kd": 2}}})", "wrong_type",
       "/tuner/bounds/kd"},
      {"bounds of an untuned parameter", R"({"tuner": {"bounds": {"lambda": [0, 50]}}})",
       "invalid_value", "/tuner/bounds/lambda"},
      {"log scale from 0", R"({"tuner": {"log_scale": ["ki"]}})", "invalid_value",
       "/tuner/bounds/ki/0"},
      {"log scale of an untuned parameter", R"({"tuner": {"log_scale": ["phi"]}})", "invalid_value",
       "/tuner/log_scale/0"},
      {"phi lower bound 0", R"({"tuner": {"tune": ["phi"], "bounds": {"phi": [0, 10]}}})",
       "out_of_range", "/tuner/bounds/phi/0"},
      {"unknown tuned parameter", R"({"tuner": {"tune": ["kp", "gain"]}})", "invalid_value",
       "/tuner/tune/1"},
      {"parameter tuned twice", R"({"tuner": {"tune": ["kp", "kp"]}})", "invalid_value",
       "/tuner/tune/1"},
      {"nothing tuned", R"({"tuner": {"tune": []}})", "invalid_value", "/tuner/tune"},
      // timing
      {"control period not a multiple of step", R"({"simulation": {"control_period": 1.5e-5}})",
       "invalid_value", "/simulation/control_period"},
      {"duration not a multiple of the control period", R"({"simulation": {"duration": 0.5005}})",
       "invalid_value", "/simulation/duration"},
      {"zero step", R"({"simulation": {"step": 0}})", "out_of_range", "/simulation/step"},
      {"negative duration", R"({"simulation": {"duration": -1}})", "out_of_range",
       "/simulation/duration"},
      // budgets
      {"a million particles", R"({"tuner": {"particles": 1e6}})", "out_of_range",
       "/tuner/particles"},
      {"no particles", R"({"tuner": {"particles": 0}})", "out_of_range", "/tuner/particles"},
      {"too many iterations", R"({"tuner": {"iterations": 20000}})", "out_of_range",
       "/tuner/iterations"},
      {"too many plant steps per job", R"({"tuner": {"particles": 1000, "iterations": 10000}})",
       "over_limit", "/tuner/iterations"},
      {"too many steps per simulation", R"({"simulation": {"step": 1e-9}})", "over_limit",
       "/simulation/step"},
      {"too many trace points", R"({"simulation": {"trace_points": 200000}})", "out_of_range",
       "/simulation/trace_points"},
      {"name too long", R"({"name": ")" + std::string(201, 'x') + R"("})", "over_limit", "/name"},
      {"stall window past the iterations", R"({"tuner": {"stop": {"stall_iterations": 101}}})",
       "out_of_range", "/tuner/stop/stall_iterations"},
      // objective
      {"unknown metric", R"({"objective": {"metric": "mse"}})", "invalid_value",
       "/objective/metric"},
      {"step metric on a sine",
       R"({"reference": {"type": "sine"}, "objective": {"metric": "overshoot"}})", "invalid_value",
       "/objective"},
      {"weighted step metric on a sine",
       R"({"reference": {"type": "sine"}, "objective": {"weights": {"rmse": 1, "settling_time": 0.1}}})",
       "invalid_value", "/objective"},
      {"metric and weights", R"({"objective": {"metric": "rmse", "weights": {"rmse": 1}}})",
       "invalid_value", "/objective/weights"},
      {"all weights zero", R"({"objective": {"weights": {"rmse": 0}}})", "invalid_value",
       "/objective/weights"},
      {"negative weight", R"({"objective": {"weights": {"iae": -1}}})", "out_of_range",
       "/objective/weights/iae"},
      // controller
      {"unknown controller type", R"({"controller": {"type": "lqr"}})", "invalid_value",
       "/controller/type"},
      {"SMC with kd = 0", R"({"controller": {"gains": {"kd": 0}}})", "out_of_range",
       "/controller/gains/kd"},
      {"SMC in standard form without td", R"({"controller": {"gains": {"kp": 1000, "ti": 0.01}}})",
       "out_of_range", "/controller/gains/kd"},
      {"SMC tuning kd from 0", R"({"tuner": {"bounds": {"kd": [0, 20]}}})", "out_of_range",
       "/tuner/bounds/kd/0"},
      {"parallel and standard gains",
       R"({"controller": {"gains": {"kp": 1000, "ki": 1, "td": 0.004}}})", "invalid_value",
       "/controller/gains/td"},
      {"zero integral time", R"({"controller": {"gains": {"kp": 1000, "ti": 0, "td": 0.004}}})",
       "out_of_range", "/controller/gains/ti"},
      {"zero boundary layer", R"({"controller": {"phi": 0}})", "out_of_range", "/controller/phi"},
      // initial particles
      {"initial particle outside the bounds",
       R"({"tuner": {"initial": [{"kp": 5000, "ki": 0, "kd": 1}]}})", "out_of_range",
       "/tuner/initial/0/kp"},
      {"initial particle missing a parameter",
       R"({"tuner": {"initial": [{"kp": 500, "ki": 0, "kd": 1}, {"kp": 500, "ki": 0}]}})",
       "missing_key", "/tuner/initial/1/kd"},
      {"more initial particles than particles", three_initial(), "over_limit", "/tuner/initial"},
      // seed
      {"negative seed", R"({"tuner": {"seed": -1}})", "out_of_range", "/tuner/seed"},
      {"fractional seed", R"({"tuner": {"seed": 1.5}})", "wrong_type", "/tuner/seed"},
      {"seed of 2^64", R"({"tuner": {"seed": 1.8446744073709552e19}})", "out_of_range",
       "/tuner/seed"},
      // reference
      {"amplitude at the stroke", R"({"reference": {"amplitude": 0.1}})", "out_of_range",
       "/reference/amplitude"},
      {"sine beyond the stroke", R"({"reference": {"type": "sine", "amplitude": -0.15}})",
       "out_of_range", "/reference/amplitude"},
      {"default step beyond a short stroke", R"({"plant": {"x_s": 0.005}})", "out_of_range",
       "/reference/amplitude"},
      {"zero step amplitude", R"({"reference": {"amplitude": 0}})", "invalid_value",
       "/reference/amplitude"},
      {"step after the end", R"({"reference": {"t0": 0.5}})", "out_of_range", "/reference/t0"},
      {"unknown reference type", R"({"reference": {"type": "ramp"}})", "invalid_value",
       "/reference/type"},
      // tuner settings
      {"unknown method", R"({"tuner": {"method": "ga"}})", "invalid_value", "/tuner/method"},
      {"w_min above w_max", R"({"tuner": {"w_min": 0.95}})", "invalid_value", "/tuner/w_min"},
      {"velocity clamp above 1", R"({"tuner": {"velocity_clamp": 1.5}})", "out_of_range",
       "/tuner/velocity_clamp"},
      {"negative c1", R"({"tuner": {"c1": -1}})", "out_of_range", "/tuner/c1"},
      {"ZN step beyond the stroke",
       R"({"tuner": {"method": "ziegler_nichols", "ziegler_nichols": {"step_amplitude": 0.2}}})",
       "out_of_range", "/tuner/ziegler_nichols/step_amplitude"},
      // JSON text
      {"truncated JSON", R"({"plant": )", "malformed_json", ""},
      {"trailing garbage", R"({}})", "malformed_json", ""},
      {"empty text", "", "malformed_json", ""},
      {"comment", R"({} // paper)", "malformed_json", ""},
      {"nested deeper than 64", R"({"name": )" + nested_arrays(70) + "}", "invalid_value", ""},
  };
  return cases;
}

TEST(JobSpecErrors, TableHasEnoughCases) {
  EXPECT_GE(bad_specs().size(), 35U);
  std::printf("measured: %zu bad specs in the table\n", bad_specs().size());
}

TEST(JobSpecErrors, EveryBadSpecNamesItsPathAndCode) {
  for (const BadSpec& c : bad_specs()) {
    SCOPED_TRACE(c.name + ": " + c.text.substr(0, 200));
    try {
      (void)parse_job_spec_text(c.text);
      ADD_FAILURE() << "accepted";
    } catch (const SpecError& e) {
      EXPECT_EQ(e.path(), c.path);
      EXPECT_EQ(e.code(), c.code);
      const std::string message = e.what();
      // Every message starts with the path ("/" for the root) and then says what is wrong.
      const std::string prefix = (c.path.empty() ? std::string("/") : c.path) + ": ";
      EXPECT_EQ(message.rfind(prefix, 0), 0U) << message;
      EXPECT_GT(message.size(), prefix.size() + 5) << message;
      EXPECT_NE(message.find(c.path), std::string::npos) << message;
    } catch (const std::exception& e) {
      ADD_FAILURE() << "threw something else than SpecError: " << e.what();
    }
  }
}

TEST(JobSpecErrors, MessagesSayWhatIsWrong) {
  const auto message_of = [](const std::string& text) {
    try {
      (void)parse_job_spec_text(text);
    } catch (const SpecError& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  EXPECT_NE(message_of(R"({"foo": 1})").find("unknown key \"foo\""), std::string::npos);
  EXPECT_NE(message_of(R"({"foo": 1})").find("tuner"), std::string::npos);  // lists known keys
  EXPECT_NE(message_of(R"({"plant": {"M": 0}})").find("> 0"), std::string::npos);
  EXPECT_NE(message_of(R"({"plant": {"M": 1e400}})").find("finite"), std::string::npos);
  EXPECT_NE(message_of(R"({"tuner": {"particles": 1e6}})").find("1000"), std::string::npos);
  EXPECT_NE(message_of(R"({"objective": {"metric": "mse"}})").find("rmse"), std::string::npos);
  EXPECT_NE(message_of(R"({"plant": )").find("byte"), std::string::npos);
  EXPECT_NE(message_of(R"({"name": )" + nested_arrays(70) + "}").find("64"), std::string::npos);
  EXPECT_NE(message_of(R"({"controller": {"gains": {"kd": 0}}})").find("kd"), std::string::npos);
}

TEST(JobSpecErrors, NonFiniteValuesBuiltInCode) {
  // A document built in code can hold infinities and NaN; they are rejected at their path.
  const double inf = std::numeric_limits<double>::infinity();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const struct {
    json document;
    const char* path;
  } cases[] = {
      {json{{"plant", {{"M", inf}}}}, "/plant/M"},
      {json{{"controller", {{"gains", {{"kp", nan}}}}}}, "/controller/gains/kp"},
      {json{{"tuner", {{"bounds", {{"ki", json::array({0.0, inf})}}}}}}, "/tuner/bounds/ki/1"},
      {json{{"simulation", {{"duration", -inf}}}}, "/simulation/duration"},
      {json{{"tuner", {{"particles", inf}}}}, "/tuner/particles"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.path);
    try {
      (void)parse_job_spec(c.document);
      ADD_FAILURE() << "accepted";
    } catch (const SpecError& e) {
      EXPECT_EQ(e.path(), c.path);
      EXPECT_TRUE(e.code() == "invalid_value" || e.code() == "wrong_type") << e.code();
    }
  }
}

TEST(JobSpecErrors, NestingLimitIsSixtyFourLevels) {
  EXPECT_NO_THROW((void)ehatune::wire::parse_json_text(nested_arrays(64)));
  try {
    (void)ehatune::wire::parse_json_text(nested_arrays(65));
    ADD_FAILURE() << "65 levels accepted";
  } catch (const SpecError& e) {
    EXPECT_EQ(e.path(), "");
  }
  // Past the depth limit the nesting error wins over a number error.
  try {
    (void)ehatune::wire::parse_json_text("[" + nested_arrays(65) + ", 1e400]");
    ADD_FAILURE() << "accepted";
  } catch (const SpecError& e) {
    EXPECT_EQ(e.path(), "");
    EXPECT_NE(std::string(e.what()).find("nested"), std::string::npos) << e.what();
  }
  // Far too deep: rejected without building (or recursing through) the document.
  EXPECT_THROW((void)ehatune::wire::parse_json_text(nested_arrays(200000)), SpecError);
  // A spec 64 levels deep is fine as JSON and fails only on its meaning.
  try {
    (void)parse_job_spec_text(R"({"name": )" + nested_arrays(63) + "}");
    ADD_FAILURE() << "accepted";
  } catch (const SpecError& e) {
    EXPECT_EQ(e.code(), "wrong_type");
    EXPECT_EQ(e.path(), "/name");
  }
}

TEST(JobSpecErrors, CustomLimits) {
  JobLimits limits;
  limits.max_particles = 10;
  limits.max_initial_particles = 1;
  limits.max_trace_points = 50;
  limits.max_steps_per_simulation = 10000;
  limits.max_plant_steps_per_job = 1e6;
  const auto rejects = [&](const std::string& text, const std::string& code,
                           const std::string& path) {
    SCOPED_TRACE(text);
    try {
      (void)parse_job_spec_text(text, limits);
      ADD_FAILURE() << "accepted";
    } catch (const SpecError& e) {
      EXPECT_EQ(e.code(), code);
      EXPECT_EQ(e.path(), path);
      return std::string(e.what());
    }
    return std::string();
  };
  const std::string small = R"("simulation": {"duration": 0.05, "trace_points": 50})";
  rejects(R"({)" + small + R"(, "tuner": {"particles": 11}})", "out_of_range", "/tuner/particles");
  rejects(R"({"simulation": {"duration": 0.05, "trace_points": 51}})", "out_of_range",
          "/simulation/trace_points");
  rejects(R"({"simulation": {"duration": 0.2}})", "over_limit", "/simulation/step");
  rejects(R"({)" + small + R"(, "tuner": {"particles": 10, "iterations": 20}})", "over_limit",
          "/tuner/iterations");
  const std::string message =
      rejects(R"({)" + small +
                  R"(, "tuner": {"particles": 4, "iterations": 2, "initial": [)"
                  R"({"kp": 1, "ki": 0, "kd": 1}, {"kp": 2, "ki": 0, "kd": 1}]}})",
              "over_limit", "/tuner/initial");
  // The message states the limit that applies (1 here), not the particle count.
  EXPECT_NE(message.find("at most 1 "), std::string::npos) << message;
  // Within the limits it is fine: 10 x 20 x 5000 = 1e6 steps.
  EXPECT_NO_THROW((void)parse_job_spec_text(
      R"({)" + small + R"(, "tuner": {"particles": 10, "iterations": 19}})", limits));
}

TEST(JobSpecValidate, SpecsBuiltInCode) {
  EXPECT_NO_THROW(ehatune::wire::validate(JobSpec{}));
  const auto rejects = [](const JobSpec& s, const std::string& path) {
    try {
      ehatune::wire::validate(s);
      ADD_FAILURE() << "accepted, expected " << path;
    } catch (const SpecError& e) {
      EXPECT_EQ(e.path(), path) << e.what();
    }
  };
  JobSpec s;
  s.plant.rig.M = -1.0;
  rejects(s, "/plant/M");
  s = JobSpec{};
  s.controller.gains.kd = std::numeric_limits<double>::quiet_NaN();
  rejects(s, "/controller/gains/kd");
  s = JobSpec{};
  s.simulation.step = 3e-5;
  rejects(s, "/simulation/control_period");
  s = JobSpec{};
  s.tuner.initial = {{500.0, 0.0, 1.0, 7.0}};  // one value too many: not silently dropped
  rejects(s, "/tuner/initial/0");
  s.tuner.initial = {{500.0, 0.0}};
  rejects(s, "/tuner/initial/0");
  s = JobSpec{};
  s.tuner.dimensions.push_back(TunedDimension{TunedParameter::kp, 1.0, 2.0, false});
  rejects(s, "/tuner/tune/3");  // kp twice
  s = JobSpec{};
  s.trace_points = 1'000'000;
  rejects(s, "/simulation/trace_points");
}

// ---------------------------------------------------------------------------------------------
// (d) the normalised spec

TEST(JobSpecNormalised, HasEverySectionAndKey) {
  const json n = ehatune::wire::to_json(JobSpec{});
  EXPECT_EQ(keys_of(n), (std::set<std::string>{"name", "plant", "controller", "reference",
                                               "simulation", "objective", "tuner"}));
  std::set<std::string> rig_keys;
  for (const RigMember& m : rig_members()) rig_keys.insert(m.name);
  EXPECT_EQ(keys_of(n["plant"]), rig_keys);
  EXPECT_EQ(n["plant"]["M"], 50.0);
  EXPECT_EQ(keys_of(n["controller"]),
            (std::set<std::string>{"type", "lambda", "k_s", "phi", "gains"}));
  EXPECT_EQ(n["controller"]["type"], "smc_pid");
  EXPECT_EQ(keys_of(n["controller"]["gains"]), (std::set<std::string>{"kp", "ki", "kd"}));
  EXPECT_EQ(keys_of(n["reference"]), (std::set<std::string>{"type", "amplitude", "t0"}));
  EXPECT_EQ(n["reference"]["type"], "step");
  EXPECT_EQ(keys_of(n["simulation"]),
            (std::set<std::string>{"duration", "control_period", "step", "trace_points"}));
  EXPECT_EQ(n["objective"], (json{{"weights", {{"rmse", 1.0}}}}));
  EXPECT_EQ(keys_of(n["tuner"]),
            (std::set<std::string>{"method", "particles", "iterations", "w_max", "w_min", "c1",
                                   "c2", "velocity_clamp", "seed", "tune", "bounds", "log_scale",
                                   "initial", "stop", "ziegler_nichols", "constraints",
                                   "recheck_tolerance"}));
  EXPECT_EQ(n["tuner"]["method"], "pso");
  EXPECT_EQ(n["tuner"]["tune"], (json{"kp", "ki", "kd"}));
  EXPECT_EQ(n["tuner"]["bounds"],
            (json{{"kp", {1.0, 3000.0}}, {"ki", {0.0, 1e5}}, {"kd", {0.01, 20.0}}}));
  EXPECT_EQ(n["tuner"]["log_scale"], json::array());
  EXPECT_EQ(n["tuner"]["initial"], json::array());
  EXPECT_EQ(keys_of(n["tuner"]["stop"]),
            (std::set<std::string>{"stall_iterations", "stall_tolerance", "max_seconds"}));
  EXPECT_EQ(keys_of(n["tuner"]["ziegler_nichols"]), (std::set<std::string>{"step_amplitude"}));
  // Integers stay integers.
  EXPECT_TRUE(n["tuner"]["particles"].is_number_unsigned());
  EXPECT_TRUE(n["tuner"]["seed"].is_number_unsigned());
  EXPECT_TRUE(n["simulation"]["trace_points"].is_number_unsigned());

  // Optional sections appear when used.
  const json sine = ehatune::wire::to_json(
      parse_job_spec_text(R"({"plant": {"nominal": {"a": 1}}, "reference": {"type": "sine"}})"));
  EXPECT_EQ(keys_of(sine["plant"]["nominal"]), (std::set<std::string>{"a", "b", "c"}));
  EXPECT_EQ(keys_of(sine["reference"]), (std::set<std::string>{"type", "amplitude", "frequency"}));
}

TEST(JobSpecNormalised, EveryKeyOfTheNormalisedSpecIsAccepted) {
  // The normalised spec is itself a spec: each section alone parses back (no key is write-only).
  const json n = ehatune::wire::to_json(parse_job_spec_text(
      R"({"plant": {"nominal": {"a": 1}}, "tuner": {"log_scale": ["kp"],
          "initial": [{"kp": 5, "ki": 6, "kd": 7}]}})"));
  for (const auto& [section, value] : n.items()) {
    SCOPED_TRACE(section);
    EXPECT_NO_THROW((void)parse_job_spec(json{{section, value}}));
  }
}

}  // namespace
