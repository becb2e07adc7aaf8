#pragma once
/// @file export_formats.hpp
/// Text exports of what a job produced, for the tools a lab engineer pastes them into: the trace
/// and the PSO history as CSV (spreadsheets, MATLAB `readtable`, pandas), and the final gains as a
/// C header (a controller's firmware) and as an IEC 61131-3 Structured Text snippet (a PLC).
///
/// Every formatter reads the JSON documents the service and `ehatune tune` already produce (the
/// result of wire::to_json(TuningOutcome, JobSpec), its history entries, the normalised spec), so
/// the CLI and the server export exactly the same bytes. Numbers are written in their shortest
/// form that reads back as the same double (std::to_chars), so an export loses nothing. Lines end
/// in "\n"; a document that lacks a field a format needs throws std::invalid_argument naming it.

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

namespace ehatune::wire {

/// The export formats of `GET /v1/jobs/{id}/result?format=` and `.../history?format=`.
enum class ExportFormat { json, csv, c_header, structured_text };

/// "json", "csv", "c", "st" (the query parameter's values) -> the format; nullopt otherwise.
[[nodiscard]] std::optional<ExportFormat> export_format_from_string(std::string_view name);

/// The media type of an export: "text/csv; charset=utf-8", "text/x-c; charset=utf-8",
/// "text/plain; charset=utf-8", "application/json".
[[nodiscard]] std::string_view export_media_type(ExportFormat format);

/// The shortest decimal that reads back as `v`, as the API's JSON writes it (nlohmann::json):
/// e.g. "0.001", "0.0004", "1e-05", "409.3", "10.0".
/// Non-finite values are programming errors here (JSON has none): throws std::invalid_argument.
[[nodiscard]] std::string shortest_number(double v);

/// `v` as a real literal C and IEC 61131-3 both accept: the shortest round-trip digits with a
/// decimal point in the mantissa and an upper-case exponent, e.g. "10.0", "1.0E-05", "409.3323".
[[nodiscard]] std::string real_literal(double v);

/// The trace of a result (`result["trace"]`, columns t, x_r, x_p, u, e) as CSV:
/// `t,x_r,x_p,e,u` (s, m, m, m, V), one row per trace sample.
[[nodiscard]] std::string trace_csv(const nlohmann::json& result);

/// PSO history entries (the `history` array of a result or of `GET .../history`) as CSV:
/// `iteration,evaluations,gbest_cost,gbest_status,best_cost,mean_cost,failed,diversity` then one
/// `gbest_<name>` column per tuned parameter, in the order `parameters` gives (the spec's
/// `tuner.tune`); with `parameters` empty, the names of the first entry's gbest, in key order.
/// A null mean_cost (every particle failed) is an empty field.
[[nodiscard]] std::string history_csv(const nlohmann::json& history,
                                      const std::vector<std::string>& parameters = {});

/// What the gains exports say about where the gains come from.
struct GainsSource {
  std::string job_id;  ///< e.g. "job-3"; also names the header guard
  std::string name;    ///< the spec's name (may be empty)
};

/// The final gains of a result (`result["gains"]`, `result["cost"]`) with the spec's control
/// period and command rail (`spec["simulation"]["control_period"]`, `spec["plant"]["u_max"]`) as a
/// C header of `#define EHATUNE_*` double constants: KP, KI, KD (parallel form), TI, TD (standard
/// form; TI absent without integral action), LAMBDA, K_S, PHI (SMC), CONTROL_PERIOD, U_MAX and
/// CONTROLLER_<TYPE>.
[[nodiscard]] std::string gains_c_header(const nlohmann::json& result, const nlohmann::json& spec,
                                         const GainsSource& source);

/// The same constants as an IEC 61131-3 `VAR_GLOBAL CONSTANT` block of LREALs.
[[nodiscard]] std::string gains_structured_text(const nlohmann::json& result,
                                                const nlohmann::json& spec,
                                                const GainsSource& source);

}  // namespace ehatune::wire
