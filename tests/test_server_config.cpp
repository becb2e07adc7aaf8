// ServerConfig from settings and environment variables, the access-log line and the Prometheus
// rendering: the small pure parts of the service.

#include "ehatune/server/config.hpp"

#include <gtest/gtest.h>

#include <map>
#include <nlohmann/json.hpp>

#include "ehatune/server/access_log.hpp"
#include "ehatune/server/http_metrics.hpp"

namespace ehatune::server {
namespace {

TEST(ServerConfig, DefaultsAreLoopbackPort8080AndTwoRunningJobs) {
  const ServerConfig c;
  EXPECT_EQ(c.host, "127.0.0.1");
  EXPECT_EQ(c.port, 8080);
  EXPECT_EQ(c.max_running_jobs, 2u);
  EXPECT_EQ(c.max_body_bytes, 1u << 20);
  EXPECT_NO_THROW(validate(c));
}

TEST(ServerConfig, EnvironmentVariablesSetEverySetting) {
  const std::map<std::string, std::string> env{
      {"EHATUNE_HOST", "0.0.0.0"},       {"EHATUNE_PORT", "9090"},     {"EHATUNE_THREADS", "3"},
      {"EHATUNE_MAX_RUNNING_JOBS", "4"}, {"EHATUNE_QUEUE_LIMIT", "7"}, {"EHATUNE_UNRELATED", "x"}};
  ServerConfig c;
  apply_environment(c, [&](const char* name) -> const char* {
    const auto it = env.find(name);
    return it == env.end() ? nullptr : it->second.c_str();
  });
  EXPECT_EQ(c.host, "0.0.0.0");
  EXPECT_EQ(c.port, 9090);
  EXPECT_EQ(c.threads, 3u);
  EXPECT_EQ(c.max_running_jobs, 4u);
  EXPECT_EQ(c.queue_limit, 7u);
  // A flag applied afterwards wins.
  apply_setting(c, "port", "0", "--port");
  EXPECT_EQ(c.port, 0);
}

TEST(ServerConfig, BadValuesNameTheirSource) {
  ServerConfig c;
  const auto message = [&](const char* name, const char* value) {
    try {
      apply_setting(c, name, value, std::string("EHATUNE_X"));
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message("port", "65536").find("EHATUNE_X"), std::string::npos);
  EXPECT_FALSE(message("port", "-1").empty());
  EXPECT_FALSE(message("port", "").empty());
  EXPECT_FALSE(message("threads", "2x").empty());
  EXPECT_FALSE(message("max-running-jobs", "0").empty());
  EXPECT_FALSE(message("host", "").empty());
  EXPECT_FALSE(message("colour", "blue").empty());
  EXPECT_EQ(environment_variable("max-running-jobs"), "EHATUNE_MAX_RUNNING_JOBS");
}

TEST(AccessLog, OneJsonObjectPerLineWithTheFields) {
  AccessLogEntry e;
  e.method = "GET";
  e.path = "/v1/jobs/\xff";  // invalid UTF-8 must not break the line
  e.route = "/v1/jobs/{id}";
  e.status = 404;
  e.duration_ms = 1.23456;
  e.bytes = 42;
  e.remote = "127.0.0.1";
  const std::string line = format_access_log(e);
  EXPECT_EQ(line.find('\n'), std::string::npos);
  const nlohmann::json j = nlohmann::json::parse(line);
  EXPECT_EQ(j.at("status"), 404);
  EXPECT_EQ(j.at("duration_ms"), 1.235);
  EXPECT_EQ(j.at("bytes"), 42);
  EXPECT_EQ(j.at("route"), "/v1/jobs/{id}");
  EXPECT_TRUE(j.at("time").get<std::string>().ends_with("Z"));
}

TEST(HttpMetrics, RendersCountersAndCumulativeHistograms) {
  HttpMetrics m;
  m.observe("GET", "/healthz", 200, 0.0005);
  m.observe("GET", "/healthz", 200, 0.02);
  m.observe("POST", "/v1/jobs", 400, 2.0);
  const std::string text = m.render();
  EXPECT_NE(text.find("# TYPE ehatune_http_requests_total counter"), std::string::npos);
  EXPECT_NE(
      text.find("ehatune_http_requests_total{method=\"GET\",route=\"/healthz\",status=\"200\"} 2"),
      std::string::npos);
  EXPECT_NE(
      text.find("ehatune_http_request_duration_seconds_bucket{route=\"/healthz\",le=\"0.001\"} 1"),
      std::string::npos);
  EXPECT_NE(
      text.find("ehatune_http_request_duration_seconds_bucket{route=\"/healthz\",le=\"0.05\"} 2"),
      std::string::npos);
  EXPECT_NE(
      text.find("ehatune_http_request_duration_seconds_bucket{route=\"/v1/jobs\",le=\"1\"} 0"),
      std::string::npos);
  EXPECT_NE(
      text.find("ehatune_http_request_duration_seconds_bucket{route=\"/v1/jobs\",le=\"+Inf\"} 1"),
      std::string::npos);
  EXPECT_NE(text.find("ehatune_http_request_duration_seconds_count{route=\"/v1/jobs\"} 1"),
            std::string::npos);

  ManagerStats s;
  s.jobs.by_status[static_cast<std::size_t>(JobStatus::running)] = 2;
  s.queue_depth = 3;
  s.evaluations_total = 120;
  const std::string jobs = render_job_metrics(s);
  EXPECT_NE(jobs.find("ehatune_jobs{status=\"running\"} 2"), std::string::npos);
  EXPECT_NE(jobs.find("ehatune_queue_depth 3"), std::string::npos);
  EXPECT_NE(jobs.find("ehatune_evaluations_total 120"), std::string::npos);
}

}  // namespace
}  // namespace ehatune::server
