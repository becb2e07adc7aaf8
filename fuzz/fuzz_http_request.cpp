// libFuzzer target: the HTTP request path of the service, driven in process. The handlers the
// service registers (server/src/api.hpp, over a job manager on the in-memory store, as `Service`
// builds them) get a request built from the input:
//   byte 0          which route (routes(), in order; the event stream is left out: it streams)
//   line 1          the {id} of the path (job-1 when empty)
//   line 2          the query string (name=value&...)
//   lines 3 .. ""   headers ("Name: value")
//   the rest        the body (for POST routes)
// Each must end as the service ends a request: an answer (a status in 100-599, a JSON body when
// it says application/json), or an ApiError / SpecError / StoreError the service turns into the
// JSON error shape. Any other exception, a crash, a leak or undefined behaviour is a bug. Jobs
// are kept tiny by the job limits, so the ones that get submitted finish within milliseconds.

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <regex>
#include <sstream>
#include <string>

#include "api.hpp"
#include "ehatune/server/job_store.hpp"
#include "ehatune/server/routes.hpp"
#include "ehatune/server/store_error.hpp"
#include "ehatune/wire/spec_error.hpp"

namespace {

using namespace ehatune;
using namespace ehatune::server;

struct Harness {
  ServerConfig config = [] {
    ServerConfig c;
    c.threads = 1;
    c.max_running_jobs = 1;
    c.queue_limit = 4;
    c.limits.max_particles = 4;
    c.limits.max_iterations = 3;
    c.limits.max_plant_steps_per_job = 2e5;
    c.sync_max_plant_steps = 2e4;
    return c;
  }();
  HttpMetrics metrics;
  JobManager jobs{ManagerOptions{1, 1, 4, {}}, make_memory_job_store()};
  SyncRunner sync{1, 2};
  std::atomic<std::uint64_t> sync_plant_steps{0};
  CancelToken sync_cancel;
  std::atomic<std::size_t> open_streams{0};
  server::detail::Api api{server::detail::ApiContext{&config, &jobs, &sync, &metrics, sync_cancel,
                                                     &sync_plant_steps, [] { return false; },
                                                     &open_streams, [] { return std::string(); }}};
};

Harness& harness() {
  static Harness* h = new Harness();  // lives for the process: the runners keep running
  return *h;
}

std::string next_line(std::istringstream& in) {
  std::string line;
  std::getline(in, line);
  if (!line.empty() && line.back() == '\r') line.pop_back();
  return line;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const auto all = routes();
  const Route& route = all[data[0] % all.size()];
  if (route.operation == Operation::job_events) return 0;
  Harness& h = harness();

  std::istringstream in(std::string(reinterpret_cast<const char*>(data) + 1, size - 1));
  std::string id = next_line(in);
  if (id.empty()) id = "job-1";
  const std::string query = next_line(in);

  httplib::Request req;
  req.method = std::string(route.method);
  req.path = std::string(route.path);
  if (const auto at = req.path.find("{id}"); at != std::string::npos) {
    // The path cpp-httplib would have matched: one segment.
    for (char& ch : id)
      if (ch == '/' || ch == '?' || ch == '#') ch = '_';
    req.path.replace(at, 4, id);
  } else if (route.operation == Operation::dashboard) {
    req.path = "/";
  }
  std::regex_match(req.path, req.matches, std::regex(path_pattern(route.path)));
  std::istringstream q(query);
  for (std::string pair; std::getline(q, pair, '&');) {
    const auto eq = pair.find('=');
    req.params.emplace(pair.substr(0, eq), eq == std::string::npos ? "" : pair.substr(eq + 1));
  }
  for (std::string line = next_line(in); !line.empty() && in; line = next_line(in)) {
    const auto colon = line.find(':');
    if (colon == std::string::npos) continue;
    const auto value = line.find_first_not_of(' ', colon + 1);
    req.headers.emplace(line.substr(0, colon),
                        value == std::string::npos ? "" : line.substr(value));
  }
  const std::string body(std::istreambuf_iterator<char>(in), {});
  req.body = body;
  const httplib::ContentReader reader(
      [&body](const httplib::ContentReceiver& receive) {
        return body.empty() || receive(body.data(), body.size());
      },
      [](const httplib::MultipartContentHeader&, const httplib::ContentReceiver&) {
        return false;
      });

  httplib::Response res;
  try {
    switch (route.operation) {
      case Operation::create_job:
        h.api.create_job(req, res, reader);
        break;
      case Operation::list_jobs:
        h.api.list_jobs(req, res);
        break;
      case Operation::get_job:
        h.api.get_job(req, res);
        break;
      case Operation::cancel_job:
        h.api.cancel_job(req, res);
        break;
      case Operation::job_history:
        h.api.job_history(req, res);
        break;
      case Operation::job_result:
        h.api.job_result(req, res);
        break;
      case Operation::job_events:
        return 0;
      case Operation::simulate:
        h.api.simulate(req, res, reader);
        break;
      case Operation::ziegler_nichols:
        h.api.ziegler_nichols(req, res, reader);
        break;
      case Operation::healthz:
        h.api.healthz(req, res);
        break;
      case Operation::readyz:
        h.api.readyz(req, res);
        break;
      case Operation::metrics:
        h.api.metrics(req, res);
        break;
      case Operation::openapi:
        h.api.openapi(req, res);
        break;
      case Operation::default_spec:
        h.api.default_spec(req, res);
        break;
      case Operation::dashboard:
        h.api.dashboard(req, res);
        break;
    }
  } catch (const server::detail::ApiError&) {
    return 0;  // a 4xx/5xx JSON error (service.cpp: guarded)
  } catch (const wire::SpecError&) {
    return 0;  // a 400 naming the JSON path
  } catch (const StoreError&) {
    return 0;  // a 503 store_unavailable
  }
  if (res.status < 100 || res.status > 599) std::abort();
  if (res.get_header_value("Content-Type").starts_with("application/json") && !res.body.empty() &&
      !nlohmann::json::accept(res.body)) {
    std::abort();  // says JSON, is not
  }
  return 0;
}
