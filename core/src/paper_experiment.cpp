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

PaperResult run_paper_experiment(const PaperOptions& options) {
  PaperResult out;
  out.spec = paper_job_spec(options.seed);
  out.zn = run_ziegler_nichols(out.spec);
  const PidGains zn_gains = out.zn.found ? out.zn.pid.parallel : out.spec.controller.gains;
  if (options.warm_start && out.zn.found) {
    out.spec.tuner.initial = {{zn_gains.kp, zn_gains.ki, zn_gains.kd}};
  }
  out.spec.controller.gains = zn_gains;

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
