#include "ehatune/core/robust.hpp"

#include <algorithm>
#include <numeric>

#include "check.hpp"
#include "ehatune/core/lane_engine.hpp"

namespace ehatune {

namespace {
bool controller_usable(const ControllerParams& p) {
  return p.type == ControllerType::pid || (p.gains.kd > 0.0 && p.smc.phi > 0.0);
}

SimResult unusable_result() {
  SimResult bad;
  bad.status = SimStatus::diverged;
  bad.message = "candidate gives an unusable controller (SMC needs kd > 0)";
  return bad;
}
}  // namespace

bool has_scenarios(const JobSpec& spec) {
  return !spec.scenarios.empty() || spec.uncertainty.samples > 0;
}

std::size_t scenario_count(const JobSpec& spec) {
  return spec.scenarios.size() + spec.uncertainty.samples;
}

std::vector<Scenario> job_scenarios(const JobSpec& spec) {
  return make_scenarios(spec.plant.rig, effective_nominal(spec.plant), spec.scenarios,
                        spec.uncertainty, spec.tuner.pso.seed);
}

JobSpec scenario_job(const JobSpec& spec, const Scenario& s) {
  JobSpec out = spec;
  out.plant.rig = s.rig;
  out.plant.nominal = s.nominal;
  out.scenarios.clear();
  out.uncertainty = Uncertainty{};
  return out;
}

RobustTuningProblem::RobustTuningProblem(std::vector<Scenario> scenarios, ControllerParams base,
                                         Reference reference, SimConfig sim, Objective objective,
                                         ParameterMapping mapping)
    : scenarios_(std::move(scenarios)),
      base_(base),
      reference_(reference),
      sim_(sim),
      objective_(std::move(objective)),
      mapping_(std::move(mapping)) {
  validate(sim_);
  detail::require(!scenarios_.empty(), "scenario count", scenarios_.size(), "at least 1");
  detail::require(objective_.alpha > 0.0 && objective_.alpha <= 1.0, "objective alpha",
                  objective_.alpha, "in (0, 1]");
  plants_.reserve(scenarios_.size());
  for (const Scenario& s : scenarios_) plants_.emplace_back(s.rig);
}

ControllerParams RobustTuningProblem::on_scenario(const ControllerParams& params,
                                                  std::size_t s) const {
  ControllerParams p = params;
  p.nominal = scenarios_[s].nominal;
  p.u_max = scenarios_[s].rig.u_max;
  return p;
}

SimResult RobustTuningProblem::simulate_scenario(std::span<const double> x, std::size_t s,
                                                 const SimOptions& options) const {
  detail::require(s < scenarios_.size(), "scenario", s,
                  "below the scenario count " + detail::describe(scenarios_.size()));
  const ControllerParams params = on_scenario(mapping_.apply(base_, x), s);
  if (!controller_usable(params)) return unusable_result();
  return simulate(plants_[s], Controller(params, sim_.control_period), reference_, sim_, options);
}

std::vector<Evaluation> RobustTuningProblem::evaluate_scenarios(std::span<const double> x) const {
  std::vector<Evaluation> out;
  out.reserve(scenarios_.size());
  for (std::size_t s = 0; s < scenarios_.size(); ++s) {
    out.push_back(evaluate_cost(objective_, simulate_scenario(x, s), sim_.duration));
  }
  return out;
}

Evaluation RobustTuningProblem::combine(std::span<const Evaluation> per_scenario) const {
  detail::require(per_scenario.size() == scenarios_.size(), "scenario evaluations",
                  per_scenario.size(), detail::describe(scenarios_.size()) + " (one per scenario)");
  std::vector<double> costs;
  costs.reserve(per_scenario.size());
  Evaluation out;
  for (const Evaluation& e : per_scenario) {
    costs.push_back(e.cost);
    if (out.status == SimStatus::ok && e.status != SimStatus::ok) out.status = e.status;
    out.violation += e.violation;
    out.plant_steps += e.plant_steps;
  }
  out.cost = aggregate_costs(costs, objective_.aggregate, objective_.alpha);
  return out;
}

Evaluation RobustTuningProblem::evaluate(std::span<const double> x) const {
  const std::vector<Evaluation> per = evaluate_scenarios(x);
  return combine(per);
}

std::size_t RobustTuningProblem::preferred_batch() const {
  const std::size_t w = lane_group_width();
  return w / std::gcd(w, scenarios_.size());
}

void RobustTuningProblem::evaluate_batch(std::span<const double> xs, std::span<Evaluation> out,
                                         const CancelToken& cancel) const {
  const std::size_t d = dimension();
  if (xs.size() != out.size() * d) {
    Problem::evaluate_batch(xs, out, cancel);  // throws with the sizes
    return;
  }
  const std::size_t n_s = scenarios_.size();
  // Every usable candidate's scenarios become lanes: pair (i, s) at i' n_s + s, where i' counts
  // the usable candidates.
  std::vector<Controller> controllers;
  std::vector<std::size_t> slots;
  controllers.reserve(out.size() * n_s);
  for (std::size_t i = 0; i < out.size(); ++i) {
    const ControllerParams params = mapping_.apply(base_, xs.subspan(i * d, d));
    if (!controller_usable(params)) {
      out[i] = evaluate(xs.subspan(i * d, d));  // the unusable-controller result on each plant
      continue;
    }
    for (std::size_t s = 0; s < n_s; ++s) {
      controllers.emplace_back(on_scenario(params, s), sim_.control_period);
    }
    slots.push_back(i);
  }
  std::vector<LaneCandidate> lanes;
  lanes.reserve(controllers.size());
  for (std::size_t k = 0; k < controllers.size(); ++k) {
    lanes.push_back(LaneCandidate{&plants_[k % n_s], &controllers[k]});
  }
  std::vector<SimResult> results(lanes.size());
  SimOptions options;
  options.cancel = cancel;
  simulate_lanes(lanes, reference_, sim_, options, results);
  std::vector<Evaluation> per(n_s);
  for (std::size_t k = 0; k < slots.size(); ++k) {
    for (std::size_t s = 0; s < n_s; ++s) {
      per[s] = evaluate_cost(objective_, results[k * n_s + s], sim_.duration);
    }
    out[slots[k]] = combine(per);
  }
}

RobustOutcome RobustTuningProblem::outcome(const ControllerParams& params) const {
  RobustOutcome out;
  out.aggregate = objective_.aggregate;
  out.alpha = objective_.alpha;
  std::vector<Evaluation> per;
  for (std::size_t s = 0; s < scenarios_.size(); ++s) {
    ScenarioOutcome o;
    o.scenario = scenarios_[s];
    const ControllerParams p = on_scenario(params, s);
    o.result = controller_usable(p) ? simulate(plants_[s], Controller(p, sim_.control_period),
                                               reference_, sim_, SimOptions{})
                                    : unusable_result();
    o.evaluation = evaluate_cost(objective_, o.result, sim_.duration);
    o.constraints = check_constraints(objective_, o.result.metrics, sim_.duration);
    per.push_back(o.evaluation);
    out.scenarios.push_back(std::move(o));
  }
  out.cost = combine(per).cost;
  return out;
}

RobustTuningProblem make_robust_problem(const JobSpec& spec) {
  detail::require(has_scenarios(spec), "scenario count", scenario_count(spec),
                  "at least 1 (scenarios or uncertainty samples)");
  return RobustTuningProblem(job_scenarios(spec), controller_params(spec), spec.reference,
                             spec.simulation, spec.objective,
                             ParameterMapping(spec.tuner.dimensions));
}

}  // namespace ehatune
