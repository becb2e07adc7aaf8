#pragma once
// The HTTP handlers: each reads and checks its request, calls the job manager or the synchronous
// runner, and writes JSON. They throw ApiError or wire::SpecError for bad requests; the service
// turns those (and anything unexpected) into the JSON error shape.

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <unordered_map>

#include "api_error.hpp"
#include "ehatune/core/cancel_token.hpp"
#include "ehatune/server/config.hpp"
#include "ehatune/server/http_metrics.hpp"
#include "ehatune/server/job_manager.hpp"
#include "ehatune/server/sync_runner.hpp"
// After Eigen (through the core headers): <resolv.h>, which httplib.h includes, defines `_res`,
// a name Eigen uses.
#include <httplib.h>

namespace ehatune::server::detail {

/// What the handlers work with; all owned by the service.
struct ApiContext {
  const ServerConfig* config = nullptr;
  JobManager* jobs = nullptr;
  SyncRunner* sync = nullptr;
  const HttpMetrics* metrics = nullptr;
  CancelToken sync_cancel;  ///< raised at shutdown
  std::atomic<std::uint64_t>* sync_plant_steps = nullptr;
  std::function<bool()> stopping;                    ///< the service is shutting down
  std::atomic<std::size_t>* open_streams = nullptr;  ///< event streams being served
  std::function<std::string()> front_metrics;        ///< the HTTP front's part of /metrics
};

class Api {
 public:
  explicit Api(ApiContext context) : c_(std::move(context)) {}

  void create_job(const httplib::Request& req, httplib::Response& res,
                  const httplib::ContentReader& body);
  void list_jobs(const httplib::Request& req, httplib::Response& res);
  void get_job(const httplib::Request& req, httplib::Response& res);
  void cancel_job(const httplib::Request& req, httplib::Response& res);
  void job_history(const httplib::Request& req, httplib::Response& res);
  void job_result(const httplib::Request& req, httplib::Response& res);
  void job_events(const httplib::Request& req, httplib::Response& res);
  void simulate(const httplib::Request& req, httplib::Response& res,
                const httplib::ContentReader& body);
  void ziegler_nichols(const httplib::Request& req, httplib::Response& res,
                       const httplib::ContentReader& body);
  void healthz(const httplib::Request& req, httplib::Response& res);
  void readyz(const httplib::Request& req, httplib::Response& res);
  void metrics(const httplib::Request& req, httplib::Response& res);
  void openapi(const httplib::Request& req, httplib::Response& res);
  /// The normalised default spec, what `ehatune spec` prints.
  void default_spec(const httplib::Request& req, httplib::Response& res);
  /// The dashboard's page (`/`) and assets (`/ui/...`), compiled in, with ETag revalidation.
  void dashboard(const httplib::Request& req, httplib::Response& res);

 private:
  /// The job named by the path, or ApiError 404.
  std::shared_ptr<const JobSummary> existing_job(const httplib::Request& req) const;

  /// A job's document (GET /v1/jobs/{id}) serialised once per version of the job (the
  /// summary the manager shares until the job changes), cut where the clock-derived
  /// progress.elapsed_seconds and progress.eta_seconds go.
  struct JobDocument {
    std::shared_ptr<const JobSummary> summary;  ///< the version it was made of
    std::string tag;                            ///< its weak ETag
    std::string head, middle, tail;             ///< head ELAPSED middle ETA tail
  };
  std::shared_ptr<const JobDocument> job_document(const std::shared_ptr<const JobSummary>& job);
  static constexpr std::size_t kDocumentCacheSize = 1024;
  std::mutex documents_mutex_;
  std::unordered_map<std::string, std::shared_ptr<const JobDocument>> documents_;
  /// The history page last made for a job (GET /v1/jobs/{id}/history?since=N as JSON), kept
  /// while the job's version, N and the entries recorded so far are those it was made of:
  /// pollers that are up to date ask for the same page until the next entry comes.
  struct HistoryPage {
    std::shared_ptr<const JobSummary> summary;  ///< the version it was made of
    std::size_t since = 0;
    std::optional<std::size_t> recorded;  ///< entries of the job running here then (none: finished)
    std::string body;
    std::string tag;  ///< its strong ETag
  };
  /// At most this many bytes of pages are kept (then they are dropped and made again).
  static constexpr std::size_t kPageCacheBytes = std::size_t{32} << 20;
  std::mutex pages_mutex_;
  std::unordered_map<std::string, std::shared_ptr<const HistoryPage>> pages_;
  std::size_t pages_bytes_ = 0;
  /// The page kept for `job` if it is still the page of (this version, since, recorded).
  std::shared_ptr<const HistoryPage> kept_page(const std::shared_ptr<const JobSummary>& job,
                                               std::size_t since,
                                               const std::optional<std::size_t>& recorded);
  /// Keeps `page` as its job's (within the cache's limits).
  void keep_page(const std::shared_ptr<const HistoryPage>& page);
  /// Reads a JSON body within the size limit (413), checks its media type (415).
  std::string json_body(const httplib::Request& req, httplib::Response& res,
                        const httplib::ContentReader& body) const;
  /// Runs synchronous work on the SyncRunner (429 when it is busy).
  nlohmann::json run_sync(SyncRunner::Work work) const;

  ApiContext c_;
};

/// Body bytes streamed by a content provider on this thread since the last reset (cpp-httplib
/// writes a streamed answer on the thread that logs it); the access log adds them.
std::size_t& streamed_bytes();

/// Sends `body` as JSON with `status`.
void send_json(httplib::Response& res, int status, const nlohmann::json& body);
/// Sends the error shape with the error's status and headers.
void send_error(httplib::Response& res, const ApiError& error);

}  // namespace ehatune::server::detail
