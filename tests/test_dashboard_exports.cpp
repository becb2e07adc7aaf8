// The export formats (wire/export_formats.hpp): the trace and history as CSV, the gains as a C
// header and as IEC 61131-3 Structured Text, each checked byte for byte on a small document.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <limits>
#include <sstream>

#include "ehatune/wire/export_formats.hpp"
#include "ehatune/wire/job_spec_json.hpp"

namespace ehatune::test {
namespace {

using nlohmann::json;
using wire::ExportFormat;

/// A result as wire::to_json(TuningOutcome, JobSpec) writes it, with a three-sample trace.
json small_result() {
  return json::parse(R"({
    "method": "pso", "stop_reason": "iterations", "cost": 0.0017420031,
    "gains": {"controller": "smc_pid", "kp": 409.3323, "ki": 89858.9, "kd": 2.301928,
              "lambda": 10, "k_s": 10, "phi": 15,
              "standard": {"kp": 409.3323, "ti": 0.004555, "td": 0.005624}},
    "trace": {"t": [0, 0.001, 0.002], "x_r": [0.01, 0.01, 0.01], "x_p": [0, 1e-05, 0.0004],
              "u": [10, -10, 3.25], "e": [0.01, 0.00999, 0.0096]},
    "history": []
  })");
}

json small_history() {
  return json::parse(R"([
    {"iteration": 1, "evaluations": 4, "gbest": {"kp": 500.5, "ki": 70000, "kd": 3},
     "gbest_cost": 0.0021, "gbest_status": "ok", "best_cost": 0.0021, "mean_cost": 0.5,
     "failed": 0, "diversity": 0.25},
    {"iteration": 2, "evaluations": 8, "gbest": {"kp": 450.25, "ki": 80000, "kd": 2.5},
     "gbest_cost": 0.0019, "gbest_status": "ok", "best_cost": 0.0019, "mean_cost": null,
     "failed": 4, "diversity": 0.125}
  ])");
}

json default_spec() {
  return wire::to_json(wire::parse_job_spec(json::object()));
}

TEST(ExportFormats, FormatNamesAndMediaTypes) {
  EXPECT_EQ(wire::export_format_from_string("csv"), ExportFormat::csv);
  EXPECT_EQ(wire::export_format_from_string("c"), ExportFormat::c_header);
  EXPECT_EQ(wire::export_format_from_string("st"), ExportFormat::structured_text);
  EXPECT_EQ(wire::export_format_from_string("json"), ExportFormat::json);
  EXPECT_EQ(wire::export_format_from_string("CSV"), std::nullopt);
  EXPECT_EQ(wire::export_format_from_string(""), std::nullopt);
  EXPECT_EQ(wire::export_media_type(ExportFormat::csv), "text/csv; charset=utf-8");
  EXPECT_EQ(wire::export_media_type(ExportFormat::c_header), "text/x-c; charset=utf-8");
  EXPECT_EQ(wire::export_media_type(ExportFormat::structured_text), "text/plain; charset=utf-8");
  EXPECT_EQ(wire::export_media_type(ExportFormat::json), "application/json");
}

TEST(ExportFormats, NumbersAreShortestRoundTripAndLiteralsHaveAPoint) {
  EXPECT_EQ(wire::shortest_number(0.001), "0.001");
  EXPECT_EQ(wire::shortest_number(1e-05), "1e-05");
  EXPECT_EQ(wire::shortest_number(10.0), "10.0");
  EXPECT_EQ(wire::shortest_number(0.0004), "0.0004");
  EXPECT_EQ(wire::shortest_number(-2.5), "-2.5");
  EXPECT_EQ(wire::shortest_number(0.1 + 0.2), "0.30000000000000004");
  EXPECT_EQ(wire::real_literal(10.0), "10.0");
  EXPECT_EQ(wire::real_literal(1e-05), "1.0E-05");
  EXPECT_EQ(wire::real_literal(1.5e+20), "1.5E+20");
  EXPECT_EQ(wire::real_literal(409.3323), "409.3323");
  EXPECT_EQ(wire::real_literal(-0.0), "-0.0");
  // Every double reads back exactly.
  for (const double v : {1.0 / 3.0, 6.02214076e23, 4.9e-324, 89858.91234567891}) {
    EXPECT_EQ(std::strtod(wire::shortest_number(v).c_str(), nullptr), v);
    EXPECT_EQ(std::strtod(wire::real_literal(v).c_str(), nullptr), v);
  }
  EXPECT_THROW((void)wire::shortest_number(std::numeric_limits<double>::infinity()),
               std::invalid_argument);
  EXPECT_THROW((void)wire::shortest_number(std::nan("")), std::invalid_argument);
}

