// Must-show 5: bad requests (bodies, headers, methods, paths, query parameters, huge numbers,
// NaN, deep nesting, 2 MiB bodies) each get the documented status and the JSON error shape
// naming the path; the server still answers /healthz afterwards. Sent over raw sockets, as is.

#include "ehatune/server/forwarding_job_store.hpp"
#include "server_test_support.hpp"

namespace ehatune::test {
namespace {

struct BadRequest {
  std::string name;
  std::string method;
  std::string target;
  std::string body;
  int status;
  std::string code;  ///< expected error code
  std::string path;  ///< expected error path
  std::vector<std::string> headers = {"Content-Type: application/json"};
  std::string allow = {};  ///< expected Allow header of a 405
  bool chunked = false;
  bool no_length = false;
  std::string raw = {};  ///< sent as is instead
};

std::string chunked_body(const std::string& body) {
  std::string out;
  const std::size_t chunk = 64 * 1024;
  for (std::size_t i = 0; i < body.size(); i += chunk) {
    const std::string part = body.substr(i, chunk);
    char size[32];
    std::snprintf(size, sizeof size, "%zx\r\n", part.size());
    out += size + part + "\r\n";
  }
  return out + "0\r\n\r\n";
}

std::string request_bytes(const BadRequest& r) {
  if (!r.raw.empty()) return r.raw;
  std::string out =
      r.method + " " + r.target + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n";
  for (const std::string& h : r.headers) out += h + "\r\n";
  const bool has_body =
      r.method == "POST" || r.method == "PUT" || r.method == "PATCH" || !r.body.empty();
  if (r.chunked) {
    out += "Transfer-Encoding: chunked\r\n\r\n" + chunked_body(r.body);
  } else {
    if (has_body && !r.no_length)
      out += "Content-Length: " + std::to_string(r.body.size()) + "\r\n";
    out += "\r\n" + r.body;
  }
  return out;
}

std::string nested(int depth) {
  return "{\"tuner\": " + std::string(depth, '[') + std::string(depth, ']') + "}";
}

std::vector<BadRequest> table() {
  const std::string no_type = "X-No-Type: 1";
  const std::string two_mib(2 << 20, ' ');
  const std::string big = "{\"name\": \"x\"" + two_mib + "}";
  std::vector<BadRequest> t{
      // --- bodies ----------------------------------------------------------------------------
      {"truncated JSON", "POST", "/v1/jobs", "{", 400, "malformed_json", ""},
      {"empty body", "POST", "/v1/jobs", "", 400, "malformed_json", ""},
      {"trailing garbage", "POST", "/v1/jobs", "{} x", 400, "malformed_json", ""},
      {"array document", "POST", "/v1/jobs", "[]", 400, "wrong_type", ""},
      {"null document", "POST", "/v1/jobs", "null", 400, "wrong_type", ""},
      {"string document", "POST", "/v1/jobs", "\"text\"", 400, "wrong_type", ""},
      {"unknown key", "POST", "/v1/jobs", R"({"bogus": 1})", 400, "unknown_key", "/bogus"},
      {"unknown nested key", "POST", "/v1/jobs", R"({"plant": {"mass": 5}})", 400, "unknown_key",
       "/plant/mass"},
      {"section of wrong type", "POST", "/v1/jobs", R"({"plant": "high"})", 400, "wrong_type",
       "/plant"},
      {"string for integer", "POST", "/v1/jobs", R"({"tuner": {"particles": "many"}})", 400,
       "wrong_type", "/tuner/particles"},
      {"zero particles", "POST", "/v1/jobs", R"({"tuner": {"particles": 0}})", 400, "out_of_range",
       "/tuner/particles"},
      {"negative particles", "POST", "/v1/jobs", R"({"tuner": {"particles": -3}})", 400,
       "out_of_range", "/tuner/particles"},
      {"fractional particles", "POST", "/v1/jobs", R"({"tuner": {"particles": 2.5}})", 400,
       "wrong_type", "/tuner/particles"},
      {"huge integer", "POST", "/v1/jobs",
       R"({"tuner": {"iterations": 100000000000000000000000000}})", 400, "out_of_range",
       "/tuner/iterations"},
      {"overflowing number", "POST", "/v1/jobs", R"({"plant": {"Ps": 1e400}})", 400,
       "invalid_value", "/plant/Ps"},
      {"overflowing integer field", "POST", "/v1/jobs", R"({"tuner": {"particles": 1e400}})", 400,
       "invalid_value", "/tuner/particles"},
      {"NaN literal", "POST", "/v1/jobs", R"({"plant": {"Ps": NaN}})", 400, "malformed_json", ""},
      {"Infinity literal", "POST", "/v1/jobs", R"({"plant": {"Ps": Infinity}})", 400,
       "malformed_json", ""},
      {"negative pressure", "POST", "/v1/jobs", R"({"plant": {"Ps": -1}})", 400, "out_of_range",
       "/plant/Ps"},
      {"return above supply", "POST", "/v1/jobs", R"({"plant": {"Pr": 2e7}})", 400, "invalid_value",
       "/plant/Pr"},
      {"unknown controller", "POST", "/v1/jobs", R"({"controller": {"type": "fuzzy"}})", 400,
       "invalid_value", "/controller/type"},
      {"mixed gain forms", "POST", "/v1/jobs",
       R"({"controller": {"gains": {"kp": 1, "ki": 2, "ti": 0.1}}})", 400, "invalid_value",
       "/controller/gains/ti"},
      {"step beyond the stroke", "POST", "/v1/jobs", R"({"reference": {"amplitude": 0.5}})", 400,
       "out_of_range", "/reference/amplitude"},
      {"period not a multiple of the step", "POST", "/v1/jobs", R"({"simulation": {"step": 3e-5}})",
       400, "invalid_value", "/simulation/control_period"},
      {"simulation over the step limit", "POST", "/v1/jobs",
       R"({"simulation": {"duration": 2000}})", 400, "over_limit", "/simulation/step"},
      {"job over the budget", "POST", "/v1/jobs",
       R"({"tuner": {"particles": 1000, "iterations": 10000}})", 400, "over_limit",
       "/tuner/iterations"},
      {"unknown method", "POST", "/v1/jobs", R"({"tuner": {"method": "genetic"}})", 400,
       "invalid_value", "/tuner/method"},
      {"inverted bounds", "POST", "/v1/jobs", R"({"tuner": {"bounds": {"kp": [10, 1]}}})", 400,
       "invalid_value", "/tuner/bounds/kp/1"},
      {"parameter twice", "POST", "/v1/jobs", R"({"tuner": {"tune": ["kp", "kp"]}})", 400,
       "invalid_value", "/tuner/tune/1"},
      {"negative seed", "POST", "/v1/jobs", R"({"tuner": {"seed": -1}})", 400, "out_of_range",
       "/tuner/seed"},
      {"unknown metric", "POST", "/v1/jobs", R"({"objective": {"metric": "vibes"}})", 400,
       "invalid_value", "/objective/metric"},
      {"name too long", "POST", "/v1/jobs", "{\"name\": \"" + std::string(201, 'a') + "\"}", 400,
       "over_limit", "/name"},
      {"invalid UTF-8", "POST", "/v1/jobs", "{\"name\": \"\xff\"}", 400, "malformed_json", ""},
      {"deep array nesting", "POST", "/v1/jobs", std::string(100, '[') + std::string(100, ']'), 400,
       "invalid_value", ""},
      {"deep nesting in a key", "POST", "/v1/jobs", nested(70), 400, "invalid_value", ""},
      {"2 MiB body", "POST", "/v1/jobs", big, 413, "payload_too_large", ""},
      {"2 MiB chunked body",
       "POST",
       "/v1/jobs",
       big,
       413,
       "payload_too_large",
       "",
       {"Content-Type: application/json"},
       "",
       true},
      {"simulate: unknown key", "POST", "/v1/simulate", R"({"bogus": 1})", 400, "unknown_key",
       "/bogus"},
      {"simulate: over the synchronous budget", "POST", "/v1/simulate",
       R"({"simulation": {"duration": 60}})", 400, "over_limit", "/simulation/step"},
      {"simulate: 2 MiB body", "POST", "/v1/simulate", big, 413, "payload_too_large", ""},
      {"ziegler-nichols: negative duration", "POST", "/v1/ziegler-nichols",
       R"({"simulation": {"duration": -1}})", 400, "out_of_range", "/simulation/duration"},
      // --- headers ---------------------------------------------------------------------------
      {"text/plain body",
       "POST",
       "/v1/jobs",
       "{}",
       415,
       "unsupported_media_type",
       "header:Content-Type",
       {"Content-Type: text/plain"}},
      {"form body (curl -d default)",
       "POST",
       "/v1/jobs",
       "{}",
       415,
       "unsupported_media_type",
       "header:Content-Type",
       {"Content-Type: application/x-www-form-urlencoded"}},
      {"no Content-Type",
       "POST",
       "/v1/jobs",
       "{}",
       415,
       "unsupported_media_type",
       "header:Content-Type",
       {no_type}},
      {"lookalike media type",
       "POST",
       "/v1/jobs",
       "{}",
       415,
       "unsupported_media_type",
       "header:Content-Type",
       {"Content-Type: application/jsonx"}},
      {"simulate: text/plain",
       "POST",
       "/v1/simulate",
       "{}",
       415,
       "unsupported_media_type",
       "header:Content-Type",
       {"Content-Type: text/plain"}},
      {"no Content-Length",
       "POST",
       "/v1/jobs",
       "",
       411,
       "length_required",
       "header:Content-Length",
       {"Content-Type: application/json"},
       "",
       false,
       true},
      {"Idempotency-Key too long",
       "POST",
       "/v1/jobs",
       "{}",
       400,
       "invalid_header",
       "header:Idempotency-Key",
       {"Content-Type: application/json", "Idempotency-Key: " + std::string(300, 'k')}},
      {"Idempotency-Key with a space",
       "POST",
       "/v1/jobs",
       "{}",
       400,
       "invalid_header",
       "header:Idempotency-Key",
       {"Content-Type: application/json", "Idempotency-Key: a b"}},
      {"Idempotency-Key reused for another spec",
       "POST",
       "/v1/jobs",
       R"({"name": "other"})",
       422,
       "idempotency_key_reused",
       "header:Idempotency-Key",
       {"Content-Type: application/json", "Idempotency-Key: taken"}},
      {"Last-Event-ID not a number",
       "GET",
       "/v1/jobs/job-1/events",
       "",
       400,
       "invalid_header",
       "header:Last-Event-ID",
       {"Last-Event-ID: abc"}},
      // --- methods ---------------------------------------------------------------------------
      {"PUT on the job list",
       "PUT",
       "/v1/jobs",
       "{}",
       405,
       "method_not_allowed",
       "",
       {"Content-Type: application/json"},
       "POST, GET"},
      {"PUT without a body",
       "PUT",
       "/v1/jobs",
       "",
       405,
       "method_not_allowed",
       "",
       {},
       "POST, GET",
       false,
       true},
      {"DELETE on the job list",
       "DELETE",
       "/v1/jobs",
       "",
       405,
       "method_not_allowed",
       "",
       {},
       "POST, GET"},
      {"PATCH on a job",
       "PATCH",
       "/v1/jobs/job-1",
       "{}",
       405,
       "method_not_allowed",
       "",
       {"Content-Type: application/json"},
       "GET, DELETE"},
      {"POST on a job",
       "POST",
       "/v1/jobs/job-1",
       "{}",
       405,
       "method_not_allowed",
       "",
       {"Content-Type: application/json"},
       "GET, DELETE"},
      {"DELETE on a history",
       "DELETE",
       "/v1/jobs/job-1/history",
       "",
       405,
       "method_not_allowed",
       "",
       {},
       "GET"},
      {"GET on simulate", "GET", "/v1/simulate", "", 405, "method_not_allowed", "", {}, "POST"},
      {"DELETE on ziegler-nichols",
       "DELETE",
       "/v1/ziegler-nichols",
       "",
       405,
       "method_not_allowed",
       "",
       {},
       "POST"},
      {"POST on healthz",
       "POST",
       "/healthz",
       "{}",
       405,
       "method_not_allowed",
       "",
       {"Content-Type: application/json"},
       "GET"},
      {"OPTIONS on metrics", "OPTIONS", "/metrics", "", 405, "method_not_allowed", "", {}, "GET"},
      {"TRACE on the job list",
       "TRACE",
       "/v1/jobs",
       "",
       405,
       "method_not_allowed",
       "",
       {},
       "POST, GET"},
      {"TRACE on an unknown path", "TRACE", "/nowhere", "", 404, "not_found", "", {}},
      {"unknown method", "BREW", "/v1/jobs", "", 400, "bad_request", "", {}},
      // --- paths -----------------------------------------------------------------------------
      {"unknown route", "GET", "/v1/nope", "", 404, "not_found", "", {}},
      // `/` is the dashboard; an unknown asset below it is not found.
      {"unknown dashboard asset", "GET", "/ui/nothing.js", "", 404, "not_found", "", {}},
      {"below a job", "GET", "/v1/jobs/job-1/extra", "", 404, "not_found", "", {}},
      {"unknown job", "GET", "/v1/jobs/job-999", "", 404, "job_not_found", "", {}},
      {"not a job id", "GET", "/v1/jobs/nonsense", "", 404, "job_not_found", "", {}},
      {"history of an unknown job",
       "GET",
       "/v1/jobs/job-999/history",
       "",
       404,
       "job_not_found",
       "",
       {}},
      {"result of an unknown job",
       "GET",
       "/v1/jobs/job-999/result",
       "",
       404,
       "job_not_found",
       "",
       {}},
      {"events of an unknown job",
       "GET",
       "/v1/jobs/job-999/events",
       "",
       404,
       "job_not_found",
       "",
       {}},
      {"cancel an unknown job", "DELETE", "/v1/jobs/job-999", "", 404, "job_not_found", "", {}},
      {"URI too long",
       "GET",
       "/v1/jobs/" + std::string(20000, 'x'),
       "",
       414,
       "uri_too_long",
       "",
       {}},
      // --- query parameters ------------------------------------------------------------------
      {"limit zero", "GET", "/v1/jobs?limit=0", "", 400, "invalid_parameter", "query:limit", {}},
      {"limit not a number",
       "GET",
       "/v1/jobs?limit=abc",
       "",
       400,
       "invalid_parameter",
       "query:limit",
       {}},
      {"limit too large",
       "GET",
       "/v1/jobs?limit=101",
       "",
       400,
       "invalid_parameter",
       "query:limit",
       {}},
      {"negative limit",
       "GET",
       "/v1/jobs?limit=-1",
       "",
       400,
       "invalid_parameter",
       "query:limit",
       {}},
      {"unknown status",
       "GET",
       "/v1/jobs?status=done",
       "",
       400,
       "invalid_parameter",
       "query:status",
       {}},
      {"bad cursor",
       "GET",
       "/v1/jobs?cursor=xyz",
       "",
       400,
       "invalid_parameter",
       "query:cursor",
       {}},
      {"unknown parameter",
       "GET",
       "/v1/jobs?sort=asc",
       "",
       400,
       "unknown_parameter",
       "query:sort",
       {}},
      {"negative since",
       "GET",
       "/v1/jobs/job-1/history?since=-1",
       "",
       400,
       "invalid_parameter",
       "query:since",
       {}},
      {"huge since",
       "GET",
       "/v1/jobs/job-1/history?since=1e99",
       "",
       400,
       "invalid_parameter",
       "query:since",
       {}},
      {"since on a job",
       "GET",
       "/v1/jobs/job-1?since=1",
       "",
       400,
       "unknown_parameter",
       "query:since",
       {}},
      // --- not HTTP --------------------------------------------------------------------------
      {"garbage request line",
       "",
       "",
       "",
       400,
       "bad_request",
       "",
       {},
       "",
       false,
       false,
       "GARBAGE\r\n\r\n"},
  };
  return t;
}

TEST(ServerBadRequests, EachGetsTheDocumentedStatusAndErrorPathAndTheServerStaysUp) {
  TestServer server;
  auto client = server.client();
  // job-1 exists (for since and method checks); the key "taken" belongs to job-2.
  const std::string job = submit(client, small_spec(4, 2, 0.02));
  ASSERT_EQ(job, "job-1");
  ASSERT_EQ(submit(client, small_spec(4, 2, 0.02), {{"Idempotency-Key", "taken"}}), "job-2");

  const std::vector<BadRequest> cases = table();
  ASSERT_GE(cases.size(), 40u);
  for (const BadRequest& c : cases) {
    SCOPED_TRACE(c.name);
    const RawResponse r = raw_request(server.port(), request_bytes(c));
    EXPECT_EQ(r.status, c.status) << r.head << "\n" << r.body.substr(0, 300);
    EXPECT_EQ(r.header("Content-Type"), "application/json") << r.head;
    json error;
    try {
      error = json::parse(r.body).at("error");
    } catch (const std::exception& e) {
      ADD_FAILURE() << "not the error shape: " << e.what() << "\n" << r.body.substr(0, 300);
      continue;
    }
    EXPECT_EQ(error.at("code"), c.code) << error.dump();
    EXPECT_EQ(error.at("path"), c.path) << error.dump();
    EXPECT_TRUE(error.at("message").is_string() && !error.at("message").get<std::string>().empty());
    if (!c.allow.empty()) {
      EXPECT_EQ(r.header("Allow"), c.allow);
    }
  }

  // Nothing was created by the bad requests, and the server still answers.
  EXPECT_EQ(get_json(client, "/v1/jobs").at("jobs").size(), 2u);
  const auto health = server.client().Get("/healthz");
  ASSERT_TRUE(health);
  EXPECT_EQ(health->status, 200);
  EXPECT_EQ(json::parse(health->body).at("status"), "ok");
}

TEST(ServerBadRequests, ABodyOfExactlyTheLimitIsAccepted) {
  TestServer server;
  const std::string spec = R"({"simulation": {"duration": 0.01}})";
  const std::string body = spec + std::string((1 << 20) - spec.size(), ' ');
  ASSERT_EQ(body.size(), 1u << 20);
  auto client = server.client();
  const auto r = post_json(client, "/v1/simulate", body);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  // And one byte more is not.
  const auto over = post_json(client, "/v1/simulate", body + " ");
  ASSERT_TRUE(over);
  EXPECT_EQ(over->status, 413);
  // Media type parameters are fine.
  const auto charset = client.Post("/v1/simulate", spec, "application/json; charset=utf-8");
  ASSERT_TRUE(charset);
  EXPECT_EQ(charset->status, 200);
}

/// A store whose listing fails: an unexpected exception inside a handler.
class BrokenListStore final : public server::ForwardingJobStore {
 public:
  server::JobPage list(const server::JobQuery&) const override {
    throw std::runtime_error("the disk is on fire");
  }
};

TEST(ServerBadRequests, AnUnexpectedExceptionIsA500WithTheErrorShapeAndTheServerStaysUp) {
  server::ServiceOptions options;
  options.store = std::make_unique<BrokenListStore>();
  TestServer server(test_config(), std::move(options));
  auto client = server.client();
  for (int i = 0; i < 3; ++i) {
    const auto r = client.Get("/v1/jobs");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 500);
    EXPECT_EQ(r->get_header_value("Content-Type"), "application/json");
    const json error = json::parse(r->body).at("error");
    EXPECT_EQ(error.at("code"), "internal_error");
    EXPECT_NE(error.at("message").get<std::string>().find("the disk is on fire"),
              std::string::npos);
    EXPECT_EQ(error.at("path"), "");
  }
  EXPECT_EQ(get_json(client, "/healthz").at("status"), "ok");
  const std::string id = submit(client, small_spec(4, 2, 0.02));
  EXPECT_EQ(wait_until_finished(client, id).at("status"), "succeeded");
}

}  // namespace
}  // namespace ehatune::test
