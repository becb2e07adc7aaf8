#include "ehatune/core/paper_experiment.hpp"

namespace ehatune {

JobSpec paper_job_spec(std::uint64_t seed) {
  JobSpec spec;
  spec.name = "paper";
  spec.tuner.pso.seed = seed;
  return spec;
}

namespace {
SimulationOutcome simulate_with(const JobSpec& base, ControllerType type, const PidGains& gains) {
  JobSpec spec = base;
  spec.controller.type = type;
  spec.controller.gains = gains;
  return run_simulation(spec);
}
}  // namespace

JobSpec paper_tuning_spec(JobSpec spec, const ZieglerNicholsResult& zn, bool warm_start) {
  if (!zn.found) return spec;
  const PidGains g = zn.pid.parallel;
  if (warm_start) spec.tuner.initial = {{g.kp, g.ki, g.kd}};
  spec.controller.gains = g;
  return spec;
}

PaperResult run_paper_experiment(const PaperOptions& options) {
  PaperResult out;
  out.zn = run_ziegler_nichols(paper_job_spec(options.seed));
  out.spec = paper_tuning_spec(paper_job_spec(options.seed), out.zn, options.warm_start);
  const PidGains zn_gains = out.spec.controller.gains;

  TuningControl control;
  control.threads = options.threads;
  if (options.on_iteration) {
    control.on_iteration = [&](const IterationReport& r, const SwarmState&) {
      options.on_iteration(r);
    };
  }
  out.pso = run_tuning(out.spec, control);

  out.rows.push_back({"PID+ZN", simulate_with(out.spec, ControllerType::pid, zn_gains)});
  out.rows.push_back({"SMC+ZN", simulate_with(out.spec, ControllerType::smc_pid, zn_gains)});
  out.rows.push_back({"SMC+PSO", out.pso.best});
  out.rows.push_back(
      {"SMC+paper PSO gains", simulate_with(out.spec, ControllerType::smc_pid, kPaperPsoGains)});
  return out;
}

}  // namespace ehatune