TEST(ExportFormats, TraceCsv) {
  EXPECT_EQ(wire::trace_csv(small_result()),
            "t,x_r,x_p,e,u\n"
            "0,0.01,0,0.01,10\n"
            "0.001,0.01,1e-05,0.00999,-10\n"
            "0.002,0.01,0.0004,0.0096,3.25\n");
  json empty = small_result();
  for (const char* c : {"t", "x_r", "x_p", "u", "e"}) empty["trace"][c] = json::array();
  EXPECT_EQ(wire::trace_csv(empty), "t,x_r,x_p,e,u\n");
}

TEST(ExportFormats, TraceCsvRefusesABrokenTrace) {
  json r = small_result();
  r["trace"]["u"].erase(0);
  EXPECT_THROW((void)wire::trace_csv(r), std::invalid_argument);
  r.erase("trace");
  try {
    (void)wire::trace_csv(r);
    FAIL() << "no trace accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("\"trace\""), std::string::npos) << e.what();
  }
}

TEST(ExportFormats, HistoryCsvInTheSpecsParameterOrder) {
  EXPECT_EQ(wire::history_csv(small_history(), {"kp", "ki", "kd"}),
            "iteration,evaluations,gbest_cost,gbest_status,best_cost,mean_cost,failed,diversity,"
            "gbest_kp,gbest_ki,gbest_kd\n"
            "1,4,0.0021,ok,0.0021,0.5,0,0.25,500.5,70000,3\n"
            "2,8,0.0019,ok,0.0019,,4,0.125,450.25,80000,2.5\n");
  // Without an order: the gbest's keys in their (sorted) order.
  EXPECT_EQ(wire::history_csv(small_history()),
            "iteration,evaluations,gbest_cost,gbest_status,best_cost,mean_cost,failed,diversity,"
            "gbest_kd,gbest_ki,gbest_kp\n"
            "1,4,0.0021,ok,0.0021,0.5,0,0.25,3,70000,500.5\n"
            "2,8,0.0019,ok,0.0019,,4,0.125,2.5,80000,450.25\n");
  EXPECT_EQ(wire::history_csv(json::array(), {"kp"}),
            "iteration,evaluations,gbest_cost,gbest_status,best_cost,mean_cost,failed,diversity,"
            "gbest_kp\n");
  EXPECT_THROW((void)wire::history_csv(small_history(), {"lambda"}), std::invalid_argument);
  EXPECT_THROW((void)wire::history_csv(json::object()), std::invalid_argument);
}

