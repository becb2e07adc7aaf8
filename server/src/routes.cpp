#include "ehatune/server/routes.hpp"

#include <algorithm>
#include <array>
#include <regex>

namespace ehatune::server {

namespace {
constexpr std::array kRoutes{
    Route{"POST", "/v1/jobs", Operation::create_job, "createJob"},
    Route{"GET", "/v1/jobs", Operation::list_jobs, "listJobs"},
    Route{"GET", "/v1/jobs/{id}", Operation::get_job, "getJob"},
    Route{"DELETE", "/v1/jobs/{id}", Operation::cancel_job, "cancelJob"},
    Route{"GET", "/v1/jobs/{id}/history", Operation::job_history, "getJobHistory"},
    Route{"GET", "/v1/jobs/{id}/result", Operation::job_result, "getJobResult"},
    Route{"GET", "/v1/jobs/{id}/events", Operation::job_events, "streamJobEvents"},
    Route{"POST", "/v1/simulate", Operation::simulate, "simulate"},
    Route{"POST", "/v1/ziegler-nichols", Operation::ziegler_nichols, "zieglerNichols"},
    Route{"GET", "/healthz", Operation::healthz, "healthz"},
    Route{"GET", "/readyz", Operation::readyz, "readyz"},
    Route{"GET", "/metrics", Operation::metrics, "metrics"},
    Route{"GET", "/v1/openapi.json", Operation::openapi, "openapi"},
    Route{"GET", "/v1/spec/default", Operation::default_spec, "getDefaultSpec"},
    Route{"GET", "/", Operation::dashboard, "dashboard"},
};
}  // namespace

std::span<const Route> routes() {
  return kRoutes;
}

std::vector<std::string> route_paths() {
  std::vector<std::string> out;
  for (const Route& r : kRoutes) {
    if (std::find(out.begin(), out.end(), r.path) == out.end()) out.emplace_back(r.path);
  }
  return out;
}

std::vector<std::string> allowed_methods(std::string_view path) {
  std::vector<std::string> out;
  for (const Route& r : kRoutes) {
    if (r.path == path) out.emplace_back(r.method);
  }
  return out;
}

std::string path_pattern(std::string_view path) {
  std::string out;
  for (std::size_t i = 0; i < path.size(); ++i) {
    if (path[i] == '{') {
      i = path.find('}', i);
      out += "([^/]+)";
    } else if (path[i] == '.') {
      out += '\\';
      out += path[i];
    } else {
      out += path[i];
    }
  }
  return out;
}

std::string match_route_path(std::string_view request_path) {
  static const auto patterns = [] {
    std::vector<std::pair<std::string, std::regex>> out;
    for (const std::string& p : route_paths()) out.emplace_back(p, std::regex(path_pattern(p)));
    return out;
  }();
  const std::string path(request_path);
  if (path.starts_with(kUiAssetPrefix)) return std::string(kUiAssetRoute);  // served with `/`
  for (const auto& [route, pattern] : patterns) {
    if (std::regex_match(path, pattern)) return route;
  }
  return {};
}

}  // namespace ehatune::server
