// The commands that talk to the service (README.md "HTTP API") through ehatune::client: submit,
// status, history, result, cancel, list, wait, and `simulate` when it goes to the service.

#include <cstdio>
#include <ostream>

#include "commands.hpp"
#include "ehatune/cli/command_line.hpp"
#include "ehatune/wire/export_formats.hpp"
#include "ehatune/wire/job_spec_json.hpp"
#include "identify_inputs.hpp"
#include "remote.hpp"
#include "remote_tables.hpp"
#include "spec_input.hpp"

namespace ehatune::cli {

namespace {

using client::Client;
using nlohmann::json;

std::string number(const char* fmt, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, fmt, v);
  return buf;
}

std::string optional_number(const char* fmt, const std::optional<double>& v,
                            const std::string& unit = "") {
  return v ? number(fmt, *v) + unit : std::string("-");
}

std::string pad(std::string s, std::size_t width) {
  if (s.size() < width) s.append(width - s.size(), ' ');
  return s;
}

/// "kp 409.3323  ki 89858.9  kd 2.301928" from a gains document (any of its keys).
std::string gains_text(const json& gains) {
  std::string out;
  if (!gains.is_object()) return "-";
  for (const char* key : {"kp", "ki", "kd", "lambda", "k_s", "phi"}) {
    if (gains.contains(key) && gains.at(key).is_number()) {
      if (!out.empty()) out += "  ";
      out += std::string(key) + " " + number("%.7g", gains.at(key).get<double>());
    }
  }
  return out.empty() ? "-" : out;
}

/// The spec document of SPEC.json (`-`: stdin), as JSON; the service validates it.
json read_spec_document(const std::string& path) {
  return wire::parse_json_text(read_text(path));
}

void print_json(const json& j, std::ostream& out) {
  out << j.dump(2) << "\n";
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// tables

void print_job_table(const client::JobInfo& job, std::ostream& out) {
  const auto row = [&](const std::string& name, const std::string& value) {
    out << pad(name, 12) << value << "\n";
  };
  row("id", job.id);
  if (!job.name.empty()) row("name", job.name);
  std::string status(client::to_string(job.status));
  if (job.stop_reason) status += " (stop: " + *job.stop_reason + ")";
  if (job.cancel_requested && !job.finished()) status += " (cancel requested)";
  row("status", status);
  std::string progress = std::to_string(job.progress.iteration) + "/" +
                         std::to_string(job.progress.iterations) + " iterations, " +
                         std::to_string(job.progress.evaluations) + " evaluations";
  if (job.progress.elapsed_seconds) {
    progress += ", " + number("%.1f", *job.progress.elapsed_seconds) + " s";
  }
  if (!job.finished() && job.progress.eta_seconds) {
    progress += ", ETA " + number("%.0f", *job.progress.eta_seconds) + " s";
  }
  row("progress", progress);
  if (job.best_cost) {
    row("best cost", number("%.8g", *job.best_cost) + " (" + job.best_status.value_or("?") + ")");
    row("best gains", gains_text(job.best_gains));
  }
  if (job.error_code) row("error", *job.error_code + ": " + job.error_message.value_or(""));
  row("created", job.created_at);
  if (job.started_at) row("started", *job.started_at);
  if (job.finished_at) row("finished", *job.finished_at);
}

void print_list_table(const client::JobPage& page, std::ostream& out) {
  out << pad("ID", 12) << pad("STATUS", 11) << pad("PROGRESS", 12) << pad("BEST COST", 14)
      << "NAME\n";
  for (const client::JobInfo& j : page.jobs) {
    out << pad(j.id, 12) << pad(std::string(client::to_string(j.status)), 11)
        << pad(std::to_string(j.progress.iteration) + "/" + std::to_string(j.progress.iterations),
               12)
        << pad(optional_number("%.8g", j.best_cost), 14) << j.name << "\n";
  }
  if (page.jobs.empty()) out << "(no jobs)\n";
  if (!page.jobs.empty() && page.next) {
    out << "(more: ehatune list --cursor " << page.jobs.back().id << ")\n";
  }
}

void print_history_table(const client::History& h, std::ostream& out) {
  // A PHASE column (pso, or polish with its Nelder-Mead step) only for jobs with a polish.
  bool phases = false;
  for (const client::IterationProgress& p : h.entries) phases = phases || p.phase.has_value();
  out << pad("ITERATION", 11) << (phases ? pad("PHASE", 17) : "") << pad("EVALS", 8)
      << pad("GBEST COST", 14) << pad("BEST", 14) << pad("MEAN", 14) << pad("DIVERSITY", 11)
      << "GBEST\n";
  for (const client::IterationProgress& p : h.entries) {
    std::string phase(p.phase ? client::to_string(*p.phase) : std::string_view("-"));
    if (p.step) {
      phase += ' ';
      phase += client::to_string(*p.step);
    }
    out << pad(std::to_string(p.iteration), 11) << (phases ? pad(phase, 17) : "")
        << pad(std::to_string(p.evaluations), 8) << pad(number("%.8g", p.gbest_cost), 14)
        << pad(number("%.8g", p.best_cost), 14) << pad(optional_number("%.6g", p.mean_cost), 14)
        << pad(number("%.4f", p.diversity), 11) << gains_text(p.gbest) << "\n";
  }
  out << h.id << " " << client::to_string(h.status) << ", " << h.iterations
      << " iterations done; next: --since " << h.next_since << "\n";
}

namespace {
void print_run_rows(const client::ControllerGains& g, client::SimStatus status,
                    const std::string& message, double cost, const client::Metrics& m,
                    std::ostream& out) {
  const auto row = [&](const std::string& name, const std::string& value) {
    out << pad(name, 12) << value << "\n";
  };
  row("status", std::string(client::to_string(status)) + (message.empty() ? "" : ": " + message));
  row("cost", number("%.8g", cost));
  std::string gains = std::string(client::to_string(g.controller)) + "  kp " +
                      number("%.7g", g.parallel.kp) + "  ki " + number("%.7g", g.parallel.ki) +
                      "  kd " + number("%.7g", g.parallel.kd);
  if (g.standard) {
    gains += "  [ti " + number("%.5g", g.standard->ti) + " s, td " +
             number("%.5g", g.standard->td) + " s]";
  }
  row("gains", gains);
  if (g.controller == client::ControllerType::smc_pid) {
    row("smc", "lambda " + number("%.6g", g.smc.lambda) + "  k_s " + number("%.6g", g.smc.k_s) +
                   "  phi " + number("%.6g", g.smc.phi));
  }
  row("rmse", number("%.8g", m.rmse) + " m");
  row("iae / ise", number("%.6g", m.iae) + " m s / " + number("%.6g", m.ise) + " m^2 s");
  row("itae", number("%.6g", m.itae) + " m s^2");
  row("max |e|", number("%.6g", m.max_abs_error) + " m");
  if (m.has_step_metrics()) {
    row("overshoot", optional_number("%.3f", m.overshoot, " %"));
    row("rise time", optional_number("%.4f", m.rise_time, " s"));
    row("settling", optional_number("%.4f", m.settling_time, " s"));
    row("ss error", optional_number("%.4g", m.steady_state_error, " m"));
  }
  row("effort", number("%.6g", m.control_effort) + " V^2 s");
  row("chattering", number("%.6g", m.chattering) + " V");
  row("saturated", number("%.1f", 100.0 * m.saturation_fraction) + " % of samples");
}

/// "rmse <= 0.001: 0.0008 (margin 0.0002)" per constraint, "VIOLATED by" when not met.
void print_constraint_rows(const std::string& label,
                           const std::vector<client::ConstraintResult>& constraints,
                           std::ostream& out) {
  for (const client::ConstraintResult& c : constraints) {
    std::string text = c.metric + (c.bound == client::Bound::max ? " <= " : " >= ") +
                       number("%.6g", c.limit) + ": " + number("%.6g", c.value);
    text += c.violation > 0.0 ? "  VIOLATED by " + number("%.4g", c.violation)
                              : "  (margin " + number("%.4g", c.margin) + ")";
    out << pad(label, 12) << text << "\n";
  }
}

/// The parts of a result that only some jobs have: constraints, feasibility, the re-check,
/// warnings, scenarios, polish, identification, the longer ZN watch.
void print_result_extras(const client::TuningResult& r, std::ostream& out) {
  const auto row = [&](const std::string& name, const std::string& value) {
    out << pad(name, 12) << value << "\n";
  };
  if (r.feasible && (!r.constraints.empty() || !*r.feasible)) {
    row("feasible", *r.feasible ? "yes" : "NO");
  }
  print_constraint_rows("constraint", r.constraints, out);
  if (r.recheck) {
    const client::Recheck& k = *r.recheck;
    row("recheck", "cost at step/10 (" + number("%.3g", k.step) + " s) " +
                       number("%.8g", k.cost_fine) + ", rel " + number("%.3g", k.rel) +
                       (k.exceeded ? "  EXCEEDS" : "  within") + " tolerance " +
                       number("%.3g", k.tolerance) +
                       (k.status_fine == client::SimStatus::ok
                            ? ""
                            : " (" + std::string(client::to_string(k.status_fine)) + ")"));
  }
  for (const std::string& w : r.warnings) row("warning", w);
  if (r.aggregate) {
    const client::Aggregate& g = *r.aggregate;
    row("aggregate", std::string(client::to_string(g.method)) +
                         (g.alpha ? " (alpha " + number("%.3g", *g.alpha) + ")" : "") + " of " +
                         std::to_string(g.count) + " scenarios: cost " + number("%.8g", g.cost));
  }
  if (!r.scenarios.empty()) {
    out << pad("scenarios", 12) << pad("#", 4) << pad("source", 13) << pad("status", 14)
        << pad("cost", 15) << pad("rmse [m]", 15) << pad("feasible", 10) << "plant\n";
    for (const client::ScenarioResult& sc : r.scenarios) {
      out << pad("", 12) << pad(std::to_string(sc.index), 4)
          << pad(std::string(client::to_string(sc.source)), 13)
          << pad(std::string(client::to_string(sc.status)), 14) << pad(number("%.8g", sc.cost), 15)
          << pad(number("%.6g", sc.metrics.rmse), 15)
          << pad(sc.feasible ? (*sc.feasible ? "yes" : "NO") : "-", 10)
          << (sc.plant.is_object() && !sc.plant.empty() ? sc.plant.dump() : "nominal") << "\n";
      for (const client::ConstraintResult& c : sc.constraints) {
        if (c.violation > 0.0) {
          print_constraint_rows("  #" + std::to_string(sc.index), {c}, out);
        }
      }
    }
  }
  if (r.polish) {
    const client::Polish& p = *r.polish;
    row("polish", p.method + ": cost " + number("%.8g", p.cost_before) + " -> " +
                      number("%.8g", p.cost_after) + " in " + std::to_string(p.evaluations) + "/" +
                      std::to_string(p.budget) +
                      " evaluations (stop: " + std::string(client::to_string(p.stop)) + ")");
  }
  if (r.identification) {
    const client::Identification& id = *r.identification;
    row("identified", std::string(client::to_string(id.mode)) + " from " +
                          std::to_string(id.samples) + " samples, fit rmse " +
                          number("%.6g", id.fit_rmse) + " m");
    for (const client::FittedParameter& p : id.parameters) {
      row("  " + p.name, number("%.8g", p.value));
    }
  }
  if (r.ziegler_nichols && r.ziegler_nichols->found) {
    const client::ZieglerNichols& z = *r.ziegler_nichols;
    std::string text = "Ku " + number("%.6g", z.ku) + " V/m, Tu " + number("%.6g", z.tu) + " s";
    if (z.envelope_slope) {
      text += ", envelope slope " + number("%.4g", *z.envelope_slope);
      if (z.envelope_slope_resolution) {
        text += " +- " + number("%.2g", *z.envelope_slope_resolution);
      }
      text += " 1/s";
    }
    if (z.watch_seconds) text += ", watched " + number("%.4g", *z.watch_seconds) + " s";
    row("zn", text);
  }
}
}  // namespace

void print_result_table(const std::string& id, const client::TuningResult& r, std::ostream& out) {
  out << pad("job", 12) << id << "\n";
  out << pad("method", 12) << r.method << " (stop: " << r.stop_reason << ", " << r.history.size()
      << " iterations, " << r.evaluations << " evaluations, " << number("%.2f", r.elapsed_seconds)
      << " s)\n";
  print_run_rows(r.gains, r.status, r.message, r.cost, r.metrics, out);
  print_result_extras(r, out);
}

void print_simulation_table(const client::SimulationResult& r, std::ostream& out) {
  print_run_rows(r.gains, r.status, r.message, r.cost, r.metrics, out);
  out << pad("reached", 12) << number("%.6g", r.time_reached) << " s, " << r.plant_steps
      << " RK4 steps\n";
}

// ---------------------------------------------------------------------------------------------
// commands

int submit_command(const Arguments& a, std::ostream& out, std::ostream& err) {
  const OutputFormat format = output_format(a, out);
  const Client c = make_client(a);
  json spec = read_spec_document(a.positional()[0]);
  apply_data_option(a, spec);  // --data FILE.csv, --plant-from ID (identify_inputs.hpp)
  if (const auto code = apply_plant_from(a, c, spec, err)) return *code;
  client::SubmitOptions options;
  if (const auto key = a.option("idempotency-key")) options.idempotency_key = *key;
  const auto job = c.submit(spec, options);
  if (!job) return report_error("submit", job.error(), err);
  if (!a.flag("wait")) {
    format == OutputFormat::json ? print_json(job->raw, out) : print_job_table(*job, out);
    return kExitOk;
  }
  if (!a.flag("quiet")) err << "submitted " << job->id << " to " << c.url() << "\n";
  FollowSettings follow;
  follow.progress = !a.flag("quiet");
  follow.command = "submit";
  if (a.option("wait-timeout")) {
    follow.timeout = std::chrono::seconds(a.unsigned_option("wait-timeout", 0));
  }
  const FollowResult r = follow_job(c, job->id, follow, err);
  if (r.kind == FollowResult::Kind::finished) {
    format == OutputFormat::json ? print_json(r.job->raw, out) : print_job_table(*r.job, out);
  }
  return follow_exit(r, c, job->id, "submit", err);
}

int wait_command(const Arguments& a, std::ostream& out, std::ostream& err) {
  const OutputFormat format = output_format(a, out);
  const Client c = make_client(a);
  const std::string& id = a.positional()[0];
  FollowSettings follow;
  follow.progress = !a.flag("quiet");
  follow.command = "wait";
  if (a.option("wait-timeout")) {
    follow.timeout = std::chrono::seconds(a.unsigned_option("wait-timeout", 0));
  }
  const FollowResult r = follow_job(c, id, follow, err);
  if (r.kind == FollowResult::Kind::finished) {
    format == OutputFormat::json ? print_json(r.job->raw, out) : print_job_table(*r.job, out);
  }
  return follow_exit(r, c, id, "wait", err);
}

int status_command(const Arguments& a, std::ostream& out, std::ostream& err) {
  const OutputFormat format = output_format(a, out);
  const auto job = make_client(a).get(a.positional()[0]);
  if (!job) return report_error("status", job.error(), err);
  format == OutputFormat::json ? print_json(job->raw, out) : print_job_table(*job, out);
  return exit_code_of(*job);
}

int history_command(const Arguments& a, std::ostream& out, std::ostream& err) {
  const OutputFormat format = output_format(a, out);
  const auto h = make_client(a).history(a.positional()[0], a.unsigned_option("since", 0));
  if (!h) return report_error("history", h.error(), err);
  if (format == OutputFormat::csv) {
    out << wire::history_csv(h->raw.at("history"));
  } else {
    format == OutputFormat::json ? print_json(h->raw, out) : print_history_table(*h, out);
  }
  return kExitOk;
}

int result_command(const Arguments& a, std::ostream& out, std::ostream& err) {
  const OutputFormat format = output_format(a, out);
  const std::string& id = a.positional()[0];
  const auto r = make_client(a).result(id);
  if (!r) return report_error("result", r.error(), err);
  if (format == OutputFormat::csv) {
    out << wire::trace_csv(r->raw);  // the trace of the best gains
  } else {
    format == OutputFormat::json ? print_json(r->raw, out) : print_result_table(id, *r, out);
  }
  return r->status == client::SimStatus::ok ? kExitOk : kExitJobFailed;
}

int cancel_command(const Arguments& a, std::ostream& out, std::ostream& err) {
  const OutputFormat format = output_format(a, out);
  const auto job = make_client(a).cancel(a.positional()[0]);
  if (!job) return report_error("cancel", job.error(), err);
  format == OutputFormat::json ? print_json(job->raw, out) : print_job_table(*job, out);
  return kExitOk;
}

int list_command(const Arguments& a, std::ostream& out, std::ostream& err) {
  const OutputFormat format = output_format(a, out);
  client::ListQuery q;
  if (const auto s = a.option("status")) {
    q.status = client::job_state_from_string(*s);
    if (!q.status) {
      throw UsageError("--status expects queued, running, succeeded, failed or cancelled, got \"" +
                       *s + "\"");
    }
  }
  q.limit = a.unsigned_option("limit", 20);
  if (const auto cursor = a.option("cursor")) q.cursor = *cursor;
  const auto page = make_client(a).list(q);
  if (!page) return report_error("list", page.error(), err);
  format == OutputFormat::json ? print_json(page->raw, out) : print_list_table(*page, out);
  return kExitOk;
}

int remote_simulate(const Arguments& a, std::ostream& out, std::ostream& err) {
  // JSON unless --output table, as the local command.
  const OutputFormat format = a.option("output") ? output_format(a, out) : OutputFormat::json;
  const Client c = make_client(a);
  const auto r = c.simulate(read_spec_document(a.positional()[0]));
  if (!r) return report_error("simulate", r.error(), err);
  if (format == OutputFormat::csv) {
    out << wire::trace_csv(r->raw);
  } else {
    format == OutputFormat::json ? print_json(r->raw, out) : print_simulation_table(*r, out);
  }
  return r->status == client::SimStatus::ok ? kExitOk : kExitJobFailed;
}

}  // namespace ehatune::cli
