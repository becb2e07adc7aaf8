#include "ehatune/wire/identify_json.hpp"

#include <cmath>
#include <stdexcept>

#include "ehatune/wire/job_spec_json.hpp"
#include "ehatune/wire/result_json.hpp"
#include "json_reader.hpp"

namespace ehatune::wire {

using detail::as_number;
using detail::fail;
using detail::format_number;
using detail::ObjectReader;
using detail::type_name;
using nlohmann::json;

namespace {

std::string known_names() {
  std::string names;
  for (const IdentifiableParameter& p : identifiable_parameters())
    names += (names.empty() ? "" : ", ") + std::string(p.name);
  return names;
}

/// An array of finite numbers at `path`.
std::vector<double> number_array(const json& j, const std::string& path) {
  if (!j.is_array()) fail("wrong_type", path, "expected an array of numbers, got " + type_name(j));
  if (j.size() > kMaxDataSamples) {
    fail(
        "over_limit", path,
        "at most " + std::to_string(kMaxDataSamples) + " samples, got " + std::to_string(j.size()));
  }
  std::vector<double> out;
  out.reserve(j.size());
  for (std::size_t i = 0; i < j.size(); ++i)
    out.push_back(as_number(j[i], path + "/" + std::to_string(i)));
  return out;
}

}  // namespace

std::vector<IdentifiedDimension> read_identify(const json& j, const std::string& path) {
  ObjectReader r(j, path);
  if (j.empty())
    fail("invalid_value", path, "needs at least one rig parameter (known: " + known_names() + ")");
  std::vector<IdentifiedDimension> dims;
  // Canonical order: identifiable_parameters(), whatever the key order.
  for (const IdentifiableParameter& p : identifiable_parameters()) {
    const std::string name(p.name);
    const json* pair = r.get(name);
    if (!pair) continue;
    const std::string at = r.child(name);
    if (!pair->is_array())
      fail("wrong_type", at, "expected [lower, upper], got " + type_name(*pair));
    if (pair->size() != 2) {
      fail("invalid_value", at,
           "expected [lower, upper], got " + std::to_string(pair->size()) + " values");
    }
    IdentifiedDimension d;
    d.name = name;
    d.lower = as_number((*pair)[0], at + "/0");
    d.upper = as_number((*pair)[1], at + "/1");
    if (!(d.lower < d.upper)) {
      fail("invalid_value", at + "/1",
           "upper bound must exceed the lower bound " + format_number(d.lower) + ", got " +
               format_number(d.upper));
    }
    d.log_scale = spans_decades(d.lower, d.upper);
    dims.push_back(d);
  }
  for (const auto& [key, value] : j.items()) {
    if (identifiable_parameter(key)) continue;
    if (key == "u_max") {
      fail("invalid_value", r.child(key),
           "u_max is the controller's rail, not fitted (known: " + known_names() + ")");
    }
    fail("invalid_value", r.child(key),
         "unknown rig parameter \"" + key + "\" (known: " + known_names() + ")");
  }
  r.finish();
  return dims;
}

MeasuredData read_data(const json& j, const std::string& path) {
  ObjectReader r(j, path);
  MeasuredData d;
  const json* t = r.get("t");
  const json* u = r.get("u");
  const json* xr = r.get("x_r");
  const json* xp = r.get("x_p");
  r.finish();
  if (!t) fail("missing_key", r.child("t"), "the sample times [s] are required");
  if (!xp) fail("missing_key", r.child("x_p"), "the measured positions [m] are required");
  if (u && xr) {
    fail("invalid_value", r.child("x_r"),
         "give either \"u\" (the command, open loop) or \"x_r\" (the reference, closed loop), not "
         "both");
  }
  if (!u && !xr) {
    fail("missing_key", r.child("u"),
         "give \"u\" (the command [V], open loop) or \"x_r\" (the reference [m], closed loop)");
  }
  d.mode = u ? IdentificationMode::open_loop : IdentificationMode::closed_loop;
  const std::string input_key = u ? "u" : "x_r";
  d.t = number_array(*t, r.child("t"));
  d.input = number_array(u ? *u : *xr, r.child(input_key));
  d.x_p = number_array(*xp, r.child("x_p"));
  if (d.t.size() < kMinDataSamples) {
    fail("invalid_value", r.child("t"),
         "at least " + std::to_string(kMinDataSamples) + " samples, got " +
             std::to_string(d.t.size()));
  }
  const auto same_length = [&](const std::vector<double>& v, const std::string& key) {
    if (v.size() != d.t.size()) {
      fail("invalid_value", r.child(key),
           "length " + std::to_string(v.size()) + ", expected " + std::to_string(d.t.size()) +
               " (as " + r.child("t") + ")");
    }
  };
  same_length(d.input, input_key);
  same_length(d.x_p, "x_p");
  return d;
}

void check_identification(const JobSpec& s, const JobLimits& limits) {
  const bool identify = s.tuner.method == TuningMethod::identify;
  if (!identify) {
    if (!s.tuner.identify.empty())
      fail("invalid_value", "/tuner/identify", "only with \"method\": \"identify\"");
    if (s.data) fail("invalid_value", "/data", "only with \"tuner\": {\"method\": \"identify\"}");
    return;
  }
  if (s.tuner.identify.empty())
    fail("missing_key", "/tuner/identify",
         "method identify needs the fitted parameters: {PARAM: [lower, upper], ...} (known: " +
             known_names() + ")");
  if (!s.data) fail("missing_key", "/data", "method identify needs the measured response");
  if (!s.objective.constraints.empty())
    fail("invalid_value", "/tuner/constraints", "not with method identify (the cost is the fit)");

  // The box's ends, each with the rest of the plant, must be a physical rig.
  for (const IdentifiedDimension& d : s.tuner.identify) {
    const auto p = identifiable_parameter(d.name);
    const std::string at = "/tuner/identify/" + d.name;
    if (!p) fail("invalid_value", at, "unknown rig parameter \"" + d.name + "\"");
    for (int end = 0; end < 2; ++end) {
      RigParams rig = s.plant.rig;
      rig.*(p->member) = end == 0 ? d.lower : d.upper;
      try {
        validate(rig);
      } catch (const std::invalid_argument& e) {
        fail("out_of_range", at + "/" + std::to_string(end),
             std::string("not a physical rig with the rest of plant: ") + e.what());
      }
    }
  }

  // Samples: on the control grid, increasing.
  const MeasuredData& data = *s.data;
  const double tc = s.simulation.control_period;
  const std::string input_key =
      data.mode == IdentificationMode::open_loop ? "/data/u" : "/data/x_r";
  if (data.t.size() < kMinDataSamples || data.t.size() > kMaxDataSamples) {
    fail("invalid_value", "/data/t",
         "expected " + std::to_string(kMinDataSamples) + " to " + std::to_string(kMaxDataSamples) +
             " samples, got " + std::to_string(data.t.size()));
  }
  if (data.input.size() != data.t.size() || data.x_p.size() != data.t.size()) {
    fail("invalid_value", data.input.size() != data.t.size() ? input_key : "/data/x_p",
         "length " +
             std::to_string(data.input.size() != data.t.size() ? data.input.size()
                                                               : data.x_p.size()) +
             ", expected " + std::to_string(data.t.size()) + " (as /data/t)");
  }
  double previous = 0.0;
  for (std::size_t i = 0; i < data.t.size(); ++i) {
    const std::string at = "/data/t/" + std::to_string(i);
    const double t = data.t[i];
    if (!std::isfinite(t)) fail("invalid_value", at, "expected a finite number");
    if (!std::isfinite(data.input[i]))
      fail("invalid_value", input_key + "/" + std::to_string(i), "expected a finite number");
    if (!std::isfinite(data.x_p[i]))
      fail("invalid_value", "/data/x_p/" + std::to_string(i), "expected a finite number");
    if (t < 0.0) fail("out_of_range", at, "expected a time >= 0, got " + format_number(t));
    const double ratio = t / tc;
    const double n = std::round(ratio);
    if (!(std::abs(ratio - n) <= 1e-9 * std::max(1.0, n))) {
      fail("invalid_value", at,
           "not on the control grid: t / control_period = " + format_number(ratio) +
               ", expected an integer (control_period " + format_number(tc) + " s)");
    }
    if (i > 0 && !(n > previous)) {
      fail("invalid_value", at,
           "not increasing: " + format_number(t) + " after " + format_number(data.t[i - 1]) +
               " at /data/t/" + std::to_string(i - 1) + " (at least one control period later)");
    }
    previous = n;
    if (data.mode == IdentificationMode::closed_loop &&
        !(std::abs(data.input[i]) < s.plant.rig.x_s)) {
      fail("out_of_range", input_key + "/" + std::to_string(i),
           "must stay within the half stroke x_s = " + format_number(s.plant.rig.x_s) + " m, got " +
               format_number(data.input[i]));
    }
  }
  if (plant_steps_per_simulation(s) > static_cast<double>(limits.max_steps_per_simulation)) {
    fail("over_limit", "/data/t",
         "t_last / step = " + format_number(plant_steps_per_simulation(s)) +
             " RK4 steps per replay exceeds the limit of " +
             std::to_string(limits.max_steps_per_simulation));
  }
  if (plant_steps_per_job(s) > limits.max_plant_steps_per_job) {
    fail("over_limit", "/tuner/iterations",
         "particles x iterations x t_last / step = " + format_number(plant_steps_per_job(s)) +
             " plant steps exceeds the job limit of " +
             format_number(limits.max_plant_steps_per_job));
  }
}

json identify_to_json(const std::vector<IdentifiedDimension>& dims) {
  json out = json::object();
  for (const IdentifiedDimension& d : dims) out[d.name] = {d.lower, d.upper};
  return out;
}

json data_to_json(const MeasuredData& data) {
  return json{{"t", data.t},
              {data.mode == IdentificationMode::open_loop ? "u" : "x_r", data.input},
              {"x_p", data.x_p}};
}

json plant_to_json(const JobSpec& spec, const RigParams& rig) {
  JobSpec fitted;
  fitted.plant = spec.plant;
  fitted.plant.rig = rig;
  return to_json(fitted).at("plant");
}

json identification_to_json(const IdentificationOutcome& o, std::size_t trace_points) {
  json parameters = json::object();
  for (std::size_t i = 0; i < o.dimensions.size() && i < o.values.size(); ++i)
    parameters[o.dimensions[i].name] = o.values[i];
  json t = json::array();
  json measured = json::array();
  json simulated = json::array();
  json residual = json::array();
  const std::size_t reached = o.replay.simulated.size();
  if (trace_points > 0) {
    const std::size_t stride = trace_stride(reached, trace_points);
    for (std::size_t i = 0; i < reached; i += stride) {
      t.push_back(o.t[i]);
      measured.push_back(o.measured[i]);
      simulated.push_back(o.replay.simulated[i]);
      residual.push_back(o.replay.simulated[i] - o.measured[i]);
    }
  }
  return json{{"mode", to_string(o.mode)},
              {"samples", o.samples},
              {"parameters", parameters},
              {"fit_rmse", o.fit_rmse},
              {"residual",
               {{"t", t},
                {"x_p_measured", measured},
                {"x_p_simulated", simulated},
                {"residual", residual}}}};
}

json iteration_to_json(const JobSpec& spec, const IterationReport& report) {
  if (spec.tuner.method != TuningMethod::identify) {
    return to_json(report, ParameterMapping(spec.tuner.dimensions));
  }
  // The common keys from the PSO writer, its gbest (the controller's names) left empty.
  IterationReport common = report;
  common.gbest_position.clear();
  json entry = to_json(common, ParameterMapping(spec.tuner.dimensions));
  json gbest = json::object();
  const auto& dims = spec.tuner.identify;
  for (std::size_t i = 0; i < dims.size() && i < report.gbest_position.size(); ++i) {
    const double x = report.gbest_position[i];
    gbest[dims[i].name] = dims[i].log_scale ? std::pow(10.0, x) : x;
  }
  entry["gbest"] = gbest;
  return entry;
}

json iteration_gains_to_json(const JobSpec& spec, std::span<const double> position) {
  if (spec.tuner.method == TuningMethod::identify) return gains_to_json(controller_params(spec));
  return gains_to_json(
      ParameterMapping(spec.tuner.dimensions).apply(controller_params(spec), position));
}

}  // namespace ehatune::wire
