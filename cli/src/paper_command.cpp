#include <cstdio>
#include <ostream>
#include <string>

#include "commands.hpp"
#include "ehatune/cli/command_line.hpp"
#include "ehatune/core/paper_experiment.hpp"
#include "ehatune/spec/result_json.hpp"

namespace ehatune::cli {

namespace {
std::string format(const char* fmt, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, fmt, v);
  return buf;
}
std::string optional_format(const char* fmt, const std::optional<double>& v) {
  return v ? format(fmt, *v) : std::string("-");
}
std::string pad(std::string s, std::size_t width) {
  if (s.size() < width) s.append(width - s.size(), ' ');
  return s;
}

nlohmann::json row_json(const PaperRow& row) {
  const ControllerParams& c = row.outcome.controller;
  const Metrics& m = row.outcome.result.metrics;
  nlohmann::json j = spec::to_json(m);
  j["name"] = row.name;
  j["controller"] = to_string(c.type);
  j["kp"] = c.gains.kp;
  j["ki"] = c.gains.ki;
  j["kd"] = c.gains.kd;
  j["lambda"] = c.smc.lambda;
  j["k_s"] = c.smc.k_s;
  j["phi"] = c.smc.phi;
  j["status"] = to_string(row.outcome.result.status);
  return j;
}

void print_tables(const PaperResult& r, std::ostream& out) {
  const PidGains& pso = r.pso.best.controller.gains;
  out << "Ziegler-Nichols on the reference rig: Ku = " << format("%.1f", r.zn.ku)
      << " V/m, Tu = " << format("%.5f", r.zn.tu) << " s\n\n";
  out << "Table I - controller gains (parallel form; standard form in brackets)\n";
  out << "  tuning   Kp          Ki            Kd          [Ti s, Td s]\n";
  const auto gains_line = [&](const std::string& name, const PidGains& g) {
    const StandardGains s = to_standard(g);
    out << "  " << pad(name, 9) << pad(format("%.4f", g.kp), 12) << pad(format("%.6g", g.ki), 14)
        << pad(format("%.6f", g.kd), 12) << "[" << format("%.5f", s.ti) << ", "
        << format("%.5f", s.td) << "]\n";
  };
  gains_line("ZN", r.zn.pid.parallel);
  gains_line("PSO", pso);
  out << "\nTable II - step of 0.01 m, 0.5 s, cost RMSE\n";
  out << "  controller            RMSE [m]      overshoot %   settling s   status\n";
  for (const PaperRow& row : r.rows) {
    const Metrics& m = row.outcome.result.metrics;
    out << "  " << pad(row.name, 22) << pad(format("%.8f", m.rmse), 14)
        << pad(optional_format("%.3f", m.overshoot_pct), 14)
        << pad(optional_format("%.4f", m.settling_time), 13) << to_string(row.outcome.result.status)
        << "\n";
  }
  out << "\nPSO: " << r.pso.history.size() << " iterations, " << r.pso.evaluations
      << " evaluations, seed " << r.spec.tuner.pso.seed << ", "
      << format("%.2f", r.pso.elapsed_seconds) << " s\n";
  out << "(the last row simulates the paper's published PSO gains on this rig, for comparison)\n";
}
}  // namespace

int paper_command(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  const Arguments a(args, {"json", "no-warm-start", "quiet"}, {"threads", "seed"});
  a.expect_positional(0, "no positional arguments");
  PaperOptions options;
  options.threads = a.unsigned_option("threads", 0);
  options.seed = a.unsigned_option("seed", 1);
  options.warm_start = !a.flag("no-warm-start");
  if (!a.flag("quiet")) {
    options.on_iteration = [&](const IterationReport& rep) {
      if (rep.iteration % 10 == 0 || rep.iteration == 1) {
        err << "PSO iteration " << rep.iteration << ": gbest RMSE "
            << format("%.8f", rep.gbest_cost) << "\n";
      }
    };
  }
  const PaperResult r = run_paper_experiment(options);
  if (a.flag("json")) {
    nlohmann::json rows = nlohmann::json::array();
    for (const PaperRow& row : r.rows) rows.push_back(row_json(row));
    const nlohmann::json j{
        {"zn",
         {{"ku", r.zn.ku},
          {"tu", r.zn.tu},
          {"kp", r.zn.pid.standard.kp},
          {"ti", r.zn.pid.standard.ti},
          {"td", r.zn.pid.standard.td}}},
        {"rows", rows},
        {"pso",
         {{"seed", r.spec.tuner.pso.seed},
          {"iterations", r.pso.history.size()},
          {"evaluations", r.pso.evaluations},
          {"elapsed_seconds", r.pso.elapsed_seconds},
          {"stop_reason", to_string(r.pso.stop)}}},
    };
    out << j.dump(2) << "\n";
  } else {
    print_tables(r, out);
  }
  return r.zn.found ? kExitOk : kExitJobFailed;
}

}  // namespace ehatune::cli
