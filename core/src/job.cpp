#include "ehatune/core/job.hpp"

#include <chrono>
#include <cmath>

#include "check.hpp"
#include "ehatune/core/batch_evaluator.hpp"
#include "ehatune/core/robust.hpp"

namespace ehatune {

NominalModel effective_nominal(const PlantSpec& plant) {
  return plant.nominal ? *plant.nominal : derive_nominal(plant.rig);
}

std::string_view to_string(TuningMethod method) {
  switch (method) {
    case TuningMethod::pso:
      return "pso";
    case TuningMethod::ziegler_nichols:
      return "ziegler_nichols";
    case TuningMethod::identify:
      return "identify";
  }
  return "unknown";
}

double plant_steps_per_simulation(const JobSpec& spec) {
  // Method identify: one replay runs the data's span t_last.
  if (spec.tuner.method == TuningMethod::identify && spec.data && !spec.data->t.empty()) {
    return spec.data->t.back() / spec.simulation.step;
  }
  return spec.simulation.duration / spec.simulation.step;
}

double plant_steps_per_job(const JobSpec& spec) {
  if (spec.tuner.method == TuningMethod::ziegler_nichols) {
    // Bracketing and bisection at the job's duration, and the longer watches near Ku.
    return ziegler_nichols_plant_steps(spec.simulation, spec.tuner.zn_max_watch);
  }
  // tuner.polish: at most its budget of evaluations more, each one as many runs as a swarm's.
  const double polish =
      spec.tuner.polish
          ? static_cast<double>(spec.tuner.polish->evaluations) *
                (has_scenarios(spec) ? static_cast<double>(scenario_count(spec)) : 1.0) *
                plant_steps_per_simulation(spec)
          : 0.0;
  if (has_scenarios(spec)) {
    // Every evaluation and the final report run each scenario; the final run the nominal too.
    const double s = static_cast<double>(scenario_count(spec));
    return (static_cast<double>(spec.tuner.pso.particles) *
                static_cast<double>(spec.tuner.pso.iterations) * s +
            s + 1.0) *
               plant_steps_per_simulation(spec) +
           polish;
  }
  return static_cast<double>(spec.tuner.pso.particles) *
             static_cast<double>(spec.tuner.pso.iterations) * plant_steps_per_simulation(spec) +
         plant_steps_per_simulation(spec) + polish;
}

ControllerParams controller_params(const JobSpec& spec) {
  ControllerParams p;
  p.type = spec.controller.type;
  p.gains = spec.controller.gains;
  p.smc = spec.controller.smc;
  p.nominal = effective_nominal(spec.plant);
  p.u_max = spec.plant.rig.u_max;
  return p;
}

namespace {
SimulationOutcome simulate_params(const JobSpec& spec, const EhaPlant& plant,
                                  const ControllerParams& params,
                                  const std::optional<CancelToken>& cancel) {
  SimOptions options;
  options.trace_points = spec.trace_points;
  options.cancel = cancel;
  SimulationOutcome out;
  out.controller = params;
  out.result = simulate(plant, Controller(params, spec.simulation.control_period), spec.reference,
                        spec.simulation, options);
  out.evaluation = evaluate_cost(spec.objective, out.result, spec.simulation.duration);
  return out;
}
}  // namespace

SimulationOutcome run_simulation(const JobSpec& spec, const std::optional<CancelToken>& cancel) {
  return simulate_params(spec, EhaPlant(spec.plant.rig), controller_params(spec), cancel);
}

ZieglerNicholsResult run_ziegler_nichols(const JobSpec& spec,
                                         const std::optional<CancelToken>& cancel,
                                         std::optional<double> max_plant_steps) {
  ZieglerNicholsSettings settings;
  settings.cancel = cancel;
  settings.step_amplitude = spec.tuner.zn_step_amplitude;
  settings.max_watch = spec.tuner.zn_max_watch;
  settings.max_plant_steps = max_plant_steps.value_or(
      ziegler_nichols_plant_steps(spec.simulation, spec.tuner.zn_max_watch));
  settings.sim = spec.simulation;
  settings.u_max = spec.plant.rig.u_max;
  return ziegler_nichols(EhaPlant(spec.plant.rig), settings);
}

ControllerTuningProblem<EhaPlant> make_tuning_problem(const JobSpec& spec) {
  return ControllerTuningProblem<EhaPlant>(EhaPlant(spec.plant.rig), controller_params(spec),
                                           spec.reference, spec.simulation, spec.objective,
                                           ParameterMapping(spec.tuner.dimensions));
}

ParticleSwarm make_swarm(const JobSpec& spec) {
  const ParameterMapping mapping(spec.tuner.dimensions);
  std::vector<std::vector<double>> initial;
  for (std::size_t p = 0; p < spec.tuner.initial.size(); ++p) {
    const auto& values = spec.tuner.initial[p];
    detail::require(values.size() == mapping.size(), "initial[" + std::to_string(p) + "] size",
                    values.size(), detail::describe(mapping.size()) + " (one per tuned dimension)");
    std::vector<double> x;
    for (std::size_t d = 0; d < values.size(); ++d) {
      const TunedDimension& dim = mapping.dimensions()[d];
      detail::require(
          values[d] >= dim.lower && values[d] <= dim.upper,
          "initial[" + std::to_string(p) + "]." + std::string(to_string(dim.parameter)), values[d],
          "within [" + detail::describe(dim.lower) + ", " + detail::describe(dim.upper) + "]");
      x.push_back(dim.log_scale ? std::log10(values[d]) : values[d]);
    }
    initial.push_back(std::move(x));
  }
  return ParticleSwarm(spec.tuner.pso, mapping.box(), std::move(initial));
}

std::vector<double> parameter_values(const ParameterMapping& mapping, std::span<const double> x) {
  std::vector<double> values;
  for (std::size_t d = 0; d < x.size(); ++d) {
    values.push_back(mapping.dimensions()[d].log_scale ? std::pow(10.0, x[d]) : x[d]);
  }
  return values;
}

TuningOutcome run_tuning(const JobSpec& spec, const TuningControl& control) {
  using Clock = std::chrono::steady_clock;
  if (spec.tuner.method == TuningMethod::identify) return run_identification(spec, control);
  const auto start = Clock::now();
  TuningOutcome out;
  out.method = spec.tuner.method;
  const EhaPlant plant(spec.plant.rig);

  if (spec.tuner.method == TuningMethod::ziegler_nichols) {
    out.ziegler_nichols = run_ziegler_nichols(spec, control.cancel);
    ControllerParams params = controller_params(spec);
    if (out.ziegler_nichols->found) params.gains = out.ziegler_nichols->pid.parallel;
    out.best = simulate_params(spec, plant, params, control.cancel);
    out.evaluations = out.ziegler_nichols->simulations;
    out.stop = control.cancel.cancelled() ? StopReason::cancelled : StopReason::iterations;
  } else {
    const ControllerTuningProblem<EhaPlant> problem = make_tuning_problem(spec);
    // Robust tuning: the scenarios' aggregate is what the swarm minimises (robust.hpp).
    std::optional<RobustTuningProblem> robust;
    if (has_scenarios(spec)) robust.emplace(make_robust_problem(spec));
    const Problem& minimised = robust ? static_cast<const Problem&>(*robust) : problem;
    const ParticleSwarm swarm = make_swarm(spec);
    const BatchEvaluator evaluator(control.threads);
    PsoRunControl run;
    run.observer = control.on_iteration;
    run.cancel = control.cancel;
    run.resume = control.resume;
    run.elapsed_before = control.elapsed_before;
    PolishPhase polish(spec.tuner.polish, run);  // marks phases, splits a resumed polish off
    PsoResult pso = swarm.run(minimised, evaluator, run);
    polish.run(minimised, evaluator, swarm.box(), pso);  // Nelder-Mead from gbest, if asked
    out.polish = polish.summary();
    out.stop = pso.stop;
    out.history = std::move(pso.history);
    out.evaluations = pso.state.evaluations;
    const ControllerParams params =
        pso.state.iteration > 0 ? problem.mapping().apply(problem.base(), polish.best_position(pso))
                                : problem.base();
    out.swarm = std::move(pso.state);
    // The final run is not cancellable: a cancelled job still reports its best gains' response.
    out.best = simulate_params(spec, plant, params, std::nullopt);
    if (robust) out.robust = robust->outcome(params);
    if (spec.tuner.recheck_tolerance > 0.0 && out.stop != StopReason::cancelled) {
      // Re-check: the same gains at h/10 (T_c / (h/10) stays an integer); no trace.
      JobSpec fine = spec;
      fine.simulation.step = spec.simulation.step / 10.0;
      fine.trace_points = 0;
      const SimulationOutcome again = simulate_params(fine, plant, params, std::nullopt);
      Recheck r;
      r.step = fine.simulation.step;
      r.cost = out.best.evaluation.cost;
      r.cost_fine = again.evaluation.cost;
      r.status_fine = again.result.status;
      r.tolerance = spec.tuner.recheck_tolerance;
      // recheck_rel = |c_fine - c| / c
      const double diff = std::abs(r.cost_fine - r.cost);
      r.rel = r.cost != 0.0 ? diff / std::abs(r.cost) : diff;
      out.recheck = r;
    }
  }
  out.elapsed_seconds =
      control.elapsed_before + std::chrono::duration<double>(Clock::now() - start).count();
  return out;
}

}  // namespace ehatune
