#pragma once
/// @file http_metrics.hpp
/// Request counters and latency histograms, and the Prometheus text exposition of everything
/// /metrics reports.

#include <array>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <tuple>

#include "ehatune/server/job_manager.hpp"

namespace ehatune::server {

/// Thread-safe; one observe() per answered request.
class HttpMetrics {
 public:
  /// Upper bounds of the latency buckets [s] (+Inf is implied).
  static constexpr std::array kBuckets{0.001, 0.005, 0.01, 0.05, 0.1, 0.5, 1.0, 5.0, 30.0};

  /// `route` is the route path ("/v1/jobs/{id}") or "unmatched".
  void observe(const std::string& method, const std::string& route, int status, double seconds);

  /// `ehatune_http_requests_total{method,route,status}` and
  /// `ehatune_http_request_duration_seconds{route}` in the text exposition format.
  [[nodiscard]] std::string render() const;

 private:
  struct Histogram {
    std::array<std::uint64_t, kBuckets.size()> buckets{};  ///< non-cumulative
    std::uint64_t count = 0;
    double sum = 0.0;
  };
  mutable std::mutex mutex_;
  std::map<std::tuple<std::string, std::string, int>, std::uint64_t> requests_;
  std::map<std::string, Histogram> latency_;
};

/// The job gauges and counters of `stats` in the text exposition format: ehatune_jobs{status},
/// ehatune_queue_depth, ehatune_running_jobs, ehatune_accepting_jobs,
/// ehatune_evaluations_total, ehatune_plant_steps_total.
[[nodiscard]] std::string render_job_metrics(const ManagerStats& stats);

}  // namespace ehatune::server