TEST(ExportFormats, GainsAsACHeader) {
  EXPECT_EQ(wire::gains_c_header(small_result(), default_spec(), {"job-3", "rig 3 */ valve"}),
            "/*\n"
            " * ehatune gains of job-3 \"rig 3 _/ valve\"\n"
            " * controller smc_pid, cost 0.0017420031\n"
            " * SMC: s = KP e + KI z + KD e', u = u_eq + LAMBDA s + K_S tanh(s'/PHI)\n"
            " */\n"
            "#ifndef EHATUNE_GAINS_JOB_3_H\n"
            "#define EHATUNE_GAINS_JOB_3_H\n"
            "\n"
            "#define EHATUNE_CONTROLLER_SMC_PID 1\n"
            "#define EHATUNE_KP 409.3323 /* V/m: proportional gain (parallel form) */\n"
            "#define EHATUNE_KI 89858.9 /* V/(m s): integral gain (parallel form) */\n"
            "#define EHATUNE_KD 2.301928 /* V s/m: derivative gain (parallel form) */\n"
            "#define EHATUNE_TI 0.004555 /* s: integral time (standard form, ki = kp/ti) */\n"
            "#define EHATUNE_TD 0.005624 /* s: derivative time (standard form, kd = kp td) */\n"
            "#define EHATUNE_LAMBDA 10.0 /* 1/s: SMC switching gain on s (u_sw = lambda s + k_s "
            "tanh(s'/phi)) */\n"
            "#define EHATUNE_K_S 10.0 /* V: SMC switching amplitude */\n"
            "#define EHATUNE_PHI 15.0 /* 1/s: SMC boundary layer on s' */\n"
            "#define EHATUNE_CONTROL_PERIOD 0.001 /* s: sample period T_c the gains were tuned at "
            "*/\n"
            "#define EHATUNE_U_MAX 10.0 /* V: command rail: saturate u to [-U_MAX, U_MAX] */\n"
            "\n"
            "#endif /* EHATUNE_GAINS_JOB_3_H */\n");
}

TEST(ExportFormats, GainsAsStructuredText) {
  json pid = small_result();
  pid["gains"] = json::parse(R"({"controller": "pid", "kp": 1028.148, "ki": 0, "kd": 3.8766,
      "lambda": 10, "k_s": 10, "phi": 15, "standard": {"kp": 1028.148, "ti": null, "td": 0.00377}})");
  EXPECT_EQ(wire::gains_structured_text(pid, default_spec(), {"job-12", ""}),
            "(* ehatune gains of job-12 *)\n"
            "(* controller pid, cost 0.0017420031 *)\n"
            "(* PID: u = KP e + KI z + KD e', z += CONTROL_PERIOD e *)\n"
            "VAR_GLOBAL CONSTANT\n"
            "    EHATUNE_KP : LREAL := 1028.148; (* V/m: proportional gain (parallel form) *)\n"
            "    EHATUNE_KI : LREAL := 0.0; (* V/(m s): integral gain (parallel form) *)\n"
            "    EHATUNE_KD : LREAL := 3.8766; (* V s/m: derivative gain (parallel form) *)\n"
            "    (* EHATUNE_TI undefined: no integral action *)\n"
            "    EHATUNE_TD : LREAL := 0.00377; (* s: derivative time (standard form, kd = kp td) "
            "*)\n"
            "    EHATUNE_LAMBDA : LREAL := 10.0; (* 1/s: SMC switching gain on s (u_sw = lambda s "
            "+ k_s tanh(s'/phi)) *)\n"
            "    EHATUNE_K_S : LREAL := 10.0; (* V: SMC switching amplitude *)\n"
            "    EHATUNE_PHI : LREAL := 15.0; (* 1/s: SMC boundary layer on s' *)\n"
            "    EHATUNE_CONTROL_PERIOD : LREAL := 0.001; (* s: sample period T_c the gains were "
            "tuned at *)\n"
            "    EHATUNE_U_MAX : LREAL := 10.0; (* V: command rail: saturate u to [-U_MAX, U_MAX] "
            "*)\n"
            "END_VAR\n");
}

TEST(ExportFormats, GainsExportsNameWhatIsMissing) {
  json r = small_result();
  r["gains"].erase("kd");
  try {
    (void)wire::gains_c_header(r, default_spec(), {"job-1", ""});
    FAIL() << "gains without kd accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("result/gains has no \"kd\""), std::string::npos)
        << e.what();
  }
  json spec = default_spec();
  spec["simulation"].erase("control_period");
  EXPECT_THROW((void)wire::gains_structured_text(small_result(), spec, {"job-1", ""}),
               std::invalid_argument);
}

}  // namespace
}  // namespace ehatune::test
