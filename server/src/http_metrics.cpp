#include "ehatune/server/http_metrics.hpp"

#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

namespace ehatune::server {

namespace {

/// A label value with `\`, `"` and newlines escaped.
std::string label(const std::string& value) {
  std::string out;
  for (char c : value) {
    if (c == '\\' || c == '"') {
      out += '\\';
      out += c;
    } else if (c == '\n') {
      out += "\\n";
    } else {
      out += c;
    }
  }
  return out;
}

/// Shortest text that reads back as `v`: "0.05" (not "0.050000000000000003"), "1" (not "1.0").
std::string number(double v) {
  if (v == std::floor(v) && std::abs(v) < 1e15) return std::to_string(static_cast<long long>(v));
  return nlohmann::json(v).dump();
}

void header(std::ostringstream& out, const char* name, const char* type, const char* help) {
  out << "# HELP " << name << ' ' << help << '\n' << "# TYPE " << name << ' ' << type << '\n';
}

}  // namespace

void HttpMetrics::observe(const std::string& method, const std::string& route, int status,
                          double seconds) {
  const std::lock_guard lock(mutex_);
  ++requests_[{method, route, status}];
  Histogram& h = latency_[route];
  for (std::size_t i = 0; i < kBuckets.size(); ++i) {
    if (seconds <= kBuckets[i]) {
      ++h.buckets[i];
      break;
    }
  }
  ++h.count;
  h.sum += seconds;
}

std::string HttpMetrics::render() const {
  const std::lock_guard lock(mutex_);
  std::ostringstream out;
  header(out, "ehatune_http_requests_total", "counter", "HTTP requests answered.");
  for (const auto& [key, count] : requests_) {
    const auto& [method, route, status] = key;
    out << "ehatune_http_requests_total{method=\"" << label(method) << "\",route=\"" << label(route)
        << "\",status=\"" << status << "\"} " << count << '\n';
  }
  header(out, "ehatune_http_request_duration_seconds", "histogram",
         "Time from the request's headers to the end of its answer.");
  for (const auto& [route, h] : latency_) {
    const std::string r = label(route);
    std::uint64_t cumulative = 0;
    for (std::size_t i = 0; i < kBuckets.size(); ++i) {
      cumulative += h.buckets[i];
      out << "ehatune_http_request_duration_seconds_bucket{route=\"" << r << "\",le=\""
          << number(kBuckets[i]) << "\"} " << cumulative << '\n';
    }
    out << "ehatune_http_request_duration_seconds_bucket{route=\"" << r << "\",le=\"+Inf\"} "
        << h.count << '\n';
    out << "ehatune_http_request_duration_seconds_sum{route=\"" << r << "\"} " << number(h.sum)
        << '\n';
    out << "ehatune_http_request_duration_seconds_count{route=\"" << r << "\"} " << h.count << '\n';
  }
  return out.str();
}

std::string render_job_metrics(const ManagerStats& stats) {
  std::ostringstream out;
  header(out, "ehatune_jobs", "gauge", "Jobs by status.");
  for (JobStatus s : kJobStatuses) {
    out << "ehatune_jobs{status=\"" << to_string(s) << "\"} " << stats.jobs.of(s) << '\n';
  }
  header(out, "ehatune_queue_depth", "gauge", "Jobs waiting for a runner.");
  out << "ehatune_queue_depth " << stats.queue_depth << '\n';
  header(out, "ehatune_running_jobs", "gauge", "Jobs being run.");
  out << "ehatune_running_jobs " << stats.running << '\n';
  header(out, "ehatune_accepting_jobs", "gauge", "1 while new jobs are accepted.");
  out << "ehatune_accepting_jobs " << (stats.accepting ? 1 : 0) << '\n';
  header(out, "ehatune_evaluations_total", "counter", "Candidate simulations run by jobs.");
  out << "ehatune_evaluations_total " << stats.evaluations_total << '\n';
  header(out, "ehatune_plant_steps_total", "counter",
         "RK4 plant steps simulated by jobs and synchronous requests.");
  out << "ehatune_plant_steps_total " << stats.plant_steps_total << '\n';
  header(out, "ehatune_store_writable", "gauge", "1 while the job store takes writes.");
  out << "ehatune_store_writable " << (stats.store.writable ? 1 : 0) << '\n';
  header(out, "ehatune_store_refused_writes_total", "counter",
         "Writes the job store refused (full, read-only, ...).");
  out << "ehatune_store_refused_writes_total " << stats.store.failed_writes << '\n';
  header(out, "ehatune_jobs_waiting_for_store", "gauge",
         "Running jobs parked by a refused write until the store takes writes again.");
  out << "ehatune_jobs_waiting_for_store " << stats.waiting_for_store << '\n';
  if (!stats.replica_id.empty()) {
    // Replicas sharing a PostgreSQL store (job_leases.hpp).
    header(out, "ehatune_replica_info", "gauge", "This replica's id (the owner of its leases).");
    out << "ehatune_replica_info{replica=\"" << label(stats.replica_id) << "\"} 1\n";
    header(out, "ehatune_leases_held", "gauge", "Jobs whose lease this replica holds.");
    out << "ehatune_leases_held " << stats.leases_held << '\n';
    header(out, "ehatune_lease_renewals_total", "counter", "Leases this replica renewed.");
    out << "ehatune_lease_renewals_total " << stats.lease_renewals << '\n';
  }
  return out.str();
}

}  // namespace ehatune::server
