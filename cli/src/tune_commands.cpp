#include <iomanip>
#include <ostream>

#include "commands.hpp"
#include "ehatune/cli/command_line.hpp"
#include "ehatune/wire/job_spec_json.hpp"
#include "ehatune/wire/result_json.hpp"
#include "remote.hpp"
#include "remote_tables.hpp"
#include "spec_input.hpp"

namespace ehatune::cli {

int simulate_command(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  const Arguments a(args, {"local"}, remote_options());
  a.expect_positional(1, "SPEC.json");
  if (wants_service(a)) return remote_simulate(a, out, err);
  const JobSpec spec = read_spec(a.positional()[0]);
  const SimulationOutcome outcome = run_simulation(spec);
  const nlohmann::json j = wire::to_json(outcome);
  if (a.option("output") && output_format(a, out) == OutputFormat::table) {
    print_simulation_table(client::simulation_from_json(j), out);
  } else {
    out << j.dump(2) << "\n";
  }
  return outcome.result.status == SimStatus::ok ? kExitOk : kExitJobFailed;
}

int tune_command(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  const Arguments a(args, {"quiet"}, {"threads"});
  a.expect_positional(1, "SPEC.json");
  const JobSpec spec = read_spec(a.positional()[0]);
  TuningControl control;
  control.threads = a.unsigned_option("threads", 0);
  if (!a.flag("quiet")) {
    control.on_iteration = [&](const IterationReport& r, const SwarmState&) {
      err << "iteration " << r.iteration << "/" << spec.tuner.pso.iterations << "  gbest "
          << std::setprecision(9) << r.gbest_cost << "  evaluations " << r.evaluations << "\n";
    };
  }
  const TuningOutcome outcome = run_tuning(spec, control);
  nlohmann::json result = wire::to_json(outcome, spec);
  result["spec"] = wire::to_json(spec);
  out << result.dump(2) << "\n";
  return outcome.best.result.status == SimStatus::ok ? kExitOk : kExitJobFailed;
}

int spec_command(const std::vector<std::string>& args, std::ostream& out, std::ostream&) {
  const Arguments a(args, {}, {});
  if (a.positional().size() > 1) throw UsageError("expected at most one SPEC.json");
  const JobSpec spec = a.positional().empty() ? JobSpec{} : read_spec(a.positional()[0]);
  out << wire::to_json(spec).dump(2) << "\n";
  return kExitOk;
}

}  // namespace ehatune::cli
