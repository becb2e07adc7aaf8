#include "ehatune/wire/result_json.hpp"

#include "ehatune/wire/core_documents.hpp"
#include "ehatune/wire/identify_json.hpp"
#include "ehatune/wire/job_spec_json.hpp"
#include "ehatune/wire/polish_json.hpp"
#include "scenarios_json.hpp"

#include <cmath>

namespace ehatune::wire {

using nlohmann::json;

namespace {
json optional_number(const std::optional<double>& v) {
  return v ? json(*v) : json(nullptr);
}
/// Standard-form ti is infinite without integral action: JSON has no infinity, so null.
json finite_or_null(double v) {
  return std::isfinite(v) ? json(v) : json(nullptr);
}
}  // namespace

json to_json(const Metrics& m) {
  return json{
      {"rmse", m.rmse},
      {"iae", m.iae},
      {"ise", m.ise},
      {"itae", m.itae},
      {"max_abs_error", m.max_abs_error},
      {"control_effort", m.control_effort},
      {"chattering", m.chattering},
      {"samples", m.samples},
      {"saturation_fraction", m.saturation_fraction},
      {"overshoot", optional_number(m.overshoot_pct)},
      {"rise_time", optional_number(m.rise_time)},
      {"settling_time", optional_number(m.settling_time)},
      {"steady_state_error", optional_number(m.steady_state_error)},
  };
}

json trace_to_json(const std::vector<TracePoint>& trace) {
  json t = json::array();
  json xr = json::array();
  json xp = json::array();
  json u = json::array();
  json e = json::array();
  for (const TracePoint& p : trace) {
    t.push_back(p.t);
    xr.push_back(p.x_r);
    xp.push_back(p.x_p);
    u.push_back(p.u);
    e.push_back(p.e);
  }
  return json{{"t", t}, {"x_r", xr}, {"x_p", xp}, {"u", u}, {"e", e}};
}

json gains_to_json(const ControllerParams& params) {
  const PidGains& g = params.gains;
  json out{
      {"controller", name(params.type)},
      {"kp", g.kp},
      {"ki", g.ki},
      {"kd", g.kd},
      {"lambda", params.smc.lambda},
      {"k_s", params.smc.k_s},
      {"phi", params.smc.phi},
  };
  if (g.kp != 0.0) {
    const StandardGains s = to_standard(g);
    out["standard"] = {{"kp", s.kp}, {"ti", finite_or_null(s.ti)}, {"td", s.td}};
  } else {
    out["standard"] = nullptr;
  }
  return out;
}

json candidate_to_json(const ParameterMapping& mapping, std::span<const double> x) {
  const std::vector<double> values = parameter_values(mapping, x);
  json out = json::object();
  for (std::size_t d = 0; d < values.size(); ++d) {
    out[std::string(to_string(mapping.dimensions()[d].parameter))] = values[d];
  }
  return out;
}

json to_json(const IterationReport& r, const ParameterMapping& mapping) {
  json entry{
      {"iteration", r.iteration},
      {"evaluations", r.evaluations},
      {"gbest", candidate_to_json(mapping, r.gbest_position)},
      {"gbest_cost", r.gbest_cost},
      {"gbest_status", name(r.gbest_status)},
      {"gbest_feasible", r.gbest_status == SimStatus::ok && r.gbest_violation == 0.0},
      {"gbest_violation", r.gbest_violation},
      {"best_cost", r.best_cost},
      {"mean_cost", optional_number(r.mean_cost)},
      {"failed", r.failed},
      {"diversity", r.diversity},
  };
  // Jobs with a polish mark each entry's phase, and polish entries their Nelder-Mead step.
  if (r.phase) entry["phase"] = name(*r.phase);
  if (r.polish_step) entry["step"] = name(*r.polish_step);
  return entry;
}

json to_json(const ZieglerNicholsResult& zn) {
  const auto row = [](const ZieglerNicholsRow& r) {
    return json{{"kp", r.parallel.kp},
                {"ki", r.parallel.ki},
                {"kd", r.parallel.kd},
                {"ti", finite_or_null(r.standard.ti)},
                {"td", r.standard.td}};
  };
  json out{{"found", zn.found}, {"simulations", zn.simulations}, {"plant_steps", zn.plant_steps}};
  if (!zn.found) {
    out["message"] = zn.message;
    return out;
  }
  out["ku"] = zn.ku;
  out["tu"] = zn.tu;
  out["envelope_slope"] = zn.envelope_slope;
  out["envelope_slope_resolution"] = zn.envelope_slope_resolution;
  out["watch_seconds"] = zn.watch_seconds;
  out["kp"] = zn.pid.standard.kp;
  out["ti"] = zn.pid.standard.ti;
  out["td"] = zn.pid.standard.td;
  out["rows"] = {{"p", row(zn.p)}, {"pi", row(zn.pi)}, {"pid", row(zn.pid)}};
  return out;
}

json to_json(const SimulationOutcome& o) {
  return json{
      {"status", name(o.result.status)},       {"message", o.result.message},
      {"time_reached", o.result.time_reached}, {"plant_steps", o.result.plant_steps},
      {"gains", gains_to_json(o.controller)},  {"cost", o.evaluation.cost},
      {"metrics", to_json(o.result.metrics)},  {"trace", trace_to_json(o.result.trace)},
  };
}

json to_json(const TuningOutcome& o, const JobSpec& spec,
             const std::vector<json>& earlier_history) {
  json history = json::array();
  for (const json& e : earlier_history) history.push_back(e);
  for (const IterationReport& r : o.history) history.push_back(iteration_to_json(spec, r));
  json out{
      {"method", name(o.method)},
      {"stop_reason", name(o.stop)},
      {"gains", gains_to_json(o.best.controller)},
      {"cost", o.best.evaluation.cost},
      {"status", name(o.best.result.status)},
      {"message", o.best.result.message},
      {"metrics", to_json(o.best.result.metrics)},
      {"trace", trace_to_json(o.best.result.trace)},
      {"history", history},
      {"evaluations", o.evaluations},
      {"elapsed_seconds", o.elapsed_seconds},
      {"spec", to_json(spec)},
  };
  if (o.swarm) {
    // The swarm's iterations (a polished swarm's state counts the polish steps too).
    out["iterations"] = o.swarm->polish ? o.swarm->polish->pso_iteration : o.swarm->iteration;
    out["gbest_cost"] = o.swarm->gbest_cost;
    out["gbest_status"] = name(o.swarm->gbest_status);
  }
  // Constraints on the final gains' run: feasible when it succeeded and meets every one.
  json constraints = json::object();
  bool feasible = o.best.result.status == SimStatus::ok;
  for (const ConstraintCheck& c :
       check_constraints(spec.objective, o.best.result.metrics, spec.simulation.duration)) {
    constraints[std::string(to_string(c.constraint.metric))][c.constraint.upper ? "max" : "min"] =
        json{{"value", c.value},
             {"limit", c.constraint.limit},
             {"margin", c.margin},
             {"violation", c.violation}};
    if (c.violation > 0.0) feasible = false;
  }
  if (o.robust) feasible = o.robust->feasible();  // every scenario's, not the nominal run's
  out["feasible"] = feasible;
  out["constraints"] = constraints;
  json warnings = json::array();
  if (!feasible && !spec.objective.constraints.empty()) {
    warnings.push_back("no feasible gains found: these violate the constraints least");
  }
  if (o.recheck) {
    const Recheck& r = *o.recheck;
    out["recheck"] = json{{"step", r.step},           {"cost", r.cost},
                          {"cost_fine", r.cost_fine}, {"rel", r.rel},
                          {"tolerance", r.tolerance}, {"status_fine", name(r.status_fine)},
                          {"exceeded", r.exceeded()}};
    if (r.exceeded()) {
      warnings.push_back("recheck: the cost at step/10 differs by " + json(r.rel).dump() +
                         " relative (tolerance " + json(r.tolerance).dump() +
                         "); the cost at this step is not resolved to that precision");
    }
  }
  out["warnings"] = warnings;
  if (o.ziegler_nichols) out["ziegler_nichols"] = to_json(*o.ziegler_nichols);
  if (o.polish) out["polish"] = to_json(*o.polish);
  if (o.robust) detail::write_robust(*o.robust, out);
  if (o.identification) {
    out["identification"] = identification_to_json(*o.identification, spec.trace_points);
    out["plant"] = plant_to_json(spec, o.identification->rig);
  }
  return out;
}

}  // namespace ehatune::wire
