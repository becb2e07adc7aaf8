#pragma once
// The JSON views of jobs the API answers with: a job's record as the wire's job and progress
// documents (ehatune/wire/documents.hpp writes them, and reads them back).

#include <nlohmann/json.hpp>

#include "ehatune/server/job_record.hpp"
#include "ehatune/wire/documents.hpp"

namespace ehatune::server::detail {

/// `/v1/jobs/<id>` and its sub-resources.
[[nodiscard]] nlohmann::json job_links(const std::string& id);

/// The job's progress at `now`: fraction, elapsed seconds, ETA from its running time.
[[nodiscard]] wire::doc::JobProgressInfo progress_document(const JobSummary& job, TimePoint now);
/// `{iteration, iterations, evaluations, fraction, elapsed_seconds, eta_seconds}` at `now`.
[[nodiscard]] nlohmann::json progress_to_json(const JobSummary& job, TimePoint now);

/// The job as the job document's values (the spec only when `with_spec`).
[[nodiscard]] wire::doc::JobInfo job_document(const JobSummary& job, bool with_spec, TimePoint now);

/// A job: id, name, status, progress, best, timestamps, stop reason, error, links; with the
/// normalised spec when `with_spec` (the list leaves it out).
[[nodiscard]] nlohmann::json job_to_json(const JobSummary& job, bool with_spec, TimePoint now);

}  // namespace ehatune::server::detail
