#include <ostream>

#include "commands.hpp"
#include "ehatune/cli/command_line.hpp"
#include "ehatune/wire/export_formats.hpp"
#include "ehatune/wire/job_spec_json.hpp"
#include "ehatune/wire/result_json.hpp"
#include "identify_inputs.hpp"
#include "progress.hpp"
#include "remote.hpp"
#include "remote_tables.hpp"
#include "spec_input.hpp"

namespace ehatune::cli {

int simulate_command(const Arguments& a, std::ostream& out, std::ostream& err) {
  if (wants_service(a)) return remote_simulate(a, out, err);
  const JobSpec spec = read_spec(a.positional().at(0));
  const SimulationOutcome outcome = run_simulation(spec);
  const nlohmann::json j = wire::to_json(outcome);
  // JSON unless --output says otherwise (also on a terminal), as on the service.
  const OutputFormat format = a.option("output") ? output_format(a, out) : OutputFormat::json;
  if (format == OutputFormat::table) {
    print_simulation_table(client::simulation_from_json(j), out);
  } else if (format == OutputFormat::csv) {
    out << wire::trace_csv(j);
  } else {
    out << j.dump(2) << "\n";
  }
  return outcome.result.status == SimStatus::ok ? kExitOk : kExitJobFailed;
}

int tune_command(const Arguments& a, std::ostream& out, std::ostream& err) {
  const JobSpec spec = read_spec_with_data(a);  // --data FILE.csv fills the spec's data
  TuningControl control;
  control.threads = a.unsigned_option("threads", 0);
  const bool quiet = a.flag("quiet");
  // The same progress display as `submit --wait` and `wait` (progress.hpp).
  ProgressDisplay display(err, is_terminal(err), "tune", spec.tuner.pso.iterations);
  if (!quiet) {
    display.start("running");
    control.on_iteration = [&](const IterationReport& r, const SwarmState&) {
      client::IterationProgress p;
      p.iteration = r.iteration;
      p.total_iterations = spec.tuner.pso.iterations;
      p.evaluations = r.evaluations;
      p.gbest_cost = r.gbest_cost;
      if (r.phase) {
        p.phase = *r.phase == TuningPhase::polish ? client::Phase::polish : client::Phase::pso;
      }
      display.iteration(p);
    };
  }
  const TuningOutcome outcome = run_tuning(spec, control);
  const bool ok = outcome.best.result.status == SimStatus::ok;
  if (!quiet) {
    ProgressSummary s;
    s.status = ok ? "succeeded" : "failed";
    s.iteration = outcome.history.size();
    s.iterations =
        spec.tuner.method != TuningMethod::ziegler_nichols ? spec.tuner.pso.iterations : 0;
    s.evaluations = outcome.evaluations;
    s.best_cost = outcome.best.evaluation.cost;
    s.elapsed_seconds = outcome.elapsed_seconds;
    if (!ok) s.error_message = outcome.best.result.message;
    display.finish(s);
  }
  out << wire::to_json(outcome, spec).dump(2) << "\n";
  return ok ? kExitOk : kExitJobFailed;
}

int spec_command(const Arguments& a, std::ostream& out, std::ostream&) {
  const JobSpec spec = a.positional().empty() ? JobSpec{} : read_spec(a.positional()[0]);
  out << wire::to_json(spec).dump(2) << "\n";
  return kExitOk;
}

}  // namespace ehatune::cli
