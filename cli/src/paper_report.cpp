#include "paper_report.hpp"

#include <cstdio>
#include <ostream>

#include "ehatune/wire/result_json.hpp"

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

nlohmann::json row_json(const PaperReportRow& row) {
  const ControllerParams& c = row.controller;
  nlohmann::json j = wire::to_json(row.metrics);
  j["name"] = row.name;
  j["controller"] = to_string(c.type);
  j["kp"] = c.gains.kp;
  j["ki"] = c.gains.ki;
  j["kd"] = c.gains.kd;
  j["lambda"] = c.smc.lambda;
  j["k_s"] = c.smc.k_s;
  j["phi"] = c.smc.phi;
  j["status"] = row.status;
  return j;
}
}  // namespace

PaperReport paper_report(const PaperResult& r) {
  PaperReport out;
  out.zn = r.zn;
  out.pso_gains = r.pso.best.controller.gains;
  for (const PaperRow& row : r.rows) {
    out.rows.push_back({row.name, row.outcome.controller, row.outcome.result.metrics,
                        std::string(to_string(row.outcome.result.status))});
  }
  out.seed = r.spec.tuner.pso.seed;
  out.pso_iterations = r.pso.history.size();
  out.pso_evaluations = r.pso.evaluations;
  out.pso_elapsed_seconds = r.pso.elapsed_seconds;
  out.stop_reason = std::string(to_string(r.pso.stop));
  return out;
}

void print_paper_tables(const PaperReport& r, std::ostream& out) {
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
  gains_line("PSO", r.pso_gains);
  out << "\nTable II - step of 0.01 m, 0.5 s, cost RMSE\n";
  out << "  controller            RMSE [m]      overshoot %   settling s   status\n";
  for (const PaperReportRow& row : r.rows) {
    const Metrics& m = row.metrics;
    out << "  " << pad(row.name, 22) << pad(format("%.8f", m.rmse), 14)
        << pad(optional_format("%.3f", m.overshoot_pct), 14)
        << pad(optional_format("%.4f", m.settling_time), 13) << row.status << "\n";
  }
  out << "\nPSO: " << r.pso_iterations << " iterations, " << r.pso_evaluations
      << " evaluations, seed " << r.seed << ", " << format("%.2f", r.pso_elapsed_seconds) << " s\n";
  out << "(the last row simulates the paper's published PSO gains on this rig, for comparison)\n";
}

nlohmann::json paper_report_json(const PaperReport& r) {
  nlohmann::json rows = nlohmann::json::array();
  for (const PaperReportRow& row : r.rows) rows.push_back(row_json(row));
  return nlohmann::json{
      {"zn",
       {{"ku", r.zn.ku},
        {"tu", r.zn.tu},
        {"kp", r.zn.pid.standard.kp},
        {"ti", r.zn.pid.standard.ti},
        {"td", r.zn.pid.standard.td}}},
      {"rows", rows},
      {"pso",
       {{"seed", r.seed},
        {"iterations", r.pso_iterations},
        {"evaluations", r.pso_evaluations},
        {"elapsed_seconds", r.pso_elapsed_seconds},
        {"stop_reason", r.stop_reason}}},
  };
}

}  // namespace ehatune::cli
