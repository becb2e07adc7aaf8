// openapi.json's JobSpec schema means what the parser means: valid and invalid specs go through
// wire::parse_job_spec_text and through python3-jsonschema (tests/jobspec_schema.py) against the
// schema, and any disagreement a schema can express fails. The rules a schema cannot express
// (cross-field ones) are cases of their own: the parser rejects them, the schema accepts them,
// and the schema's descriptions must name each.

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "ehatune/core/job.hpp"
#include "ehatune/wire/job_spec_json.hpp"

#ifndef EHATUNE_OPENAPI_JSON
#error "EHATUNE_OPENAPI_JSON must name server/openapi.json"
#endif
#ifndef EHATUNE_SCHEMA_CHECK
#error "EHATUNE_SCHEMA_CHECK must name tests/jobspec_schema.py"
#endif

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

enum class Expect { valid, invalid, parser_only };

struct Case {
  std::string text;
  Expect expect;
  /// parser_only: a phrase the schema's descriptions must contain (where it says so).
  std::string described = {};
};

std::vector<Case> cases() {
  const std::string readme_example = R"({
    "name": "rig 3, after valve swap",
    "plant": {"Ps": 10e6, "beta": 7e8, "M": 50, "C_i": 0, "F_c": 0,
              "nominal": {"a": 80, "b": 54645, "c": 2666}},
    "controller": {"type": "smc_pid", "lambda": 10, "k_s": 10, "phi": 15,
                   "gains": {"kp": 1020, "ki": 6.8e4, "kd": 3.876}},
    "reference": {"type": "step", "amplitude": 0.01, "t0": 0},
    "simulation": {"duration": 0.5, "control_period": 1e-3, "step": 1e-5, "trace_points": 500},
    "objective": {"metric": "rmse"},
    "tuner": {"method": "pso", "particles": 30, "iterations": 100, "seed": 1,
              "w_max": 0.9, "w_min": 0.4, "c1": 2, "c2": 2, "velocity_clamp": 0.2,
              "tune": ["kp", "ki", "kd"],
              "bounds": {"kp": [1, 3000], "ki": [0, 1e5], "kd": [0.01, 20]},
              "log_scale": [],
              "initial": [{"kp": 1020, "ki": 6.8e4, "kd": 3.876}],
              "stop": {"stall_iterations": 0, "stall_tolerance": 0, "max_seconds": 0},
              "ziegler_nichols": {"step_amplitude": 0.001}}})";
  using enum Expect;
  return {
      // --- valid -------------------------------------------------------------------------------
      {"{}", valid},
      {R"({"name": "rig 3"})", valid},
      {R"({"plant": {"Ps": 2e7, "Pr": 1e5}})", valid},
      {R"({"plant": {"C_i": 1e-12, "C_e": 0, "F_c": 10, "F_s": 20, "K_s": 0, "B": 0}})", valid},
      {R"({"plant": {"nominal": {"a": 70, "b": 5e4, "c": -2000}}})", valid},
      {R"({"plant": {"nominal": null}})", valid},
      {R"({"controller": {"type": "pid", "gains": {"kp": 1000, "ki": 0, "kd": 0}}})", valid},
      {R"({"controller": {"gains": {"kp": 1020, "ti": 0.015, "td": 0.0038}}})", valid},
      {R"({"controller": {"gains": {"kp": 1000, "ti": null, "td": 0.004}}})", valid},
      {R"({"controller": {"gains": {"kp": 500}, "lambda": -3, "k_s": 0, "phi": 0.5}})", valid},
      {R"({"reference": {"type": "sine", "amplitude": 0.005, "frequency": 2}})", valid},
      {R"({"reference": {"amplitude": -0.01, "t0": 0.1}})", valid},
      {R"({"simulation": {"duration": 0.2, "control_period": 2e-3, "step": 1e-5,
                          "trace_points": 0}})",
       valid},
      {R"({"objective": {"metric": "overshoot"}})", valid},
      {R"({"objective": {"weights": {"rmse": 1, "chattering": 0.001}}})", valid},
      {R"({"objective": {"weights": {"rmse": 1, "iae": 0}}})", valid},
      {R"({"tuner": {"tune": ["kd", "kp"], "bounds": {"kp": [10, 100]}}})", valid},
      {R"({"tuner": {"log_scale": ["kp", "kd"]}})", valid},
      {R"({"tuner": {"particles": 4, "initial": [{"kp": 900, "ki": 5e4, "kd": 3}]}})", valid},
      {R"({"tuner": {"stop": {"stall_iterations": 5, "stall_tolerance": 1e-9,
                               "max_seconds": 10}}})",
       valid},
      {R"({"tuner": {"method": "ziegler_nichols", "ziegler_nichols": {"step_amplitude": -0.002}}})",
       valid},
      {R"({"tuner": {"method": "ziegler_nichols", "ziegler_nichols": {"max_watch": 30}}})", valid},
      {R"({"tuner": {"tune": ["lambda", "phi"], "bounds": {"phi": [1, 50]}}})", valid},
      {R"({"tuner": {"velocity_clamp": 1, "c1": 0, "c2": 0, "w_max": 0.5, "w_min": 0.5,
                     "seed": 18446744073709551615}})",
       valid},
      {R"({"tuner": {"method": "identify", "identify": {"M": [30, 90], "beta": [1e8, 2e9]}}, "data": {"t": [0, 0.001, 0.002, 0.003, 0.004, 0.005, 0.006, 0.007, 0.008, 0.009], "u": [1, 1, 1, 1, 1, 0, 0, 0, 0, 0], "x_p": [0, 0, 0, 0, 0, 0, 0, 0, 0, 0]}})", valid},
      {R"({"tuner": {"method": "identify", "identify": {"M": [30, 90], "beta": [1e8, 2e9]}}, "data": {"t": [0, 0.001, 0.002, 0.003, 0.004, 0.005, 0.006, 0.007, 0.008, 0.009], "x_r": [0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01], "x_p": [0, 0, 0, 0, 0, 0, 0, 0, 0, 0]}})", valid},
      {R"({"tuner": {"method": "identify", "identify": {"F_c": [0, 300], "K_v": [1e-9, 1e-7]}}, "data": {"t": [0, 0.001, 0.002, 0.003, 0.004, 0.005, 0.006, 0.007, 0.008, 0.009], "u": [1, 1, 1, 1, 1, 0, 0, 0, 0, 0], "x_p": [0, 0, 0, 0, 0, 0, 0, 0, 0, 0]}})", valid},
      {readme_example, valid},
      {ehatune::wire::to_json(ehatune::JobSpec{}).dump(), valid},  // what `ehatune spec` prints

      // --- invalid, and the schema says so ------------------------------------------------------
      {"[]", invalid},
      {"42", invalid},
      {R"({"foo": 1})", invalid},
      {R"({"name": 5})", invalid},
      {R"({"plant": {"Ps": -5}})", invalid},
      {R"({"plant": {"Ps": 0}})", invalid},
      {R"({"plant": {"beta": "stiff"}})", invalid},
      {R"({"plant": {"M": -1}})", invalid},
      {R"({"plant": {"B": -1}})", invalid},
      {R"({"plant": {"v_t": 0}})", invalid},
      {R"({"plant": {"Px": 1}})", invalid},
      {R"({"plant": {"nominal": {"c": 0}}})", invalid},
      {R"({"plant": {"nominal": {"d": 1}}})", invalid},
      {R"({"controller": {"type": "p"}})", invalid},
      {R"({"controller": {"phi": 0}})", invalid},
      {R"({"controller": {"k_s": -1}})", invalid},
      {R"({"controller": {"gains": {"kp": 1000, "ki": 5e4, "ti": 0.02}}})", invalid},
      {R"({"controller": {"gains": {"kd": 3, "td": 0.004}}})", invalid},
      {R"({"controller": {"gains": {"ti": -1}}})", invalid},
      {R"({"controller": {"gains": {"kp": 1000, "td": -0.1}}})", invalid},
      {R"({"controller": {"gains": {"kq": 1}}})", invalid},
      {R"({"reference": {"type": "ramp"}})", invalid},
      {R"({"reference": {"type": "step", "frequency": 2}})", invalid},
      {R"({"reference": {"type": "sine", "t0": 0.1}})", invalid},
      {R"({"reference": {"amplitude": 0}})", invalid},
      {R"({"reference": {"type": "sine", "frequency": 0}})", invalid},
      {R"({"reference": {"t0": -1}})", invalid},
      {R"({"simulation": {"duration": 0}})", invalid},
      {R"({"simulation": {"step": -1e-5}})", invalid},
      {R"({"simulation": {"trace_points": -1}})", invalid},
      {R"({"simulation": {"trace_points": 1.5}})", invalid},
      {R"({"simulation": {"trace_points": 200000}})", invalid},
      {R"({"simulation": {"dt": 1e-5}})", invalid},
      {R"({"objective": {"metric": "overshoot_pct"}})", invalid},
      {R"({"objective": {"metric": "speed"}})", invalid},
      {R"({"objective": {"weights": {"rmse": -1}}})", invalid},
      {R"({"objective": {"weights": {"rmse": 1, "foo": 1}}})", invalid},
      {R"({"objective": {"metric": "rmse", "weights": {"iae": 1}}})", invalid},
      {R"({"objective": {"weights": {}}})", invalid},
      {R"({"tuner": {"method": "ga"}})", invalid},
      {R"({"tuner": {"method": "identify", "identify": {"M": [30, 60, 90]}}, "data": {"t": [0, 0.001, 0.002, 0.003, 0.004, 0.005, 0.006, 0.007, 0.008, 0.009], "u": [1, 1, 1, 1, 1, 0, 0, 0, 0, 0], "x_p": [0, 0, 0, 0, 0, 0, 0, 0, 0, 0]}})", invalid},
      {R"({"tuner": {"method": "identify", "identify": {"mass": [30, 90]}}, "data": {"t": [0, 0.001, 0.002, 0.003, 0.004, 0.005, 0.006, 0.007, 0.008, 0.009], "u": [1, 1, 1, 1, 1, 0, 0, 0, 0, 0], "x_p": [0, 0, 0, 0, 0, 0, 0, 0, 0, 0]}})", invalid},
      {R"({"tuner": {"method": "identify", "identify": {"u_max": [5, 10]}}, "data": {"t": [0, 0.001, 0.002, 0.003, 0.004, 0.005, 0.006, 0.007, 0.008, 0.009], "u": [1, 1, 1, 1, 1, 0, 0, 0, 0, 0], "x_p": [0, 0, 0, 0, 0, 0, 0, 0, 0, 0]}})", invalid},
      {R"({"tuner": {"method": "identify", "identify": {}}, "data": {"t": [0, 0.001, 0.002, 0.003, 0.004, 0.005, 0.006, 0.007, 0.008, 0.009], "u": [1, 1, 1, 1, 1, 0, 0, 0, 0, 0], "x_p": [0, 0, 0, 0, 0, 0, 0, 0, 0, 0]}})", invalid},
      {R"({"tuner": {"method": "identify", "identify": {"M": [30, 90], "beta": [1e8, 2e9]}}, "data": {"t": [0, 0.001], "u": [0, 0], "x_p": [0, 0]}})", invalid},
      {R"({"tuner": {"method": "identify", "identify": {"M": [30, 90], "beta": [1e8, 2e9]}}, "data": {"t": [0, 0.001, 0.002, 0.003, 0.004, 0.005, 0.006, 0.007, 0.008, 0.009], "u": [1, 1, 1, 1, 1, 0, 0, 0, 0, 0], "y": [0, 0, 0, 0, 0, 0, 0, 0, 0, 0]}})", invalid},
      {R"({"tuner": {"method": "identify", "identify": {"M": [30, 90], "beta": [1e8, 2e9]}}, "data": {"t": [-0.001, 0.001, 0.002, 0.003, 0.004, 0.005, 0.006, 0.007, 0.008, 0.009], "u": [1, 1, 1, 1, 1, 0, 0, 0, 0, 0], "x_p": [0, 0, 0, 0, 0, 0, 0, 0, 0, 0]}})", invalid},
      {R"({"tuner": {"particles": 0}})", invalid},
      {R"({"tuner": {"particles": 1001}})", invalid},
      {R"({"tuner": {"iterations": 0}})", invalid},
      {R"({"tuner": {"iterations": 2.5}})", invalid},
      {R"({"tuner": {"tune": ["kp", "kp"]}})", invalid},
      {R"({"tuner": {"tune": []}})", invalid},
      {R"({"tuner": {"tune": ["kx"]}})", invalid},
      {R"({"tuner": {"bounds": {"kp": [1]}}})", invalid},
      {R"({"tuner": {"bounds": {"kp": [1, "a"]}}})", invalid},
      {R"({"tuner": {"bounds": {"kx": [1, 2]}}})", invalid},
      {R"({"tuner": {"velocity_clamp": 1.5}})", invalid},
      {R"({"tuner": {"velocity_clamp": 0}})", invalid},
      {R"({"tuner": {"c1": -1}})", invalid},
      {R"({"tuner": {"seed": -1}})", invalid},
      {R"({"tuner": {"stop": {"max_seconds": -1}}})", invalid},
      {R"({"tuner": {"stop": {"patience": 1}}})", invalid},
      {R"({"tuner": {"ziegler_nichols": {"step_amplitude": 0}}})", invalid},
      {R"({"tuner": {"ziegler_nichols": {"max_watch": 0}}})", invalid},
      {R"({"tuner": {"ziegler_nichols": {"max_watch": "long"}}})", invalid},
      {R"({"tuner": {"initial": [{"kq": 1}]}})", invalid},
      {R"({"tuner": {"log_scale": ["speed"]}})", invalid},
      {R"({"tuner": {"constraints": {"overshoot": {"max": 3}, "saturation_fraction": {"min": 0,
                     "max": 0.5}}, "recheck_tolerance": 0}})",
       valid},
      {R"({"objective": {"metric": "saturation_fraction"}})", valid},
      {R"({"tuner": {"constraints": {"overshot": {"max": 3}}}})", invalid},
      {R"({"tuner": {"constraints": {"overshoot": {}}}})", invalid},
      {R"({"tuner": {"constraints": {"overshoot": {"below": 3}}}})", invalid},
      {R"({"tuner": {"constraints": {"overshoot": 3}}})", invalid},
      {R"({"tuner": {"recheck_tolerance": -1}})", invalid},
      {R"({"tuner": {"polish": {"method": "nelder_mead", "evaluations": 300}}})", valid},
      {R"({"tuner": {"polish": {}}})", valid},
      {R"({"tuner": {"polish": {"method": "simplex"}}})", invalid},
      {R"({"tuner": {"polish": {"evaluations": 0}}})", invalid},
      {R"({"tuner": {"polish": {"evaluations": 2.5}}})", invalid},
      {R"({"tuner": {"polish": {"steps": 3}}})", invalid},
      {R"({"tuner": {"polish": 300}})", invalid},

      // robust tuning: scenarios, uncertainty, objective.aggregate/alpha
      {R"({"scenarios": [{"M": 40}, {"M": 80, "beta": 5e8}, {}]})", valid},
      {R"({"scenarios": [{"M": 40, "nominal": {"a": 80, "b": 5e4, "c": 2000}}]})", valid},
      {R"({"scenarios": [{"nominal": null, "B": 0}]})", valid},
      {R"({"uncertainty": {"M": [40, 80], "beta": [5e8, 9e8], "samples": 8}})", valid},
      {R"({"uncertainty": {"Pr": [0, 1e5], "samples": 1}, "scenarios": [{"M": 60}]})", valid},
      {R"({"objective": {"aggregate": "worst"}})", valid},
      {R"({"objective": {"metric": "iae", "aggregate": "cvar", "alpha": 0.25},
           "scenarios": [{"M": 40}, {"M": 60}]})",
       valid},
      {R"({"scenarios": [{"Mass": 40}]})", invalid},
      {R"({"scenarios": [{"M": -40}]})", invalid},
      {R"({"scenarios": [{"M": "heavy"}]})", invalid},
      {R"({"scenarios": {"M": 40}})", invalid},
      {R"({"scenarios": [40]})", invalid},
      {R"({"scenarios": [{"M": 40, "nominal": {"a": 1}}]})", invalid},
      {R"({"scenarios": [{"nominal": {"a": 1, "b": 2, "c": 0}}]})", invalid},
      {R"({"uncertainty": {"M": [40, 80]}})", invalid},
      {R"({"uncertainty": {"M": [40, 80], "samples": 0}})", invalid},
      {R"({"uncertainty": {"M": [40, 80], "samples": 65}})", invalid},
      {R"({"uncertainty": {"M": [40, 80], "samples": 2.5}})", invalid},
      {R"({"uncertainty": {"M": [40], "samples": 4}})", invalid},
      {R"({"uncertainty": {"M": [40, 60, 80], "samples": 4}})", invalid},
      {R"({"uncertainty": {"M": [-1, 80], "samples": 4}})", invalid},
      {R"({"uncertainty": {"mass": [40, 80], "samples": 4}})", invalid},
      {R"({"uncertainty": {"samples": 4}})", invalid},
      {R"({"uncertainty": [40, 80]})", invalid},
      {R"({"objective": {"aggregate": "median"}})", invalid},
      {R"({"objective": {"aggregate": "cvar"}})", invalid},
      {R"({"objective": {"aggregate": "cvar", "alpha": 0}})", invalid},
      {R"({"objective": {"aggregate": "cvar", "alpha": 1.5}})", invalid},
      {R"({"objective": {"alpha": 0.5}})", invalid},
      {R"({"objective": {"aggregate": "mean", "alpha": 0.5}})", invalid},

      // --- invalid, beyond a schema: listed in the schema's descriptions -----------------------
      {R"({"uncertainty": {"M": [80, 40], "samples": 4}})", parser_only, "lo < hi"},
      {R"({"scenarios": [{"Ps": 1e5, "Pr": 2e5}]})", parser_only, "Pr below Ps"},
      {R"({"scenarios": [{"x_s": 0.005}]})", parser_only, "the reference amplitude within x_s"},
      {R"({"scenarios": [{"M": 40}], "tuner": {"method": "ziegler_nichols"}})", parser_only,
       "Needs tuner.method pso"},
      {R"({"uncertainty": {"M": [40, 80], "samples": 64}, "scenarios": [{}]})", parser_only,
       "listed scenarios plus samples at most 64"},
      {R"({"uncertainty": {"M": [40, 80], "samples": 64},
           "tuner": {"particles": 200, "iterations": 100}})",
       parser_only, "scenarios count in the plant-steps budget"},
      {R"({"plant": {"Pr": 2e7}})", parser_only, "Pr must be below Ps"},
      {R"({"tuner": {"bounds": {"kp": [100, 10]}}})", parser_only, "lower < upper"},
      {R"({"tuner": {"bounds": {"kp": [10, 10]}}})", parser_only, "inverted or empty bounds"},
      {R"({"simulation": {"control_period": 1.5e-5}})", parser_only,
       "control_period must be an integer multiple of step"},
      {R"({"simulation": {"duration": 0.5005, "control_period": 1e-3}})", parser_only,
       "duration of control_period"},
      {R"({"tuner": {"w_min": 0.95}})", parser_only, "w_min <= w_max"},
      {R"({"tuner": {"tune": ["kp"], "bounds": {"ki": [0, 1]}}})", parser_only,
       "bounds and log_scale name tuned parameters only"},
      {R"({"tuner": {"log_scale": ["ki"]}})", parser_only,
       "a log-scaled parameter needs lower > 0"},
      {R"({"controller": {"gains": {"kd": 0}}})", parser_only, "for smc_pid, kd > 0"},
      {R"({"objective": {"weights": {"rmse": 0}}})", parser_only, "at least one weight > 0"},
      {R"({"reference": {"type": "sine"}, "objective": {"metric": "overshoot"}})", parser_only,
       "need a step reference"},
      {R"({"reference": {"amplitude": 0.5}})", parser_only, "within the half stroke x_s"},
      {R"({"tuner": {"initial": [{"kp": 5000, "ki": 0, "kd": 1}]}})", parser_only,
       "within its bounds"},
      {R"({"tuner": {"initial": [{"kp": 5}]}})", parser_only, "gives every tuned parameter"},
      {R"({"tuner": {"iterations": 10, "stop": {"stall_iterations": 11}}})", parser_only,
       "stall_iterations <= iterations"},
      {R"({"tuner": {"particles": 1000, "iterations": 10000}})", parser_only,
       "at most 5e10 plant steps"},
      {R"({"tuner": {"polish": {"evaluations": 2}}})", parser_only,
       "polish.evaluations at least the number of tuned parameters"},
      {R"({"tuner": {"method": "ziegler_nichols", "polish": {}}})", parser_only,
       "no polish with method ziegler_nichols"},
      {R"({"tuner": {"method": "identify", "identify": {"M": [30, 90], "beta": [1e8, 2e9]}}, "data": {"t": [0, 0.001, 0.002, 0.003, 0.005, 0.004, 0.006, 0.007, 0.008, 0.009], "u": [1, 1, 1, 1, 1, 0, 0, 0, 0, 0], "x_p": [0, 0, 0, 0, 0, 0, 0, 0, 0, 0]}})", parser_only,
       "times increasing and on the control grid"},
      {R"({"tuner": {"method": "identify", "identify": {"M": [30, 90], "beta": [1e8, 2e9]}}, "data": {"t": [0, 0.001, 0.002, 0.003, 0.0045, 0.005, 0.006, 0.007, 0.008, 0.009], "u": [1, 1, 1, 1, 1, 0, 0, 0, 0, 0], "x_p": [0, 0, 0, 0, 0, 0, 0, 0, 0, 0]}})", parser_only,
       "on the control grid"},
      {R"({"tuner": {"method": "identify", "identify": {"M": [30, 90], "beta": [1e8, 2e9]}}, "data": {"t": [0, 0.001, 0.002, 0.003, 0.004, 0.005, 0.006, 0.007, 0.008, 0.009], "u": [1, 1, 1, 1, 1, 0, 0, 0, 0, 0], "x_p": [0, 0, 0, 0, 0, 0, 0, 0, 0]}})", parser_only,
       "every array as long as t"},
      {R"({"tuner": {"method": "identify", "identify": {"M": [30, 90], "beta": [1e8, 2e9]}}, "data": {"t": [0, 0.001, 0.002, 0.003, 0.004, 0.005, 0.006, 0.007, 0.008, 0.009], "x_r": [0, 0, 0, 0, 0, 0, 0, 0, 0, 0], "u": [1, 1, 1, 1, 1, 0, 0, 0, 0, 0], "x_p": [0, 0, 0, 0, 0, 0, 0, 0, 0, 0]}})", parser_only,
       "Either u or x_r, not both"},
      {R"({"tuner": {"method": "identify", "identify": {"M": [30, 90], "beta": [1e8, 2e9]}}, "data": {"t": [0, 0.001, 0.002, 0.003, 0.004, 0.005, 0.006, 0.007, 0.008, 0.009], "x_p": [0, 0, 0, 0, 0, 0, 0, 0, 0, 0]}})", parser_only,
       "one of u and x_r"},
      {R"({"tuner": {"method": "identify"}, "data": {"t": [0, 0.001, 0.002, 0.003, 0.004, 0.005, 0.006, 0.007, 0.008, 0.009], "u": [1, 1, 1, 1, 1, 0, 0, 0, 0, 0], "x_p": [0, 0, 0, 0, 0, 0, 0, 0, 0, 0]}})", parser_only,
       "Method identify only (and required by it)"},
      {R"({"tuner": {"method": "identify", "identify": {"M": [30, 90], "beta": [1e8, 2e9]}}})", parser_only,
       "Method identify only (and required by it): the measured response"},
      {R"({"data": {"t": [0, 0.001, 0.002, 0.003, 0.004, 0.005, 0.006, 0.007, 0.008, 0.009], "u": [1, 1, 1, 1, 1, 0, 0, 0, 0, 0], "x_p": [0, 0, 0, 0, 0, 0, 0, 0, 0, 0]}})", parser_only,
       "Method identify only (and required by it): the measured response"},
      {R"({"tuner": {"method": "identify", "identify": {"Pr": [0, 2e7]}}, "data": {"t": [0, 0.001, 0.002, 0.003, 0.004, 0.005, 0.006, 0.007, 0.008, 0.009], "u": [1, 1, 1, 1, 1, 0, 0, 0, 0, 0], "x_p": [0, 0, 0, 0, 0, 0, 0, 0, 0, 0]}})", parser_only,
       "the rest of plant a physical rig at either end"},
      {R"({"tuner": {"method": "identify", "identify": {"M": [30, 90], "beta": [1e8, 2e9]}}, "data": {"t": [0, 0.001, 0.002, 0.003, 0.004, 0.005, 0.006, 0.007, 0.008, 0.009], "x_r": [0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.2], "x_p": [0, 0, 0, 0, 0, 0, 0, 0, 0, 0]}})", parser_only,
       "within the half stroke"},
  };
}

