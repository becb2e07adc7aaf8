#pragma once
// The paper experiment's report (Tables I and II, and its --json form), from a run here or from
// the service: both paths fill a PaperReport and print it with the same code.

#include <cstdint>
#include <iosfwd>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "ehatune/core/paper_experiment.hpp"

namespace ehatune::cli {

/// One row of Table II.
struct PaperReportRow {
  std::string name;             ///< "PID+ZN", "SMC+ZN", "SMC+PSO", "SMC+paper PSO gains"
  ControllerParams controller;  ///< type, gains, SMC settings of the run
  Metrics metrics;
  std::string status;  ///< "ok", "diverged", ...
};

struct PaperReport {
  ZieglerNicholsResult zn;
  PidGains pso_gains;
  std::vector<PaperReportRow> rows;
  std::uint64_t seed = 1;
  std::size_t pso_iterations = 0;
  std::size_t pso_evaluations = 0;
  double pso_elapsed_seconds = 0.0;
  std::string stop_reason;
};

/// The report of a run here.
[[nodiscard]] PaperReport paper_report(const PaperResult& result);

/// Tables I and II as `ehatune paper` prints them.
void print_paper_tables(const PaperReport& report, std::ostream& out);

/// `{zn: {ku, tu, kp, ti, td}, rows: [...], pso: {...}}`, gains in parallel form.
[[nodiscard]] nlohmann::json paper_report_json(const PaperReport& report);

}  // namespace ehatune::cli
