#include "api.hpp"

#include <algorithm>
#include <charconv>
#include <future>
#include <set>

#include "ehatune/server/openapi.hpp"
#include "ehatune/server/routes.hpp"
#include "ehatune/wire/export_formats.hpp"
#include "ehatune/wire/job_spec_json.hpp"
#include "ehatune/wire/result_json.hpp"
#include "job_json.hpp"
#include "ui_assets.hpp"

// xxHash (Debian: libxxhash-dev), header-only: the ETags of history and result documents.
#define XXH_INLINE_ALL
#include <xxhash.h>

namespace ehatune::server::detail {

using nlohmann::json;

namespace {

TimePoint now() {
  return std::chrono::system_clock::now();
}

constexpr std::size_t kMaxPageSize = 100;
constexpr std::size_t kMaxIdempotencyKey = 255;
/// A chunked body over the size limit is read and discarded up to this size, then cut off.
constexpr std::size_t kMaxDrainedBody = std::size_t{64} << 20;
/// How long an event stream waits for news before it looks again (and a shutdown is noticed).
constexpr std::chrono::milliseconds kStreamPoll{250};
/// An event stream with no news sends a comment this often, so proxies keep it open.
constexpr std::chrono::seconds kStreamHeartbeat{15};

/// Rejects query parameters other than `known`.
void only_params(const httplib::Request& req, std::initializer_list<std::string_view> known) {
  for (const auto& [name, value] : req.params) {
    if (std::find(known.begin(), known.end(), name) == known.end()) {
      std::string list;
      for (std::string_view k : known) list += (list.empty() ? "" : ", ") + std::string(k);
      throw ApiError(400, "unknown_parameter",
                     "unknown query parameter \"" + name + "\"" +
                         (list.empty() ? std::string(" (this endpoint takes none)")
                                       : " (known: " + list + ")"),
                     "query:" + name);
    }
  }
}

/// A non-negative integer query parameter in [lo, hi], `fallback` when absent.
std::size_t count_param(const httplib::Request& req, const std::string& name, std::size_t fallback,
                        std::size_t lo, std::size_t hi) {
  if (!req.has_param(name)) return fallback;
  const std::string text = req.get_param_value(name);
  std::size_t v = 0;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (text.empty() || ec != std::errc() || ptr != text.data() + text.size() || v < lo || v > hi) {
    throw ApiError(400, "invalid_parameter",
                   "query parameter \"" + name + "\" must be an integer in [" + std::to_string(lo) +
                       ", " + std::to_string(hi) + "], got \"" + text + "\"",
                   "query:" + name);
  }
  return v;
}

/// The media type of a Content-Type value, lower case, without parameters.
std::string media_type(const std::string& content_type) {
  std::string type = content_type.substr(0, content_type.find(';'));
  type.erase(0, type.find_first_not_of(" \t"));
  type.erase(type.find_last_not_of(" \t") + 1);
  std::transform(type.begin(), type.end(), type.begin(),
                 [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
  return type;
}

/// The Idempotency-Key header: empty when absent; 1-255 visible ASCII characters otherwise.
std::string idempotency_key(const httplib::Request& req) {
  if (!req.has_header("Idempotency-Key")) return {};
  const std::string key = req.get_header_value("Idempotency-Key");
  const bool visible = std::all_of(key.begin(), key.end(), [](char ch) {
    return static_cast<unsigned char>(ch) > 0x20 && static_cast<unsigned char>(ch) < 0x7f;
  });
  if (key.empty() || key.size() > kMaxIdempotencyKey || !visible) {
    throw ApiError(400, "invalid_header",
                   "Idempotency-Key must be 1 to " + std::to_string(kMaxIdempotencyKey) +
                       " visible ASCII characters",
                   "header:Idempotency-Key");
  }
  return key;
}

std::string retry_after(const ServerConfig& config) {
  return std::to_string(config.retry_after_seconds);
}

/// One server-sent event.
std::string sse_event(const std::string& event, const json& data,
                      std::optional<std::size_t> id = {}) {
  std::string out;
  if (id) out += "id: " + std::to_string(*id) + "\n";
  out += "event: " + event + "\ndata: ";
  out += data.dump(-1, ' ', false, json::error_handler_t::replace);
  out += "\n\n";
  return out;
}

/// One server-sent event whose data is JSON text already serialised (a history entry).
void append_sse_event(std::string& out, std::string_view event, std::string_view data,
                      std::size_t id) {
  out += "id: ";
  out += std::to_string(id);
  out += "\nevent: ";
  out += event;
  out += "\ndata: ";
  out += data;
  out += "\n\n";
}

/// Checks that a synchronous request stays within the synchronous budget.
void check_sync_budget(double plant_steps, double limit, const std::string& what) {
  if (plant_steps > limit) {
    throw ApiError(400, "over_limit",
                   what + " takes " + std::to_string(static_cast<long long>(plant_steps)) +
                       " RK4 steps; synchronous requests are limited to " +
                       std::to_string(static_cast<long long>(limit)) +
                       " (shorten /simulation/duration, raise /simulation/step, or submit a job)",
                   "/simulation/step");
  }
}

/// The `format` query parameter: one of `allowed` (their query names), json when absent.
wire::ExportFormat export_format(const httplib::Request& req,
                                 std::initializer_list<std::string_view> allowed) {
  if (!req.has_param("format")) return wire::ExportFormat::json;
  const std::string name = req.get_param_value("format");
  const auto format = wire::export_format_from_string(name);
  if (!format || std::find(allowed.begin(), allowed.end(), name) == allowed.end()) {
    std::string list;
    for (std::string_view a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
    throw ApiError(400, "invalid_parameter",
                   "unknown format \"" + name + "\" (known: " + list + ")", "query:format");
  }
  return *format;
}

/// Sends an export as a download named `filename`.
void send_export(httplib::Response& res, wire::ExportFormat format, const std::string& body,
                 const std::string& filename) {
  res.status = 200;
  res.set_header("Content-Disposition", "attachment; filename=\"" + filename + "\"");
  res.set_content(body, std::string(wire::export_media_type(format)));
}

/// 64-bit XXH3 of `text`, as 16 hex digits (a history page of 10 kB hashes in about a
/// microsecond; the byte-at-a-time FNV-1a this replaced took ten).
std::string hash_hex(std::string_view text) {
  std::uint64_t h = XXH3_64bits(text.data(), text.size());
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out(16, '0');
  for (int i = 15; i >= 0; --i, h >>= 4) out[static_cast<std::size_t>(i)] = kHex[h & 15];
  return out;
}

/// Sets the ETag (and Cache-Control: no-cache, so caches revalidate) of a document; true, with
/// status 304 and no body, when If-None-Match names it (weak comparison, `*` matches).
bool not_modified(const httplib::Request& req, httplib::Response& res, const std::string& tag) {
  res.set_header("ETag", tag);
  res.set_header("Cache-Control", "no-cache");
  if (!req.has_header("If-None-Match")) return false;
  const auto opaque = [](std::string_view t) {
    if (t.substr(0, 2) == "W/") t.remove_prefix(2);
    return t;
  };
  const std::string list = req.get_header_value("If-None-Match");
  std::size_t start = 0;
  while (start <= list.size()) {
    const std::size_t end = std::min(list.find(',', start), list.size());
    std::string_view item = std::string_view(list).substr(start, end - start);
    item.remove_prefix(std::min(item.find_first_not_of(" \t"), item.size()));
    item = item.substr(0, item.find_last_not_of(" \t") + 1);
    if (item == "*" || (!item.empty() && opaque(item) == opaque(tag))) {
      res.status = 304;
      return true;
    }
    start = end + 1;
  }
  return false;
}

/// The strong ETag of a document's bytes.
std::string strong_tag(std::string_view text) {
  std::string tag(1, '"');
  tag += hash_hex(text);
  tag += '"';
  return tag;
}

/// Sends JSON `text` with the ETag `tag` (or 304 when the client has it).
void send_tagged(const httplib::Request& req, httplib::Response& res, const std::string& tag,
                 std::string text) {
  if (not_modified(req, res, tag)) return;
  res.status = 200;
  res.set_content(std::move(text), "application/json");
}

/// Sends JSON `text` with a strong ETag of its bytes (or 304 when the client has them).
void send_tagged_text(const httplib::Request& req, httplib::Response& res, std::string text) {
  const std::string tag = strong_tag(text);
  send_tagged(req, res, tag, std::move(text));
}

/// The weak ETag of a job document: its recorded state, not the clock-derived elapsed and ETA.
std::string job_tag(const JobSummary& job, bool waiting_for_store) {
  const auto ns = [](const std::optional<TimePoint>& t) {
    return t ? std::to_string(t->time_since_epoch().count()) : std::string("-");
  };
  const std::string state =
      job.id + "|" + std::string(to_string(job.status)) + "|" +
      std::to_string(job.progress.iteration) + "|" + std::to_string(job.progress.iterations) + "|" +
      std::to_string(job.progress.evaluations) + "|" + ns(job.started_at) + "|" +
      ns(job.finished_at) + "|" + (job.cancel_requested ? "c" : "") + (job.has_result ? "r" : "") +
      (waiting_for_store ? "w" : "") + "|" + job.stop_reason.value_or("") + "|" +
      (job.error ? job.error->code : "") + "|" + (job.best ? json(job.best->cost).dump() : "");
  return "W/\"" + hash_hex(state) + "\"";
}

/// Where an event stream is.
struct EventStream {
  std::size_t since;  ///< last iteration sent
  std::chrono::steady_clock::time_point last_write = std::chrono::steady_clock::now();
  std::optional<std::uint64_t> version{};  ///< the manager's version at the last look
};

/// Holds one of the max-event-streams places while an event stream is served.
struct StreamSlot {
  std::atomic<std::size_t>* open;
  ~StreamSlot() { --*open; }
};

/// One turn of an event stream: sends the iterations after `stream.since` and, once the job has
/// finished, the end event (then the stream is done); once the service stops, a `stopping`
/// event (then the stream is done); otherwise waits a little for news. Looks at the job only
/// when something changed.
bool next_events(const JobManager& jobs, const std::string& id, EventStream& stream,
                 httplib::DataSink& sink, const std::function<bool()>& stopping) {
  if (stopping()) {
    const std::string chunk = sse_event(
        "stopping",
        json{{"message", "the service is stopping; reconnect (Last-Event-ID) once it is back"},
             {"since", stream.since}});
    if (sink.write(chunk.data(), chunk.size())) {
      streamed_bytes() += chunk.size();
      sink.done();
    }
    return true;
  }
  const std::uint64_t seen = jobs.version();
  std::string chunk;
  bool finished = false;
  if (stream.version != seen) {
    // Status before history: once finished, the history read after it is complete.
    const std::shared_ptr<const JobSummary> job = jobs.find_shared(id);
    const auto entries = jobs.history(id, stream.since);
    if (!job || !entries) return false;
    for (const HistoryEntry& e : *entries) {
      stream.since = e.iteration;
      append_sse_event(chunk, "iteration", e.json, e.iteration);
    }
    finished = is_finished(job->status);
    if (finished) chunk += sse_event("end", job_to_json(*job, false, now()));
    stream.version = seen;
  }
  const auto t = std::chrono::steady_clock::now();
  if (chunk.empty() && t - stream.last_write >= kStreamHeartbeat) chunk = ": keep-alive\n\n";
  if (!chunk.empty()) {
    if (!sink.write(chunk.data(), chunk.size())) return false;
    streamed_bytes() += chunk.size();
    stream.last_write = t;
  }
  if (finished) {
    sink.done();
    return true;
  }
  if (!sink.is_writable()) return false;  // the follower left
  jobs.wait_for_change(seen, kStreamPoll);
  return true;
}

}  // namespace

std::size_t& streamed_bytes() {
  thread_local std::size_t bytes = 0;
  return bytes;
}

void send_json(httplib::Response& res, int status, const json& body) {
  res.status = status;
  res.set_content(body.dump(-1, ' ', false, json::error_handler_t::replace), "application/json");
}

void send_error(httplib::Response& res, const ApiError& error) {
  for (const auto& [name, value] : error.headers()) res.set_header(name, value);
  send_json(res, error.status(), error_body(error.code(), error.what(), error.path()));
}

std::shared_ptr<const JobSummary> Api::existing_job(const httplib::Request& req) const {
  const std::string id = req.matches[1];
  std::shared_ptr<const JobSummary> job = c_.jobs->find_shared(id);
  if (!job) throw ApiError(404, "job_not_found", "no job \"" + id + "\"");
  return job;
}

std::string Api::json_body(const httplib::Request& req, httplib::Response& res,
                           const httplib::ContentReader& reader) const {
  const std::size_t limit = c_.config->max_body_bytes;
  std::string body;
  bool over = false;
  std::size_t received = 0;
  const bool complete = reader([&](const char* data, std::size_t size) {
    received += size;
    if (received > limit) {
      // Drain a too-large chunked body (up to a bound) so the client reads our 413.
      over = true;
      body.clear();
      return received <= kMaxDrainedBody;
    }
    body.append(data, size);
    return true;
  });
  if (over) {
    if (!complete) res.set_header("Connection", "close");
    throw ApiError(413, "payload_too_large",
                   "the request body exceeds the limit of " + std::to_string(limit) + " bytes");
  }
  if (!complete) {
    res.set_header("Connection", "close");  // the rest of the body was not read
    if (res.status == 413) {                // cpp-httplib: Content-Length over the limit
      throw ApiError(413, "payload_too_large",
                     "the request body exceeds the limit of " + std::to_string(limit) + " bytes");
    }
    throw ApiError(400, "bad_request", "the request body could not be read");
  }
  if (media_type(req.get_header_value("Content-Type")) != "application/json") {
    throw ApiError(415, "unsupported_media_type",
                   "the body must be JSON: send Content-Type: application/json (got \"" +
                       req.get_header_value("Content-Type") + "\")",
                   "header:Content-Type");
  }
  return body;
}

json Api::run_sync(SyncRunner::Work work) const {
  if (c_.stopping()) {
    throw ApiError(503, "shutting_down", "the service is shutting down", "",
                   {{"Retry-After", retry_after(*c_.config)}});
  }
  std::optional<json> answer;
  try {
    answer = c_.sync->run(std::move(work));
  } catch (const std::future_error&) {  // abandoned by a shutdown
    throw ApiError(503, "shutting_down", "the service is shutting down", "",
                   {{"Retry-After", retry_after(*c_.config)}});
  }
  if (!answer) {
    throw ApiError(429, "too_many_requests",
                   "all synchronous workers are busy; retry later or submit a job", "",
                   {{"Retry-After", retry_after(*c_.config)}});
  }
  return std::move(*answer);
}

// ---------------------------------------------------------------------------------------------
// jobs

void Api::create_job(const httplib::Request& req, httplib::Response& res,
                     const httplib::ContentReader& reader) {
  only_params(req, {});
  const std::string body = json_body(req, res, reader);
  const std::string key = idempotency_key(req);
  const JobSpec spec = wire::parse_job_spec_text(body, c_.config->limits);
  try {
    const SubmitResult r = c_.jobs->submit(spec, key);
    res.set_header("Location", "/v1/jobs/" + r.job.id);
    send_json(res, r.created ? 201 : 200, job_to_json(r.job, true, now()));
  } catch (const SubmitRejected& e) {
    switch (e.reason()) {
      case SubmitRejected::Reason::queue_full:
        throw ApiError(429, "queue_full", e.what(), "", {{"Retry-After", retry_after(*c_.config)}});
      case SubmitRejected::Reason::idempotency_conflict:
        throw ApiError(422, "idempotency_key_reused", e.what(), "header:Idempotency-Key");
      case SubmitRejected::Reason::shutting_down:
        throw ApiError(503, "shutting_down", e.what(), "",
                       {{"Retry-After", retry_after(*c_.config)}});
    }
    throw;
  }
}

void Api::list_jobs(const httplib::Request& req, httplib::Response& res) {
  only_params(req, {"status", "limit", "cursor"});
  JobQuery query;
  query.limit = count_param(req, "limit", 20, 1, kMaxPageSize);
  std::string status_text;
  if (req.has_param("status")) {
    status_text = req.get_param_value("status");
    query.status = job_status_from_string(status_text);
    if (!query.status) {
      throw ApiError(400, "invalid_parameter",
                     "unknown status \"" + status_text +
                         "\" (known: queued, running, succeeded, failed, cancelled)",
                     "query:status");
    }
  }
  if (req.has_param("cursor")) {
    const std::string cursor = req.get_param_value("cursor");
    query.before_sequence = job_sequence(cursor);
    if (!query.before_sequence) {
      throw ApiError(
          400, "invalid_parameter",
          "cursor must be a job id from a previous page's next link, got \"" + cursor + "\"",
          "query:cursor");
    }
  }
  const JobPage page = c_.jobs->list(query);
  const TimePoint t = now();
  json jobs = json::array();
  for (const JobSummary& j : page.jobs) jobs.push_back(job_to_json(j, false, t));
  json next = nullptr;
  if (page.more && !page.jobs.empty()) {
    std::string link = "/v1/jobs?limit=" + std::to_string(query.limit);
    if (query.status) link += "&status=" + status_text;
    link += "&cursor=" + page.jobs.back().id;
    next = link;
  }
  send_json(res, 200, json{{"jobs", jobs}, {"next", next}});
}

std::shared_ptr<const Api::JobDocument> Api::job_document(
    const std::shared_ptr<const JobSummary>& job) {
  {
    const std::lock_guard lock(documents_mutex_);
    const auto it = documents_.find(job->id);
    if (it != documents_.end() && it->second->summary == job) return it->second;
  }
  // The clock-derived fields are left as markers and filled in per answer.
  json body = job_to_json(*job, true, now());
  body["progress"]["elapsed_seconds"] = "\x01";
  body["progress"]["eta_seconds"] = "\x02";
  const std::string text = body.dump(-1, ' ', false, json::error_handler_t::replace);
  const std::size_t elapsed = text.find("\"\\u0001\"");
  const std::size_t eta = text.find("\"\\u0002\"");
  constexpr std::size_t kMarker = 8;  // "\u0001" with its quotes
  auto doc = std::make_shared<JobDocument>();
  doc->summary = job;
  doc->tag = job_tag(*job, false);
  if (elapsed < eta && eta != std::string::npos) {
    doc->head = text.substr(0, elapsed);
    doc->middle = text.substr(elapsed + kMarker, eta - elapsed - kMarker);
    doc->tail = text.substr(eta + kMarker);
  }
  const std::lock_guard lock(documents_mutex_);
  if (documents_.size() >= kDocumentCacheSize) documents_.clear();
  documents_[job->id] = doc;
  return doc;
}

void Api::get_job(const httplib::Request& req, httplib::Response& res) {
  only_params(req, {});
  const std::shared_ptr<const JobSummary> job = existing_job(req);
  const bool waiting = c_.jobs->waiting_for_store(job->id);
  if (!waiting) {
    // The document of this version of the job, serialised once; per answer only the elapsed
    // and remaining seconds are written (byte-identical to serialising the whole document).
    const std::shared_ptr<const JobDocument> doc = job_document(job);
    if (not_modified(req, res, doc->tag)) return;
    if (!doc->middle.empty()) {
      const json progress = progress_to_json(*job, now());
      const auto number = [](const json& v) {
        return v.dump(-1, ' ', false, json::error_handler_t::replace);
      };
      std::string body;
      const std::string elapsed = number(progress.at("elapsed_seconds"));
      const std::string eta = number(progress.at("eta_seconds"));
      body.reserve(doc->head.size() + doc->middle.size() + doc->tail.size() + elapsed.size() +
                   eta.size());
      body += doc->head;
      body += elapsed;
      body += doc->middle;
      body += eta;
      body += doc->tail;
      res.status = 200;
      res.set_content(std::move(body), "application/json");
      return;
    }
  }
  if (not_modified(req, res, job_tag(*job, waiting))) return;
  json body = job_to_json(*job, true, now());
  if (waiting) {
    // Parked by a refused write (see JobManager, Store outages): it goes on once the store writes.
    const StoreHealth store = c_.jobs->store_health();
    body["waiting_for_store"] = json{{"kind", store.kind}, {"message", store.error}};
  }
  send_json(res, 200, body);
}

void Api::cancel_job(const httplib::Request& req, httplib::Response& res) {
  only_params(req, {"purge"});
  const std::string id = existing_job(req)->id;
  const std::string purge = req.has_param("purge") ? req.get_param_value("purge") : "false";
  if (purge != "true" && purge != "false") {
    throw ApiError(400, "invalid_parameter",
                   "query parameter \"purge\" must be true or false, got \"" + purge + "\"",
                   "query:purge");
  }
  if (purge == "true") {
    switch (c_.jobs->purge(id)) {
      case JobManager::PurgeResult::not_found:
        throw ApiError(404, "job_not_found", "no job \"" + id + "\"");
      case JobManager::PurgeResult::not_finished:
        throw ApiError(409, "job_not_finished",
                       id + " has not finished; cancel it (DELETE without purge) and purge it "
                            "once it has ended");
      case JobManager::PurgeResult::purged:
        send_json(res, 200, json{{"id", id}, {"purged", true}});
        return;
    }
  }
  const CancelResult r = c_.jobs->cancel(id);
  const std::optional<JobSummary> found = c_.jobs->find(id);
  // Purged meanwhile (by a purge or the retention sweep racing this cancellation): gone.
  if (!found) throw ApiError(404, "job_not_found", "no job \"" + id + "\"");
  const JobSummary& job = *found;
  switch (r) {
    case CancelResult::not_found:
      throw ApiError(404, "job_not_found", "no job \"" + id + "\"");
    case CancelResult::cancelled:
      send_json(res, 200, job_to_json(job, true, now()));
      return;
    case CancelResult::requested:
      send_json(res, 202, job_to_json(job, true, now()));
      return;
    case CancelResult::already_finished:
      if (job.status == JobStatus::cancelled) {
        send_json(res, 200, job_to_json(job, true, now()));
        return;
      }
      throw ApiError(409, "job_finished",
                     id + " already ended " + std::string(to_string(job.status)) +
                         "; there is nothing to cancel");
  }
}

void Api::job_history(const httplib::Request& req, httplib::Response& res) {
  only_params(req, {"since", "format"});
  const std::size_t since = count_param(req, "since", 0, 0, 1'000'000'000);
  const wire::ExportFormat format = export_format(req, {"json", "csv"});
  // Status before history: once finished, the history read after it is complete.
  const std::shared_ptr<const JobSummary> job = existing_job(req);
  const auto purged = [&] { return ApiError(404, "job_not_found", "no job \"" + job->id + "\""); };
  if (format == wire::ExportFormat::csv) {
    const auto entries = c_.jobs->history(job->id, since);
    if (!entries) throw purged();
    json history = json::array();
    for (const HistoryEntry& e : *entries) history.push_back(json::parse(e.json));
    std::vector<std::string> tuned;
    for (const json& name : job->spec.at("tuner").at("tune")) {
      tuned.push_back(name.get<std::string>());
    }
    send_export(res, format, wire::history_csv(history, tuned), job->id + "-history.csv");
    return;
  }
  // The page of a finished job never changes; a running job's changes with each entry. Read
  // before the page is made: the page has at least these entries.
  const std::optional<std::size_t> recorded = c_.jobs->recorded_entries(job->id);
  const bool cacheable = recorded.has_value() || is_finished(job->status);
  if (cacheable) {
    if (const auto page = kept_page(job, since, recorded)) {
      send_tagged(req, res, page->tag, page->body);
      return;
    }
  }
  // The entries' texts spliced in as they were recorded: {"history":[...], then the other keys
  // in the order a JSON object of them serialises ("history" sorts first), so the bytes are
  // those of serialising the whole document.
  std::string body = "{\"history\":";
  const std::optional<std::size_t> last = c_.jobs->append_history(job->id, since, body);
  if (!last) throw purged();
  const std::size_t next = *last;
  const std::string rest = json{{"id", job->id},
                                {"status", to_string(job->status)},
                                {"since", since},
                                {"next_since", next},
                                {"iterations", job->progress.iterations}}
                               .dump(-1, ' ', false, json::error_handler_t::replace);
  body += ',';
  body.append(rest, 1, std::string::npos);
  if (!cacheable) {
    send_tagged_text(req, res, std::move(body));
    return;
  }
  auto page = std::make_shared<HistoryPage>();
  page->summary = job;
  page->since = since;
  page->recorded = recorded;
  page->tag = strong_tag(body);
  page->body = std::move(body);
  keep_page(page);
  send_tagged(req, res, page->tag, page->body);
}

std::shared_ptr<const Api::HistoryPage> Api::kept_page(const std::shared_ptr<const JobSummary>& job,
                                                       std::size_t since,
                                                       const std::optional<std::size_t>& recorded) {
  const std::lock_guard lock(pages_mutex_);
  const auto it = pages_.find(job->id);
  if (it == pages_.end()) return nullptr;
  const HistoryPage& page = *it->second;
  const bool current = page.summary == job && page.since == since && page.recorded == recorded;
  return current ? it->second : nullptr;
}

void Api::keep_page(const std::shared_ptr<const HistoryPage>& page) {
  if (page->body.size() > kPageCacheBytes / 8) return;
  const std::lock_guard lock(pages_mutex_);
  if (pages_.size() >= kDocumentCacheSize || pages_bytes_ + page->body.size() > kPageCacheBytes) {
    pages_.clear();
    pages_bytes_ = 0;
  }
  auto& slot = pages_[page->summary->id];
  if (slot) pages_bytes_ -= slot->body.size();
  slot = page;
  pages_bytes_ += page->body.size();
}

void Api::job_result(const httplib::Request& req, httplib::Response& res) {
  only_params(req, {"format"});
  const wire::ExportFormat format = export_format(req, {"json", "csv", "c", "st"});
  const std::shared_ptr<const JobSummary> job_ptr = existing_job(req);
  const JobSummary& job = *job_ptr;
  if (!is_finished(job.status)) {
    throw ApiError(409, "job_not_finished",
                   job.id + " is " + std::string(to_string(job.status)) +
                       "; its result is available once it has finished",
                   "", {{"Retry-After", "1"}});
  }
  // A finished job's result never changes (ids are never reused): its tag needs no read of it.
  if (job.has_result &&
      not_modified(
          req, res,
          "\"r" + std::to_string(job.sequence) + "-" +
              std::to_string(job.finished_at ? job.finished_at->time_since_epoch().count() : 0) +
              "-" + (req.has_param("format") ? req.get_param_value("format") : "json") + "\"")) {
    return;
  }
  const std::optional<std::string> text = c_.jobs->result_text(job.id);
  if (!text) {
    throw ApiError(409, "no_result",
                   job.id + " ended " + std::string(to_string(job.status)) +
                       (job.error ? ": " + job.error->message : std::string(" before it ran")) +
                       "; it has no result");
  }
  if (format == wire::ExportFormat::json) {
    res.status = 200;  // the stored text, as written once when the job finished
    res.set_content(*text, "application/json");
    return;
  }
  const std::optional<json> result = json::parse(*text);
  const wire::GainsSource source{job.id, job.name};
  switch (format) {
    case wire::ExportFormat::json:
      return;  // answered above
    case wire::ExportFormat::csv:
      send_export(res, format, wire::trace_csv(*result), job.id + "-trace.csv");
      return;
    case wire::ExportFormat::c_header:
      send_export(res, format, wire::gains_c_header(*result, job.spec, source),
                  job.id + "-gains.h");
      return;
    case wire::ExportFormat::structured_text:
      send_export(res, format, wire::gains_structured_text(*result, job.spec, source),
                  job.id + "-gains.st");
      return;
  }
}

void Api::job_events(const httplib::Request& req, httplib::Response& res) {
  only_params(req, {"since"});
  std::size_t since = count_param(req, "since", 0, 0, 1'000'000'000);
  if (req.has_header("Last-Event-ID")) {
    const std::string last = req.get_header_value("Last-Event-ID");
    std::size_t v = 0;
    const auto [ptr, ec] = std::from_chars(last.data(), last.data() + last.size(), v);
    if (ec != std::errc() || ptr != last.data() + last.size()) {
      throw ApiError(400, "invalid_header", "Last-Event-ID must be an iteration number",
                     "header:Last-Event-ID");
    }
    since = std::max(since, v);
  }
  const std::string id = existing_job(req)->id;
  if (c_.stopping()) {
    throw ApiError(503, "shutting_down", "the service is shutting down", "",
                   {{"Retry-After", retry_after(*c_.config)}});
  }
  // Each stream holds a connection thread while it lasts: their number is capped.
  std::atomic<std::size_t>* open = c_.open_streams;
  if (++*open > c_.config->max_event_streams) {
    --*open;
    throw ApiError(503, "too_many_streams",
                   "the service serves " + std::to_string(c_.config->max_event_streams) +
                       " event streams at once, its limit (max-event-streams); retry later, or "
                       "poll GET /v1/jobs/" +
                       id + "/history?since=N",
                   "", {{"Retry-After", retry_after(*c_.config)}});
  }
  const std::shared_ptr<StreamSlot> slot(new StreamSlot{open});
  auto stream = std::make_shared<EventStream>(
      EventStream{since, std::chrono::steady_clock::now(), std::nullopt});
  JobManager* jobs = c_.jobs;
  std::function<bool()> stopping = c_.stopping;
  res.set_header("Cache-Control", "no-cache");
  res.set_chunked_content_provider("text/event-stream", [jobs, id, stream, slot, stopping](
                                                            std::size_t, httplib::DataSink& sink) {
    // Runs outside cpp-httplib's exception guard: nothing may escape.
    try {
      return next_events(*jobs, id, *stream, sink, stopping);
    } catch (...) {
      return false;  // ends the stream
    }
  });
}

// ---------------------------------------------------------------------------------------------
// synchronous runs

void Api::simulate(const httplib::Request& req, httplib::Response& res,
                   const httplib::ContentReader& reader) {
  only_params(req, {});
  const JobSpec spec = wire::parse_job_spec_text(json_body(req, res, reader), c_.config->limits);
  check_sync_budget(plant_steps_per_simulation(spec), c_.config->sync_max_plant_steps,
                    "the simulation");
  const CancelToken cancel = c_.sync_cancel;
  std::atomic<std::uint64_t>* steps = c_.sync_plant_steps;
  send_json(res, 200, run_sync([spec, cancel, steps] {
              const SimulationOutcome outcome = run_simulation(spec, cancel);
              *steps += outcome.result.plant_steps;
              return wire::to_json(outcome);  // what `ehatune simulate` prints
            }));
}

void Api::ziegler_nichols(const httplib::Request& req, httplib::Response& res,
                          const httplib::ContentReader& reader) {
  only_params(req, {});
  const JobSpec spec = wire::parse_job_spec_text(json_body(req, res, reader), c_.config->limits);
  // The search at the job's duration alone must fit; its longer watches near Ku stop extending
  // within the synchronous budget (the result's envelope_slope_resolution shows how far).
  JobSpec zn = spec;
  zn.tuner.method = TuningMethod::ziegler_nichols;
  check_sync_budget(ziegler_nichols_plant_steps(zn.simulation, zn.simulation.duration),
                    c_.config->sync_max_plant_steps,
                    "the Ziegler-Nichols experiment (80 runs of duration)");
  const double budget = std::min(plant_steps_per_job(zn), c_.config->sync_max_plant_steps);
  std::atomic<std::uint64_t>* steps = c_.sync_plant_steps;
  send_json(res, 200, run_sync([spec, steps, budget] {
              const ZieglerNicholsResult zn_result = run_ziegler_nichols(spec, {}, budget);
              *steps += zn_result.plant_steps;
              return wire::to_json(zn_result);
            }));
}

// ---------------------------------------------------------------------------------------------
// operations

void Api::healthz(const httplib::Request& req, httplib::Response& res) {
  only_params(req, {});
  send_json(res, 200, json{{"status", "ok"}});
}

void Api::readyz(const httplib::Request& req, httplib::Response& res) {
  only_params(req, {});
  if (c_.stopping() || !c_.jobs->accepting()) {
    throw ApiError(503, "not_ready", "the service is shutting down");
  }
  if (const StoreHealth store = c_.jobs->store_health(); !store.writable) {
    throw ApiError(
        503, "store_unavailable",
        "the job store refuses writes (" + store.kind + "): " + store.error +
            "; reads still work, and the jobs it interrupted go on once it writes again");
  }
  send_json(res, 200, json{{"status", "ready"}});
}

void Api::metrics(const httplib::Request& req, httplib::Response& res) {
  only_params(req, {});
  ManagerStats stats = c_.jobs->stats();
  stats.plant_steps_total += c_.sync_plant_steps->load();
  res.status = 200;
  res.set_content(render_job_metrics(stats) + c_.metrics->render() +
                      (c_.front_metrics ? c_.front_metrics() : std::string()),
                  "text/plain; version=0.0.4; charset=utf-8");
}

void Api::openapi(const httplib::Request& req, httplib::Response& res) {
  only_params(req, {});
  res.status = 200;
  res.set_content(std::string(openapi_document()), "application/json");
}

void Api::default_spec(const httplib::Request& req, httplib::Response& res) {
  only_params(req, {});
  send_json(res, 200, wire::to_json(JobSpec{}));  // what `ehatune spec` prints
}

void Api::dashboard(const httplib::Request& req, httplib::Response& res) {
  // Query parameters are ignored: the page keeps its own state in the URL fragment.
  const auto assets = ui_assets();
  const auto asset = std::find_if(assets.begin(), assets.end(),
                                  [&](const UiAsset& a) { return a.path == req.path; });
  if (asset == assets.end()) {
    throw ApiError(404, "not_found", "no dashboard asset " + req.path);
  }
  // Revalidated on every use (cheap: 304 without a body), so a new build is never stale.
  res.set_header("ETag", std::string(asset->etag));
  res.set_header("Cache-Control", "no-cache");
  res.set_header("X-Content-Type-Options", "nosniff");
  if (asset->path == "/") {
    res.set_header("Content-Security-Policy",
                   "default-src 'self'; img-src 'self' data: blob:; object-src 'none'; "
                   "base-uri 'none'; frame-ancestors 'none'");
    res.set_header("Referrer-Policy", "no-referrer");
  }
  const std::string match = req.get_header_value("If-None-Match");
  if (!match.empty() && (match == "*" || match.find(asset->etag) != std::string::npos)) {
    res.status = 304;
    return;
  }
  res.status = 200;
  res.set_content(std::string(asset->bytes), std::string(asset->content_type));
}

}  // namespace ehatune::server::detail