std::string read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(OpenApiSchema, JobSpecSchemaAgreesWithTheParser) {
  const std::vector<Case> all = cases();
  std::size_t valid = 0, invalid = 0, parser_only = 0;
  for (const Case& c : all) {
    (c.expect == Expect::valid ? valid : c.expect == Expect::invalid ? invalid : parser_only)++;
  }
  EXPECT_GE(valid, 20U);
  EXPECT_GE(invalid + parser_only, 40U);

  // Each through the parser.
  json documents = json::array();
  for (const Case& c : all) {
    SCOPED_TRACE(c.text);
    bool parsed = false;
    std::string why;
    try {
      (void)ehatune::wire::parse_job_spec_text(c.text);
      parsed = true;
    } catch (const ehatune::wire::SpecError& e) {
      why = e.code() + " at " + e.path() + ": " + e.what();
    }
    EXPECT_EQ(parsed, c.expect == Expect::valid) << why;
    documents.push_back(json::parse(c.text));
  }

  // Each through the schema, in one python3 run.
  const fs::path dir =
      fs::path(::testing::TempDir()) / ("ehatune_openapi_schema_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::ofstream(dir / "cases.json") << documents.dump();
  const std::string command = std::string("python3 '") + EHATUNE_SCHEMA_CHECK + "' '" +
                              EHATUNE_OPENAPI_JSON + "' '" + (dir / "cases.json").string() + "' '" +
                              (dir / "results.json").string() + "' 2>'" +
                              (dir / "stderr.txt").string() + "'";
  const int status = std::system(command.c_str());
  ASSERT_EQ(status, 0) << read_file(dir / "stderr.txt");
  const json results = json::parse(read_file(dir / "results.json"));
  ASSERT_EQ(results.size(), all.size() + 1);
  std::string descriptions;
  for (const json& d : results.back().at("descriptions"))
    descriptions += d.get<std::string>() + "\n";

  for (std::size_t i = 0; i < all.size(); ++i) {
    const Case& c = all[i];
    SCOPED_TRACE(c.text);
    const bool schema_valid = results[i].at("valid").get<bool>();
    switch (c.expect) {
      case Expect::valid:
        EXPECT_TRUE(schema_valid) << "the schema rejects a spec the parser accepts: "
                                  << results[i].at("error").get<std::string>();
        break;
      case Expect::invalid:
        EXPECT_FALSE(schema_valid) << "the schema accepts a spec the parser rejects";
        break;
      case Expect::parser_only:
        // If the schema learns to reject it, move the case to `invalid`.
        EXPECT_TRUE(schema_valid) << results[i].at("error").get<std::string>();
        EXPECT_NE(descriptions.find(c.described), std::string::npos)
            << "the schema's descriptions do not say \"" << c.described << "\"";
        break;
    }
  }
  fs::remove_all(dir);
}

}  // namespace
