#pragma once
// The inputs of an identification job from the command line: `--data FILE.csv` (tune, submit)
// fills the spec's `data`; `submit --plant-from JOB_ID` copies a finished job's fitted `plant`
// (its result's "plant", read raw through the client) into the spec.

#include <iosfwd>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "arguments.hpp"
#include "ehatune/client/client.hpp"
#include "ehatune/core/job.hpp"

namespace ehatune::cli {

/// A CSV of measured samples with a header: `t,u,x_p` (open loop, the command [V]) or
/// `t,x_r,x_p` (closed loop, the reference [m]), columns in any order, one sample a line, numbers
/// in C syntax; empty lines and a trailing newline are ignored. Returns the spec's `data` object
/// `{"t": [...], "u"|"x_r": [...], "x_p": [...]}`. Throws UsageError naming `FILE:LINE`.
[[nodiscard]] nlohmann::json read_data_csv(const std::string& path);

/// With `--data FILE`, sets `spec["data"]` from the CSV (replacing any `data` the spec had).
/// Throws UsageError (CSV) or wire::SpecError (a spec that is not an object).
void apply_data_option(const Arguments& a, nlohmann::json& spec);

/// With `--plant-from JOB_ID`, sets `spec["plant"]` to that finished job's result "plant".
/// Returns the exit code when it cannot (the client's error, or a result without a plant: 2).
[[nodiscard]] std::optional<int> apply_plant_from(const Arguments& a, const client::Client& c,
                                                  nlohmann::json& spec, std::ostream& err);

/// The spec of SPEC.json (`-`: stdin) with --data applied, parsed and validated.
[[nodiscard]] JobSpec read_spec_with_data(const Arguments& a);

}  // namespace ehatune::cli
