#pragma once
// The JSON views of jobs the API answers with.

#include <nlohmann/json.hpp>

#include "ehatune/server/job_record.hpp"

namespace ehatune::server::detail {

/// `/v1/jobs/<id>` and its sub-resources.
[[nodiscard]] nlohmann::json job_links(const std::string& id);

/// `{iteration, iterations, evaluations, fraction, elapsed_seconds, eta_seconds}` at `now`.
[[nodiscard]] nlohmann::json progress_to_json(const JobSummary& job, TimePoint now);

/// A job: id, name, status, progress, best, timestamps, stop reason, error, links; with the
/// normalised spec when `with_spec` (the list leaves it out).
[[nodiscard]] nlohmann::json job_to_json(const JobSummary& job, bool with_spec, TimePoint now);

}  // namespace ehatune::server::detail
