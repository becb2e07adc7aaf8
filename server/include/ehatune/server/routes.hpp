#pragma once
/// @file routes.hpp
/// The route table: every operation the HTTP API serves, in one place. The server registers
/// exactly these (and answers 405 with an Allow header for other methods on their paths); the
/// OpenAPI document describes exactly these, which a test checks.

#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace ehatune::server {

enum class Operation {
  create_job,
  list_jobs,
  get_job,
  cancel_job,
  job_history,
  job_result,
  job_events,
  simulate,
  ziegler_nichols,
  healthz,
  readyz,
  metrics,
  openapi,
  default_spec,
  dashboard,  ///< the page at `/`; its assets under `/ui/` are served with it
};

struct Route {
  std::string_view method;  ///< "GET", "POST", "DELETE"
  std::string_view path;    ///< OpenAPI form: "/v1/jobs/{id}"
  Operation operation;
  std::string_view operation_id;  ///< the OpenAPI operationId
};

/// Every route, in documentation order.
[[nodiscard]] std::span<const Route> routes();

/// The distinct paths of routes(), in order of first appearance.
[[nodiscard]] std::vector<std::string> route_paths();

/// Methods registered on `path` (OpenAPI form), in table order.
[[nodiscard]] std::vector<std::string> allowed_methods(std::string_view path);

/// The regular expression cpp-httplib matches for a path: each `{name}` becomes `([^/]+)`.
[[nodiscard]] std::string path_pattern(std::string_view path);

/// The dashboard's static assets (scripts, styles, Chart.js) live under this prefix; they are
/// served with the `dashboard` route and counted in metrics and logs as kUiAssetRoute.
inline constexpr std::string_view kUiAssetPrefix = "/ui/";
inline constexpr std::string_view kUiAssetRoute = "/ui/{asset}";

/// The route path (OpenAPI form) a request path matches (kUiAssetRoute for the dashboard's
/// assets), or empty.
[[nodiscard]] std::string match_route_path(std::string_view request_path);

}  // namespace ehatune::server
