#include <cstdio>
#include <ostream>
#include <string>

#include "commands.hpp"
#include "ehatune/cli/command_line.hpp"
#include "ehatune/core/paper_experiment.hpp"
#include "ehatune/wire/core_documents.hpp"
#include "ehatune/wire/job_spec_json.hpp"
#include "paper_report.hpp"
#include "remote.hpp"

namespace ehatune::cli {

namespace {

/// --json, or --output json|table.
bool json_output(const Arguments& a) {
  if (const auto o = a.option("output")) {
    if (*o != "json" && *o != "table") {
      throw UsageError("--output expects json or table, got \"" + *o + "\"");
    }
    return *o == "json" || a.flag("json");
  }
  return a.flag("json");
}

void print(const PaperReport& report, bool json, std::ostream& out) {
  if (json) {
    out << paper_report_json(report).dump(2) << "\n";
  } else {
    print_paper_tables(report, out);
  }
}

/// A row of Table II from the service's documents (plain values) in the engine's types.
PaperReportRow row_of(const std::string& name, const client::ControllerGains& g,
                      client::SimStatus status, const client::Metrics& metrics) {
  PaperReportRow row;
  row.name = name;
  row.controller.type = wire::to_core(g.controller);
  row.controller.gains = wire::to_core(g.parallel);
  row.controller.smc = wire::to_core(g.smc);
  row.metrics = wire::to_core(metrics);
  row.status = std::string(client::to_string(status));
  return row;
}

}  // namespace

int paper_command(const Arguments& a, std::ostream& out, std::ostream& err) {
  const bool json = json_output(a);
  if (wants_service(a)) {
    if (a.option("threads")) {
      throw UsageError("--threads is a setting of the service (ehatune serve --threads N)");
    }
    return remote_paper(a, out, err);
  }
  PaperOptions options;
  options.threads = a.unsigned_option("threads", 0);
  options.seed = a.unsigned_option("seed", 1);
  options.warm_start = !a.flag("no-warm-start");
  if (!a.flag("quiet")) {
    options.on_iteration = [&](const IterationReport& rep) {
      if (rep.iteration % 10 == 0 || rep.iteration == 1) {
        char buf[32];
        std::snprintf(buf, sizeof buf, "%.8f", rep.gbest_cost);
        err << "PSO iteration " << rep.iteration << ": gbest RMSE " << buf << "\n";
      }
    };
  }
  const PaperResult r = run_paper_experiment(options);
  print(paper_report(r), json, out);
  return r.zn.found ? kExitOk : kExitJobFailed;
}

/// The same experiment through the service: ZN, the PSO job (warm-started from the ZN gains, as
/// run_paper_experiment does), then the simulations of Table II's other rows.
int remote_paper(const Arguments& a, std::ostream& out, std::ostream& err) {
  const bool json = json_output(a);
  const bool quiet = a.flag("quiet");
  const client::Client c = make_client(a);
  JobSpec spec = paper_job_spec(a.unsigned_option("seed", 1));

  if (!quiet) err << "Ziegler-Nichols on " << c.url() << " ...\n";
  const auto zn_answer = c.ziegler_nichols(wire::to_json(spec));
  if (!zn_answer) return report_error("paper", zn_answer.error(), err);
  const ZieglerNicholsResult zn = wire::to_core(*zn_answer);
  spec = paper_tuning_spec(std::move(spec), zn, !a.flag("no-warm-start"));
  const PidGains zn_gains = spec.controller.gains;

  const auto job = c.submit(wire::to_json(spec));
  if (!job) return report_error("paper", job.error(), err);
  if (!quiet) {
    err << "submitted " << job->id << ": PSO " << spec.tuner.pso.particles << " particles x "
        << spec.tuner.pso.iterations << " iterations, seed " << spec.tuner.pso.seed << "\n";
  }
  FollowSettings follow;
  follow.progress = !quiet;
  follow.command = "paper";
  const FollowResult followed = follow_job(c, job->id, follow, err);
  if (followed.kind != FollowResult::Kind::finished) {
    return follow_exit(followed, c, job->id, "paper", err);
  }
  if (!followed.job->has_result) {
    err << "ehatune paper: " << job->id << " ended " << client::to_string(followed.job->status)
        << " without a result\n";
    return kExitJobFailed;
  }
  const auto pso = c.result(job->id);
  if (!pso) return report_error("paper", pso.error(), err);

  const auto simulate_with = [&](ControllerType type, const PidGains& gains) {
    JobSpec s = spec;
    s.controller.type = type;
    s.controller.gains = gains;
    return c.simulate(wire::to_json(s));
  };
  const auto pid_zn = simulate_with(ControllerType::pid, zn_gains);
  if (!pid_zn) return report_error("paper", pid_zn.error(), err);
  const auto smc_zn = simulate_with(ControllerType::smc_pid, zn_gains);
  if (!smc_zn) return report_error("paper", smc_zn.error(), err);
  const auto smc_paper = simulate_with(ControllerType::smc_pid, kPaperPsoGains);
  if (!smc_paper) return report_error("paper", smc_paper.error(), err);

  PaperReport report;
  report.zn = zn;
  report.pso_gains = wire::to_core(pso->gains.parallel);
  report.rows.push_back(row_of("PID+ZN", pid_zn->gains, pid_zn->status, pid_zn->metrics));
  report.rows.push_back(row_of("SMC+ZN", smc_zn->gains, smc_zn->status, smc_zn->metrics));
  report.rows.push_back(row_of("SMC+PSO", pso->gains, pso->status, pso->metrics));
  report.rows.push_back(
      row_of("SMC+paper PSO gains", smc_paper->gains, smc_paper->status, smc_paper->metrics));
  report.seed = spec.tuner.pso.seed;
  report.pso_iterations = pso->history.size();
  report.pso_evaluations = pso->evaluations;
  report.pso_elapsed_seconds = pso->elapsed_seconds;
  report.stop_reason = pso->stop_reason;
  print(report, json, out);
  return zn.found ? kExitOk : kExitJobFailed;
}

}  // namespace ehatune::cli
