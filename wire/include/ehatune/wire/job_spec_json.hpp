#pragma once
/// @file job_spec_json.hpp
/// The JSON job spec: one document says everything a simulation or tuning job needs. Its defaults
/// are the paper scenario, so `{}` is a valid spec. Parsing validates everything (unknown keys,
/// types, finiteness, ranges, consistency, budget limits) and throws SpecError naming the JSON
/// path; it never falls back to a silent default.

#include <nlohmann/json.hpp>
#include <string_view>

#include "ehatune/core/job.hpp"
#include "ehatune/wire/json_text.hpp"
#include "ehatune/wire/spec_error.hpp"

namespace ehatune::wire {

/// Parses and validates a spec document. Throws SpecError.
[[nodiscard]] JobSpec parse_job_spec(const nlohmann::json& document, const JobLimits& limits = {});

/// Parses text (throws SpecError code "malformed_json" with the byte position on a syntax error),
/// then parse_job_spec. Nesting deeper than 64 levels is rejected before it is built.
[[nodiscard]] JobSpec parse_job_spec_text(std::string_view text, const JobLimits& limits = {});

// parse_json_text (the same depth limit and error mapping, without interpreting the document):
// ehatune/wire/json_text.hpp, included above.

/// The normalised spec: every field, defaults filled in. parse_job_spec(to_json(s)) == s.
[[nodiscard]] nlohmann::json to_json(const JobSpec& spec);

/// Checks a spec built in code against the same rules (throws SpecError).
void validate(const JobSpec& spec, const JobLimits& limits = {});

}  // namespace ehatune::wire
