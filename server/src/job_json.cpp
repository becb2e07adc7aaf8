#include "job_json.hpp"

#include <algorithm>

#include "timestamp.hpp"

namespace ehatune::server::detail {

using nlohmann::json;

namespace {
json optional_time(const std::optional<TimePoint>& t) {
  return t ? json(format_timestamp(*t)) : json(nullptr);
}
double seconds_between(TimePoint from, TimePoint to) {
  return std::max(0.0, std::chrono::duration<double>(to - from).count());
}
}  // namespace

json job_links(const std::string& id) {
  const std::string self = "/v1/jobs/" + id;
  return json{{"self", self},
              {"history", self + "/history"},
              {"result", self + "/result"},
              {"events", self + "/events"}};
}

json progress_to_json(const JobSummary& job, TimePoint now) {
  const JobProgress& p = job.progress;
  const bool finished = is_finished(job.status);
  double fraction =
      p.iterations > 0 ? static_cast<double>(p.iteration) / static_cast<double>(p.iterations) : 0.0;
  // A job that ended on its own (all iterations, stall rule, time budget) is complete.
  if (job.status == JobStatus::succeeded || (job.status == JobStatus::failed && job.stop_reason)) {
    fraction = 1.0;
  }
  json elapsed = nullptr;
  if (job.started_at) {
    elapsed =
        seconds_between(*job.started_at, finished && job.finished_at ? *job.finished_at : now);
  }
  json eta = nullptr;
  if (finished) {
    eta = 0.0;
  } else if (job.status == JobStatus::running && p.iteration > 0 && elapsed.is_number()) {
    // The running time per iteration (a restart's downtime left out), else the wall time.
    const double ran = job.run_seconds > 0.0 ? job.run_seconds : elapsed.get<double>();
    const double per_iteration = ran / static_cast<double>(p.iteration);
    eta = per_iteration * static_cast<double>(p.iterations - std::min(p.iteration, p.iterations));
  }
  return json{{"iteration", p.iteration},     {"iterations", p.iterations},
              {"evaluations", p.evaluations}, {"fraction", fraction},
              {"elapsed_seconds", elapsed},   {"eta_seconds", eta}};
}

json job_to_json(const JobSummary& job, bool with_spec, TimePoint now) {
  json out{
      {"id", job.id},
      {"name", job.name},
      {"status", to_string(job.status)},
      {"progress", progress_to_json(job, now)},
      {"best", nullptr},
      {"created_at", format_timestamp(job.created_at)},
      {"started_at", optional_time(job.started_at)},
      {"finished_at", optional_time(job.finished_at)},
      {"stop_reason", job.stop_reason ? json(*job.stop_reason) : json(nullptr)},
      {"cancel_requested", job.cancel_requested},
      {"error", nullptr},
      {"has_result", job.has_result},
      {"links", job_links(job.id)},
  };
  if (job.best) {
    out["best"] =
        json{{"cost", job.best->cost}, {"status", job.best->status}, {"gains", job.best->gains}};
  }
  if (job.error) out["error"] = json{{"code", job.error->code}, {"message", job.error->message}};
  if (with_spec) out["spec"] = job.spec;
  return out;
}

}  // namespace ehatune::server::detail
