#include "ehatune/wire/job_spec_json.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "ehatune/wire/identify_json.hpp"
#include "ehatune/wire/polish_json.hpp"
#include "json_reader.hpp"
#include "scenarios_json.hpp"

namespace ehatune::wire {

using detail::as_number;
using detail::fail;
using detail::format_number;
using detail::ObjectReader;
using detail::type_name;
using nlohmann::json;

namespace {

enum class Range { positive, non_negative, any };

struct RigField {
  const char* name;
  double RigParams::*member;
  Range range;
};

constexpr std::array kRigFields{
    RigField{"Ps", &RigParams::Ps, Range::positive},
    RigField{"Pr", &RigParams::Pr, Range::non_negative},
    RigField{"beta", &RigParams::beta, Range::positive},
    RigField{"A", &RigParams::A, Range::positive},
    RigField{"x_s", &RigParams::x_s, Range::positive},
    RigField{"V_line", &RigParams::V_line, Range::positive},
    RigField{"M", &RigParams::M, Range::positive},
    RigField{"B", &RigParams::B, Range::non_negative},
    RigField{"K_s", &RigParams::K_s, Range::non_negative},
    RigField{"w_n", &RigParams::w_n, Range::positive},
    RigField{"zeta", &RigParams::zeta, Range::positive},
    RigField{"K_v", &RigParams::K_v, Range::positive},
    RigField{"u_max", &RigParams::u_max, Range::positive},
    RigField{"C_i", &RigParams::C_i, Range::non_negative},
    RigField{"C_e", &RigParams::C_e, Range::non_negative},
    RigField{"delta", &RigParams::delta, Range::positive},
    RigField{"F_c", &RigParams::F_c, Range::non_negative},
    RigField{"F_s", &RigParams::F_s, Range::non_negative},
    RigField{"v_s", &RigParams::v_s, Range::positive},
    RigField{"v_t", &RigParams::v_t, Range::positive},
};

void check_range(double v, Range range, const std::string& path) {
  if (range == Range::positive && !(v > 0.0)) {
    fail("out_of_range", path, "expected a number > 0, got " + format_number(v));
  }
  if (range == Range::non_negative && !(v >= 0.0)) {
    fail("out_of_range", path, "expected a number >= 0, got " + format_number(v));
  }
}

double ranged(ObjectReader& r, const std::string& key, double fallback, Range range) {
  const double v = r.number(key, fallback);
  check_range(v, range, r.child(key));
  return v;
}

// ---------------------------------------------------------------------------------------------
// plant

PlantSpec read_plant(ObjectReader& r) {
  PlantSpec plant;
  for (const RigField& f : kRigFields) {
    plant.rig.*f.member = ranged(r, f.name, plant.rig.*f.member, f.range);
  }
  if (!(plant.rig.Pr < plant.rig.Ps)) {
    fail("invalid_value", r.child("Pr"),
         "return pressure must be below the supply pressure Ps = " + format_number(plant.rig.Ps));
  }
  if (const json* n = r.get("nominal"); n && !n->is_null()) {
    ObjectReader nr(*n, r.child("nominal"));
    const NominalModel derived = derive_nominal(plant.rig);
    NominalModel m;
    m.a = nr.number("a", derived.a);
    m.b = nr.number("b", derived.b);
    m.c = nr.number("c", derived.c);
    if (m.c == 0.0) fail("invalid_value", nr.child("c"), "must be non-zero (u_eq divides by c)");
    nr.finish();
    plant.nominal = m;
  }
  r.finish();
  return plant;
}

// ---------------------------------------------------------------------------------------------
// controller

ControllerType controller_type(const std::string& name, const std::string& path) {
  if (name == "pid") return ControllerType::pid;
  if (name == "smc_pid") return ControllerType::smc_pid;
  fail("invalid_value", path, "unknown controller type \"" + name + "\" (known: pid, smc_pid)");
}

PidGains read_gains(ObjectReader& r, const PidGains& fallback) {
  const bool standard = r.has("ti") || r.has("td");
  const bool parallel = r.has("ki") || r.has("kd");
  if (standard && parallel) {
    fail("invalid_value", r.child(r.has("ti") ? "ti" : "td"),
         "gains are either parallel (kp, ki, kd) or standard (kp, ti, td), not both");
  }
  PidGains g;
  if (standard) {
    StandardGains s;
    s.kp = r.number("kp", fallback.kp);
    const json* ti = r.get("ti");
    s.ti = std::numeric_limits<double>::infinity();
    if (ti && !ti->is_null()) {
      s.ti = as_number(*ti, r.child("ti"));
      check_range(s.ti, Range::positive, r.child("ti"));
    }
    s.td = ranged(r, "td", 0.0, Range::non_negative);
    g = to_parallel(s);
  } else {
    g.kp = r.number("kp", fallback.kp);
    g.ki = r.number("ki", fallback.ki);
    g.kd = r.number("kd", fallback.kd);
  }
  r.finish();
  return g;
}

ControllerSpec read_controller(ObjectReader& r) {
  ControllerSpec c;
  c.type = controller_type(r.string("type", std::string(to_string(c.type))), r.child("type"));
  c.smc.lambda = r.number("lambda", c.smc.lambda);
  c.smc.k_s = ranged(r, "k_s", c.smc.k_s, Range::non_negative);
  c.smc.phi = ranged(r, "phi", c.smc.phi, Range::positive);
  if (const json* g = r.get("gains")) {
    ObjectReader gr(*g, r.child("gains"));
    c.gains = read_gains(gr, c.gains);
  }
  r.finish();
  return c;
}

// ---------------------------------------------------------------------------------------------
// reference, simulation, objective

Reference read_reference(ObjectReader& r) {
  const std::string type = r.string("type", "step");
  if (type == "step") {
    StepReference s;
    s.amplitude = r.number("amplitude", s.amplitude);
    s.t0 = ranged(r, "t0", s.t0, Range::non_negative);
    r.finish();
    if (s.amplitude == 0.0)
      fail("invalid_value", r.child("amplitude"), "a step needs a non-zero amplitude");
    return s;
  }
  if (type == "sine") {
    SineReference s;
    s.amplitude = r.number("amplitude", s.amplitude);
    s.frequency = ranged(r, "frequency", s.frequency, Range::positive);
    r.finish();
    return s;
  }
  fail("invalid_value", r.child("type"),
       "unknown reference type \"" + type + "\" (known: step, sine)");
}

Objective read_objective(ObjectReader& r) {
  Objective o;
  const bool has_metric = r.has("metric");
  const bool has_weights = r.has("weights");
  if (has_metric && has_weights) {
    fail("invalid_value", r.child("weights"), "give either \"metric\" or \"weights\", not both");
  }
  const auto metric_named = [](const std::string& name, const std::string& path) {
    const auto m = metric_from_string(name);
    if (!m) {
      std::string known;
      for (Metric k : all_metrics())
        known += (known.empty() ? "" : ", ") + std::string(to_string(k));
      fail("invalid_value", path, "unknown metric \"" + name + "\" (known: " + known + ")");
    }
    return *m;
  };
  if (has_metric) {
    o.weights = {{metric_named(r.string("metric", "rmse"), r.child("metric")), 1.0}};
  } else if (const json* w = r.get("weights")) {
    ObjectReader wr(*w, r.child("weights"));
    o.weights.clear();
    for (const auto& [name, value] : w->items()) {
      const std::string at = wr.child(name);
      const Metric m = metric_named(name, at);
      const double weight = wr.number(name, 0.0);
      check_range(weight, Range::non_negative, at);
      o.weights.emplace_back(m, weight);
    }
    wr.finish();
    const bool any = std::any_of(o.weights.begin(), o.weights.end(),
                                 [](const auto& p) { return p.second > 0.0; });
    if (!any)
      fail("invalid_value", r.child("weights"), "needs at least one metric with a weight > 0");
    // Canonical order, so equal objectives compare equal whatever the key order.
    std::sort(o.weights.begin(), o.weights.end());
  }
  detail::read_aggregate(r, o);
  r.finish();
  return o;
}

// ---------------------------------------------------------------------------------------------
// tuner

struct DefaultBound {
  TunedParameter parameter;
  double lower;
  double upper;
};
constexpr std::array kDefaultBounds{
    DefaultBound{TunedParameter::kp, 1.0, 3000.0}, DefaultBound{TunedParameter::ki, 0.0, 1e5},
    DefaultBound{TunedParameter::kd, 0.01, 20.0},  DefaultBound{TunedParameter::lambda, 0.0, 100.0},
    DefaultBound{TunedParameter::k_s, 0.0, 100.0}, DefaultBound{TunedParameter::phi, 0.1, 100.0},
};
constexpr std::array kParameterOrder{TunedParameter::kp,  TunedParameter::ki,
                                     TunedParameter::kd,  TunedParameter::lambda,
                                     TunedParameter::k_s, TunedParameter::phi};

TunedParameter parameter_named(const std::string& name, const std::string& path) {
  const auto p = tuned_parameter_from_string(name);
  if (!p) {
    fail("invalid_value", path,
         "unknown tunable parameter \"" + name + "\" (known: kp, ki, kd, lambda, k_s, phi)");
  }
  return *p;
}

const json& array_at(const json* j, const std::string& path) {
  if (!j->is_array()) fail("wrong_type", path, "expected an array, got " + type_name(*j));
  return *j;
}

/// `tuner.constraints`: `{METRIC: {"max": X} | {"min": X} | {"min": X, "max": Y}, ...}`, in
/// metric order (canonical whatever the key order).
std::vector<Constraint> read_constraints(const json& j, const std::string& path) {
  ObjectReader cr(j, path);
  std::vector<Constraint> out;
  for (const auto& [name, value] : j.items()) {
    const std::string at = cr.child(name);
    const auto metric = metric_from_string(name);
    if (!metric) {
      std::string known;
      for (Metric k : all_metrics())
        known += (known.empty() ? "" : ", ") + std::string(to_string(k));
      fail("invalid_value", at, "unknown metric \"" + name + "\" (known: " + known + ")");
    }
    cr.get(name);
    ObjectReader br(value, at);
    const bool has_min = br.has("min");
    const bool has_max = br.has("max");
    const double lo = br.number("min", 0.0);
    const double hi = br.number("max", 0.0);
    br.finish();
    if (!has_min && !has_max) fail("missing_key", at + "/max", "give \"max\" and/or \"min\"");
    if (has_min && has_max && lo > hi) {
      fail("invalid_value", at + "/min",
           "must not exceed max = " + format_number(hi) + ", got " + format_number(lo));
    }
    if (has_min) out.push_back(Constraint{*metric, false, lo});
    if (has_max) out.push_back(Constraint{*metric, true, hi});
  }
  cr.finish();
  std::stable_sort(out.begin(), out.end(),
                   [](const Constraint& a, const Constraint& b) { return a.metric < b.metric; });
  return out;
}

TunerSpec read_tuner(ObjectReader& r, const JobLimits& limits,
                     std::vector<Constraint>& constraints) {
  TunerSpec t;
  const std::string method = r.string("method", "pso");
  if (method == "pso") {
    t.method = TuningMethod::pso;
  } else if (method == "ziegler_nichols") {
    t.method = TuningMethod::ziegler_nichols;
  } else if (method == "identify") {
    t.method = TuningMethod::identify;
  } else {
    fail("invalid_value", r.child("method"),
         "unknown tuning method \"" + method + "\" (known: pso, ziegler_nichols, identify)");
  }
  PsoSettings& p = t.pso;
  p.particles = r.integer("particles", p.particles, 1, limits.max_particles);
  p.iterations = r.integer("iterations", p.iterations, 1, limits.max_iterations);
  p.w_max = r.number("w_max", p.w_max);
  p.w_min = r.number("w_min", p.w_min);
  if (p.w_min > p.w_max) {
    fail("invalid_value", r.child("w_min"),
         "must not exceed w_max = " + format_number(p.w_max) + ", got " + format_number(p.w_min));
  }
  p.c1 = ranged(r, "c1", p.c1, Range::non_negative);
  p.c2 = ranged(r, "c2", p.c2, Range::non_negative);
  p.velocity_clamp = ranged(r, "velocity_clamp", p.velocity_clamp, Range::positive);
  if (p.velocity_clamp > 1.0) {
    fail("out_of_range", r.child("velocity_clamp"),
         "expected a fraction of the range in (0, 1], got " + format_number(p.velocity_clamp));
  }
  p.seed = r.integer("seed", p.seed, 0, std::numeric_limits<std::uint64_t>::max());

  // Which parameters, in canonical order.
  std::vector<TunedParameter> tuned;
  if (const json* list = r.get("tune")) {
    const json& a = array_at(list, r.child("tune"));
    if (a.empty()) fail("invalid_value", r.child("tune"), "needs at least one parameter");
    for (std::size_t i = 0; i < a.size(); ++i) {
      const std::string at = r.child("tune") + "/" + std::to_string(i);
      if (!a[i].is_string())
        fail("wrong_type", at, "expected a parameter name, got " + type_name(a[i]));
      const TunedParameter param = parameter_named(a[i].get<std::string>(), at);
      if (std::find(tuned.begin(), tuned.end(), param) != tuned.end()) {
        fail("invalid_value", at, "parameter \"" + a[i].get<std::string>() + "\" listed twice");
      }
      tuned.push_back(param);
    }
  } else {
    tuned = {TunedParameter::kp, TunedParameter::ki, TunedParameter::kd};
  }
  std::vector<TunedParameter> ordered;
  for (TunedParameter param : kParameterOrder)
    if (std::find(tuned.begin(), tuned.end(), param) != tuned.end()) ordered.push_back(param);

  t.dimensions.clear();
  for (TunedParameter param : ordered) {
    for (const DefaultBound& b : kDefaultBounds)
      if (b.parameter == param)
        t.dimensions.push_back(TunedDimension{param, b.lower, b.upper, false});
  }
  const auto dimension_of = [&](TunedParameter param) -> TunedDimension* {
    for (auto& d : t.dimensions)
      if (d.parameter == param) return &d;
    return nullptr;
  };

  if (const json* bounds = r.get("bounds")) {
    ObjectReader br(*bounds, r.child("bounds"));
    for (const auto& [name, value] : bounds->items()) {
      const std::string at = br.child(name);
      TunedDimension* d = dimension_of(parameter_named(name, at));
      if (!d)
        fail("invalid_value", at,
             "bounds given for \"" + name + "\", which is not tuned (see tuner.tune)");
      const json& pair = array_at(br.get(name), at);
      if (pair.size() != 2) {
        fail("invalid_value", at,
             "expected [lower, upper], got " + std::to_string(pair.size()) + " values");
      }
      d->lower = as_number(pair[0], at + "/0");
      d->upper = as_number(pair[1], at + "/1");
      if (!(d->lower < d->upper)) {
        fail("invalid_value", at + "/1",
             "upper bound must exceed the lower bound " + format_number(d->lower) + ", got " +
                 format_number(d->upper));
      }
    }
    br.finish();
  }
  if (const json* log = r.get("log_scale")) {
    const json& a = array_at(log, r.child("log_scale"));
    for (std::size_t i = 0; i < a.size(); ++i) {
      const std::string at = r.child("log_scale") + "/" + std::to_string(i);
      if (!a[i].is_string())
        fail("wrong_type", at, "expected a parameter name, got " + type_name(a[i]));
      TunedDimension* d = dimension_of(parameter_named(a[i].get<std::string>(), at));
      if (!d) fail("invalid_value", at, "\"" + a[i].get<std::string>() + "\" is not tuned");
      if (!(d->lower > 0.0)) {
        fail("invalid_value", r.child("bounds") + "/" + std::string(to_string(d->parameter)) + "/0",
             "a log-scaled parameter needs a lower bound > 0, got " + format_number(d->lower));
      }
      d->log_scale = true;
    }
  }
  if (const json* initial = r.get("initial")) {
    const json& a = array_at(initial, r.child("initial"));
    const std::size_t max_initial = std::min(p.particles, limits.max_initial_particles);
    if (a.size() > max_initial) {
      fail("over_limit", r.child("initial"),
           "at most " + std::to_string(max_initial) +
               " initial particles (one per particle, within the limit of " +
               std::to_string(limits.max_initial_particles) + "), got " + std::to_string(a.size()));
    }
    for (std::size_t i = 0; i < a.size(); ++i) {
      ObjectReader pr(a[i], r.child("initial") + "/" + std::to_string(i));
      std::vector<double> values;
      for (const TunedDimension& d : t.dimensions) {
        const std::string name(to_string(d.parameter));
        if (!pr.has(name))
          fail("missing_key", pr.child(name), "initial particle needs every tuned parameter");
        const double v = pr.number(name, 0.0);
        if (v < d.lower || v > d.upper) {
          fail("out_of_range", pr.child(name),
               "expected a value within the bounds [" + format_number(d.lower) + ", " +
                   format_number(d.upper) + "], got " + format_number(v));
        }
        values.push_back(v);
      }
      pr.finish();
      t.initial.push_back(std::move(values));
    }
  }
  if (const json* stop = r.get("stop")) {
    ObjectReader sr(*stop, r.child("stop"));
    p.stall_iterations = sr.integer("stall_iterations", p.stall_iterations, 0, p.iterations);
    p.stall_tolerance = ranged(sr, "stall_tolerance", p.stall_tolerance, Range::non_negative);
    p.max_seconds = ranged(sr, "max_seconds", p.max_seconds, Range::non_negative);
    sr.finish();
  }
  if (const json* j = r.get("constraints"))
    constraints = read_constraints(*j, r.child("constraints"));
  t.recheck_tolerance = ranged(r, "recheck_tolerance", t.recheck_tolerance, Range::non_negative);
  if (const json* j = r.get("identify")) t.identify = read_identify(*j, r.child("identify"));
  if (const json* j = r.get("polish")) t.polish = read_polish(*j, r.child("polish"), 1'000'000);
  if (const json* zn = r.get("ziegler_nichols")) {
    ObjectReader zr(*zn, r.child("ziegler_nichols"));
    t.zn_step_amplitude = zr.number("step_amplitude", t.zn_step_amplitude);
    if (t.zn_step_amplitude == 0.0)
      fail("invalid_value", zr.child("step_amplitude"), "must be non-zero");
    t.zn_max_watch = ranged(zr, "max_watch", t.zn_max_watch, Range::positive);
    zr.finish();
  }
  r.finish();
  return t;
}

// ---------------------------------------------------------------------------------------------
// cross-field rules

/// `ratio` is a positive integer to 1e-9 relative.
bool integer_ratio(double ratio) {
  const double rounded = std::round(ratio);
  return rounded >= 1.0 && std::abs(ratio - rounded) <= 1e-9 * rounded;
}

void check_consistency(const JobSpec& s, const JobLimits& limits) {
  const RigParams& rig = s.plant.rig;
  // Timing.
  const SimConfig& sim = s.simulation;
  if (!integer_ratio(sim.control_period / sim.step)) {
    fail("invalid_value", "/simulation/control_period",
         "must be an integer multiple of step = " + format_number(sim.step) + ", got " +
             format_number(sim.control_period));
  }
  if (!integer_ratio(sim.duration / sim.control_period)) {
    fail("invalid_value", "/simulation/duration",
         "must be an integer multiple of control_period = " + format_number(sim.control_period) +
             ", got " + format_number(sim.duration));
  }
  if (plant_steps_per_simulation(s) > static_cast<double>(limits.max_steps_per_simulation)) {
    fail("over_limit", "/simulation/step",
         "duration / step = " + format_number(plant_steps_per_simulation(s)) +
             " RK4 steps exceeds the limit of " + std::to_string(limits.max_steps_per_simulation));
  }
  if (s.trace_points > limits.max_trace_points) {
    fail("over_limit", "/simulation/trace_points",
         "at most " + std::to_string(limits.max_trace_points) + ", got " +
             std::to_string(s.trace_points));
  }
  // Reference within the stroke.
  const auto check_amplitude = [&](double amplitude, const std::string& path) {
    if (!(std::abs(amplitude) < rig.x_s)) {
      fail("out_of_range", path,
           "must stay within the half stroke x_s = " + format_number(rig.x_s) + " m, got " +
               format_number(amplitude));
    }
  };
  if (const auto* step = std::get_if<StepReference>(&s.reference)) {
    check_amplitude(step->amplitude, "/reference/amplitude");
    if (!(step->t0 < sim.duration)) {
      fail("out_of_range", "/reference/t0",
           "must be before the end of the run (duration " + format_number(sim.duration) + " s)");
    }
  } else if (const auto* sine = std::get_if<SineReference>(&s.reference)) {
    check_amplitude(sine->amplitude, "/reference/amplitude");
  }
  // Objective vs reference.
  if (!std::holds_alternative<StepReference>(s.reference)) {
    for (const auto& [metric, weight] : s.objective.weights) {
      if (is_step_metric(metric) && weight != 0.0) {
        fail("invalid_value", "/objective",
             "metric \"" + std::string(to_string(metric)) + "\" needs a step reference");
      }
    }
  }
  // Constraints vs reference.
  if (!std::holds_alternative<StepReference>(s.reference)) {
    for (const Constraint& c : s.objective.constraints) {
      if (is_step_metric(c.metric)) {
        fail("invalid_value", "/tuner/constraints/" + std::string(to_string(c.metric)),
             "metric \"" + std::string(to_string(c.metric)) + "\" needs a step reference");
      }
    }
  }
  // Controller.
  if (s.controller.type == ControllerType::smc_pid && !(s.controller.gains.kd > 0.0)) {
    fail("out_of_range", "/controller/gains/kd",
         "the SMC divides by kd: expected kd > 0, got " + format_number(s.controller.gains.kd));
  }
  // Tuner.
  const TunerSpec& t = s.tuner;
  if (t.polish) {
    if (t.method == TuningMethod::ziegler_nichols) {
      fail("invalid_value", "/tuner/polish",
           "polishes a swarm's best: not available with method ziegler_nichols");
    }
    const std::size_t searched =
        t.method == TuningMethod::identify ? t.identify.size() : t.dimensions.size();
    if (t.polish->evaluations < searched) {
      fail("out_of_range", "/tuner/polish/evaluations",
           "expected at least " + std::to_string(searched) +
               " (the initial simplex: one point per searched dimension), got " +
               std::to_string(t.polish->evaluations));
    }
  }
  if (t.method == TuningMethod::pso) {
    for (const TunedDimension& d : t.dimensions) {
      const std::string at = "/tuner/bounds/" + std::string(to_string(d.parameter));
      if (s.controller.type == ControllerType::smc_pid && d.parameter == TunedParameter::kd &&
          !(d.lower > 0.0)) {
        fail("out_of_range", at + "/0",
             "the SMC divides by kd: its lower bound must be > 0, got " + format_number(d.lower));
      }
      if (d.parameter == TunedParameter::phi && !(d.lower > 0.0)) {
        fail("out_of_range", at + "/0",
             "phi must stay > 0, got lower bound " + format_number(d.lower));
      }
      if (d.parameter == TunedParameter::k_s && d.lower < 0.0) {
        fail("out_of_range", at + "/0",
             "k_s must stay >= 0, got lower bound " + format_number(d.lower));
      }
    }
    if (plant_steps_per_job(s) > limits.max_plant_steps_per_job) {
      fail("over_limit", "/tuner/iterations",
           std::string(s.scenarios.empty() && s.uncertainty.samples == 0
                           ? "particles x iterations"
                           : "particles x iterations x scenarios") +
               " x duration / step = " + format_number(plant_steps_per_job(s)) +
               " plant steps exceeds the job limit of " +
               format_number(limits.max_plant_steps_per_job));
    }
  } else if (!(std::abs(t.zn_step_amplitude) < rig.x_s)) {
    fail("out_of_range", "/tuner/ziegler_nichols/step_amplitude",
         "must stay within the half stroke x_s = " + format_number(rig.x_s) + " m");
  }
  if (t.method == TuningMethod::ziegler_nichols) {
    // The longest ZN watch is one simulation; the search's budget counts against the job's.
    if (t.zn_max_watch / sim.step > static_cast<double>(limits.max_steps_per_simulation)) {
      fail("over_limit", "/tuner/ziegler_nichols/max_watch",
           "max_watch / step = " + format_number(t.zn_max_watch / sim.step) +
               " RK4 steps exceeds the limit of " +
               std::to_string(limits.max_steps_per_simulation));
    }
    if (plant_steps_per_job(s) > limits.max_plant_steps_per_job) {
      fail("over_limit", "/tuner/ziegler_nichols/max_watch",
           "the Ziegler-Nichols search (64 runs of duration, 16 of max_watch) takes " +
               format_number(plant_steps_per_job(s)) + " plant steps, over the job limit of " +
               format_number(limits.max_plant_steps_per_job));
    }
  }
}

}  // namespace

JobSpec parse_job_spec(const json& document, const JobLimits& limits) {
  ObjectReader root(document, "");
  JobSpec s;
  s.name = root.string("name", "");
  if (s.name.size() > 200) fail("over_limit", "/name", "at most 200 characters");
  if (const json* j = root.get("plant")) {
    ObjectReader r(*j, "/plant");
    s.plant = read_plant(r);
  }
  if (const json* j = root.get("controller")) {
    ObjectReader r(*j, "/controller");
    s.controller = read_controller(r);
  }
  if (const json* j = root.get("reference")) {
    ObjectReader r(*j, "/reference");
    s.reference = read_reference(r);
  }
  if (const json* j = root.get("simulation")) {
    ObjectReader r(*j, "/simulation");
    s.simulation.duration = ranged(r, "duration", s.simulation.duration, Range::positive);
    s.simulation.control_period =
        ranged(r, "control_period", s.simulation.control_period, Range::positive);
    s.simulation.step = ranged(r, "step", s.simulation.step, Range::positive);
    s.trace_points = r.integer("trace_points", s.trace_points, 0, limits.max_trace_points);
    r.finish();
  }
  if (const json* j = root.get("objective")) {
    ObjectReader r(*j, "/objective");
    s.objective = read_objective(r);
  }
  if (const json* j = root.get("tuner")) {
    ObjectReader r(*j, "/tuner");
    s.tuner = read_tuner(r, limits, s.objective.constraints);
  }
  detail::read_scenarios(root, s, limits);
  if (const json* j = root.get("data")) s.data = read_data(*j, "/data");
  root.finish();
  detail::check_scenarios(s, limits);
  check_consistency(s, limits);
  check_identification(s, limits);
  return s;
}

// parse_json_text: wire/documents/src/json_text.cpp (core-free, the client reads with it).

JobSpec parse_job_spec_text(std::string_view text, const JobLimits& limits) {
  return parse_job_spec(parse_json_text(text), limits);
}

void validate(const JobSpec& spec, const JobLimits& limits) {
  // to_json writes an initial particle as named values of the tuned dimensions, so a particle of
  // the wrong size would lose its extra values there: check the size first.
  for (std::size_t i = 0; i < spec.tuner.initial.size(); ++i) {
    if (spec.tuner.initial[i].size() != spec.tuner.dimensions.size()) {
      fail("invalid_value", "/tuner/initial/" + std::to_string(i),
           "expected one value per tuned dimension (" +
               std::to_string(spec.tuner.dimensions.size()) + "), got " +
               std::to_string(spec.tuner.initial[i].size()));
    }
  }
  (void)parse_job_spec(to_json(spec), limits);
}

json to_json(const JobSpec& s) {
  json plant = json::object();
  for (const RigField& f : kRigFields) plant[f.name] = s.plant.rig.*f.member;
  if (s.plant.nominal) {
    plant["nominal"] = {
        {"a", s.plant.nominal->a}, {"b", s.plant.nominal->b}, {"c", s.plant.nominal->c}};
  }
  json controller = {
      {"type", to_string(s.controller.type)},
      {"lambda", s.controller.smc.lambda},
      {"k_s", s.controller.smc.k_s},
      {"phi", s.controller.smc.phi},
      {"gains",
       {{"kp", s.controller.gains.kp},
        {"ki", s.controller.gains.ki},
        {"kd", s.controller.gains.kd}}},
  };
  json reference;
  if (const auto* step = std::get_if<StepReference>(&s.reference)) {
    reference = {{"type", "step"}, {"amplitude", step->amplitude}, {"t0", step->t0}};
  } else {
    const auto& sine = std::get<SineReference>(s.reference);
    reference = {{"type", "sine"}, {"amplitude", sine.amplitude}, {"frequency", sine.frequency}};
  }
  json weights = json::object();
  for (const auto& [metric, weight] : s.objective.weights)
    weights[std::string(to_string(metric))] = weight;
  const PsoSettings& p = s.tuner.pso;
  json tune = json::array();
  json bounds = json::object();
  json log_scale = json::array();
  for (const TunedDimension& d : s.tuner.dimensions) {
    const std::string name(to_string(d.parameter));
    tune.push_back(name);
    bounds[name] = {d.lower, d.upper};
    if (d.log_scale) log_scale.push_back(name);
  }
  json constraints = json::object();
  for (const Constraint& c : s.objective.constraints)
    constraints[std::string(to_string(c.metric))][c.upper ? "max" : "min"] = c.limit;
  json initial = json::array();
  for (const auto& values : s.tuner.initial) {
    json particle = json::object();
    for (std::size_t i = 0; i < values.size() && i < s.tuner.dimensions.size(); ++i) {
      particle[std::string(to_string(s.tuner.dimensions[i].parameter))] = values[i];
    }
    initial.push_back(particle);
  }
  json tuner = {
      {"method", to_string(s.tuner.method)},
      {"particles", p.particles},
      {"iterations", p.iterations},
      {"w_max", p.w_max},
      {"w_min", p.w_min},
      {"c1", p.c1},
      {"c2", p.c2},
      {"velocity_clamp", p.velocity_clamp},
      {"seed", p.seed},
      {"tune", tune},
      {"bounds", bounds},
      {"log_scale", log_scale},
      {"initial", initial},
      {"stop",
       {{"stall_iterations", p.stall_iterations},
        {"stall_tolerance", p.stall_tolerance},
        {"max_seconds", p.max_seconds}}},
      {"ziegler_nichols", {{"step_amplitude", s.tuner.zn_step_amplitude}}},
      {"constraints", constraints},
      {"recheck_tolerance", s.tuner.recheck_tolerance},
  };
  if (s.tuner.polish) tuner["polish"] = to_json(*s.tuner.polish);
  // max_watch: in a ZN job's document, and in any other that sets it (a PSO job's, such as the
  // paper job's, stays as it was before the setting existed).
  if (s.tuner.method == TuningMethod::ziegler_nichols ||
      s.tuner.zn_max_watch != TunerSpec{}.zn_max_watch) {
    tuner["ziegler_nichols"]["max_watch"] = s.tuner.zn_max_watch;
  }
  json document{
      {"name", s.name},
      {"plant", plant},
      {"controller", controller},
      {"reference", reference},
      {"simulation",
       {{"duration", s.simulation.duration},
        {"control_period", s.simulation.control_period},
        {"step", s.simulation.step},
        {"trace_points", s.trace_points}}},
      {"objective", {{"weights", weights}}},
      {"tuner", tuner},
  };
  detail::write_scenarios(s, document);
  if (!s.tuner.identify.empty()) document["tuner"]["identify"] = identify_to_json(s.tuner.identify);
  if (s.data) document["data"] = data_to_json(*s.data);
  return document;
}

}  // namespace ehatune::wire
