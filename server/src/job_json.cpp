// A job's record as the wire's job and progress documents (wire/documents: the writers and the
// readers beside them). What is left here is what only the service knows: the fraction of a job
// that ended on its own, elapsed time and the ETA from the job's running time.

#include "job_json.hpp"

#include <algorithm>

#include "ehatune/wire/documents.hpp"
#include "timestamp.hpp"

namespace ehatune::server::detail {

using nlohmann::json;
namespace doc = wire::doc;

namespace {
std::optional<std::string> optional_time(const std::optional<TimePoint>& t) {
  return t ? std::optional<std::string>(format_timestamp(*t)) : std::nullopt;
}
double seconds_between(TimePoint from, TimePoint to) {
  return std::max(0.0, std::chrono::duration<double>(to - from).count());
}
// JobStatus and doc::JobState are both numbered by wire::kJobStatusNames.
doc::JobState state_of(JobStatus status) {
  return *doc::job_state_from_string(to_string(status));
}
}  // namespace

json job_links(const std::string& id) {
  return doc::job_links(id);
}

doc::JobProgressInfo progress_document(const JobSummary& job, TimePoint now) {
  const JobProgress& p = job.progress;
  const bool finished = is_finished(job.status);
  doc::JobProgressInfo out;
  out.iteration = p.iteration;
  out.iterations = p.iterations;
  out.evaluations = p.evaluations;
  // A polishing job records the swarm's own iteration count as `iterations` (job_manager.cpp),
  // which its polish entries pass: that is its phase; the document keeps the PSO's budget.
  const json* tuner =
      job.spec.is_object() && job.spec.contains("tuner") ? &job.spec.at("tuner") : nullptr;
  if (job.status == JobStatus::running && p.iteration > p.iterations && tuner &&
      tuner->is_object() && tuner->contains("polish")) {
    out.phase = doc::Phase::polish;
    out.iterations = tuner->value("iterations", p.iterations);
  }
  out.fraction =
      out.iterations > 0
          ? std::min(1.0, static_cast<double>(p.iteration) / static_cast<double>(out.iterations))
          : 0.0;
  // A job that ended on its own (all iterations, stall rule, time budget) is complete.
  if (job.status == JobStatus::succeeded || (job.status == JobStatus::failed && job.stop_reason)) {
    out.fraction = 1.0;
  }
  if (job.started_at) {
    out.elapsed_seconds =
        seconds_between(*job.started_at, finished && job.finished_at ? *job.finished_at : now);
  }
  if (finished) {
    out.eta_seconds = 0.0;
  } else if (job.status == JobStatus::running && p.iteration > 0 && out.elapsed_seconds) {
    // The running time per iteration (a restart's downtime left out), else the wall time.
    const double ran = job.run_seconds > 0.0 ? job.run_seconds : *out.elapsed_seconds;
    const double per_iteration = ran / static_cast<double>(p.iteration);
    out.eta_seconds =
        per_iteration * static_cast<double>(p.iterations - std::min(p.iteration, p.iterations));
  }
  return out;
}

json progress_to_json(const JobSummary& job, TimePoint now) {
  return doc::to_json(progress_document(job, now));
}

doc::JobInfo job_document(const JobSummary& job, bool with_spec, TimePoint now) {
  doc::JobInfo out;
  out.id = job.id;
  out.name = job.name;
  out.status = state_of(job.status);
  out.progress = progress_document(job, now);
  if (job.best) {
    out.best_cost = job.best->cost;
    out.best_status = job.best->status;
    out.best_gains = job.best->gains;
  }
  out.created_at = format_timestamp(job.created_at);
  out.started_at = optional_time(job.started_at);
  out.finished_at = optional_time(job.finished_at);
  out.stop_reason = job.stop_reason;
  out.cancel_requested = job.cancel_requested;
  if (job.error) {
    out.error_code = job.error->code;
    out.error_message = job.error->message;
  }
  out.has_result = job.has_result;
  if (with_spec) out.spec = job.spec;
  return out;
}

json job_to_json(const JobSummary& job, bool with_spec, TimePoint now) {
  return doc::to_json(job_document(job, with_spec, now));
}

}  // namespace ehatune::server::detail
