// The dashboard's side of the service, in-process on an ephemeral loopback port: the page and its
// compiled-in assets (media types, ETag and 304, no-cache, CSP), the default-spec endpoint, and
// the export formats of result and history as the wire formatters write them.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <sstream>

#include "ehatune/wire/export_formats.hpp"
#include "ehatune/wire/job_spec_json.hpp"
#include "server_test_support.hpp"

namespace ehatune::test {
namespace {

std::string file_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  EXPECT_TRUE(in) << path;
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(DashboardServer, ServesThePageAndItsAssetsAsBuilt) {
  TestServer server;
  auto client = server.client();
  const struct {
    const char* path;
    std::string file;
    const char* type;
  } assets[] = {
      {"/", EHATUNE_SOURCE_DIR "/server/ui/index.html", "text/html; charset=utf-8"},
      {"/ui/app.js", EHATUNE_SOURCE_DIR "/server/ui/app.js", "text/javascript; charset=utf-8"},
      {"/ui/api.js", EHATUNE_SOURCE_DIR "/server/ui/api.js", "text/javascript; charset=utf-8"},
      {"/ui/charts.js", EHATUNE_SOURCE_DIR "/server/ui/charts.js",
       "text/javascript; charset=utf-8"},
      {"/ui/style.css", EHATUNE_SOURCE_DIR "/server/ui/style.css", "text/css; charset=utf-8"},
      {"/ui/favicon.svg", EHATUNE_SOURCE_DIR "/server/ui/favicon.svg", "image/svg+xml"},
      {"/ui/chart.min.js", EHATUNE_CHARTJS, "text/javascript; charset=utf-8"},
  };
  for (const auto& a : assets) {
    const auto r = client.Get(a.path);
    ASSERT_TRUE(r) << a.path;
    EXPECT_EQ(r->status, 200) << a.path;
    EXPECT_EQ(r->body, file_text(a.file)) << a.path;
    EXPECT_EQ(r->get_header_value("Content-Type"), a.type) << a.path;
    EXPECT_EQ(r->get_header_value("Cache-Control"), "no-cache") << a.path;
    EXPECT_EQ(r->get_header_value("X-Content-Type-Options"), "nosniff") << a.path;
    const std::string etag = r->get_header_value("ETag");
    ASSERT_EQ(etag.size(), 18u) << a.path << ": " << etag;  // "<16 hex digits>"
    const auto again = client.Get(a.path, {{"If-None-Match", etag}});
    ASSERT_TRUE(again);
    EXPECT_EQ(again->status, 304) << a.path;
    EXPECT_TRUE(again->body.empty());
    const auto stale = client.Get(a.path, {{"If-None-Match", "\"0000000000000000\""}});
    ASSERT_TRUE(stale);
    EXPECT_EQ(stale->status, 200) << a.path;
  }
  const auto page = client.Get("/");
  EXPECT_NE(page->get_header_value("Content-Security-Policy").find("default-src 'self'"),
            std::string::npos);
  // Query strings do not change the page; unknown assets are 404 in the error shape.
  EXPECT_EQ(client.Get("/?view=jobs")->body, page->body);
  const auto missing = client.Get("/ui/nothing.js");
  ASSERT_TRUE(missing);
  EXPECT_EQ(missing->status, 404);
  EXPECT_EQ(json::parse(missing->body).at("error").at("code"), "not_found");
  EXPECT_EQ(client.Post("/", "{}", "application/json")->status, 405);
  server.stop();
  // Assets are logged under one route, not as unmatched.
  EXPECT_NE(server.access_log().find(R"("route":"/ui/{asset}")"), std::string::npos);
}

TEST(DashboardServer, DefaultSpecIsWhatEhatuneSpecPrints) {
  TestServer server;
  auto client = server.client();
  const json spec = get_json(client, "/v1/spec/default");
  EXPECT_EQ(spec, wire::to_json(JobSpec{}));
  EXPECT_EQ(wire::to_json(wire::parse_job_spec(spec)), spec);  // a valid, complete spec
  EXPECT_EQ(client.Get("/v1/spec/default?x=1")->status, 400);
}

TEST(DashboardServer, ResultAndHistoryExports) {
  TestServer server;
  auto client = server.client();
  json spec = small_spec(4, 3, 0.02);
  spec["name"] = "exports";
  const std::string id = submit(client, spec);
  ASSERT_FALSE(id.empty());
  ASSERT_EQ(wait_until_finished(client, id).at("status"), "succeeded");
  const json job = get_json(client, "/v1/jobs/" + id);
  const json result = get_json(client, "/v1/jobs/" + id + "/result");
  const wire::GainsSource source{id, "exports"};

  const auto get = [&](const std::string& path, const std::string& type,
                       const std::string& filename) {
    const auto r = client.Get(path.c_str());
    EXPECT_TRUE(r) << path;
    if (!r) return std::string();
    EXPECT_EQ(r->status, 200) << path << ": " << r->body;
    EXPECT_EQ(r->get_header_value("Content-Type"), type) << path;
    EXPECT_EQ(r->get_header_value("Content-Disposition"),
              "attachment; filename=\"" + filename + "\"")
        << path;
    return r->body;
  };
  const std::string base = "/v1/jobs/" + id;
  EXPECT_EQ(get(base + "/result?format=csv", "text/csv; charset=utf-8", id + "-trace.csv"),
            wire::trace_csv(result));
  EXPECT_EQ(get(base + "/result?format=c", "text/x-c; charset=utf-8", id + "-gains.h"),
            wire::gains_c_header(result, job.at("spec"), source));
  EXPECT_EQ(get(base + "/result?format=st", "text/plain; charset=utf-8", id + "-gains.st"),
            wire::gains_structured_text(result, job.at("spec"), source));
  EXPECT_EQ(get_json(client, base + "/result?format=json"), result);
  const std::string history =
      get(base + "/history?format=csv", "text/csv; charset=utf-8", id + "-history.csv");
  EXPECT_EQ(history, wire::history_csv(result.at("history"), {"kp", "ki", "kd"}));
  // ?since= applies to the CSV too: only the last iteration.
  const auto tail = client.Get((base + "/history?format=csv&since=2").c_str());
  ASSERT_TRUE(tail);
  EXPECT_EQ(tail->body,
            wire::history_csv(json::array({result.at("history").at(2)}), {"kp", "ki", "kd"}));
  // One CSV row per trace sample, as the JSON has.
  const std::string trace = wire::trace_csv(result);
  EXPECT_EQ(static_cast<std::size_t>(std::count(trace.begin(), trace.end(), '\n')),
            result.at("trace").at("t").size() + 1);

  for (const char* bad : {"/result?format=xml", "/result?format=", "/history?format=c"}) {
    const auto r = client.Get((base + bad).c_str());
    ASSERT_TRUE(r) << bad;
    EXPECT_EQ(r->status, 400) << bad;
    EXPECT_EQ(json::parse(r->body).at("error").at("path"), "query:format") << bad;
  }
}

TEST(DashboardServer, ExportsOfAnUnfinishedJobAre409LikeTheResult) {
  TestServer server;
  auto client = server.client();
  const std::string id = submit(client, small_spec(4, 10000, 0.05));
  wait_for_job(client, id, [](const json& j) { return j.at("status") == "running"; });
  const auto r = client.Get(("/v1/jobs/" + id + "/result?format=csv").c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 409);
  EXPECT_EQ(json::parse(r->body).at("error").at("code"), "job_not_finished");
  ASSERT_EQ(client.Delete(("/v1/jobs/" + id).c_str())->status, 202);
  wait_until_finished(client, id);
}

}  // namespace
}  // namespace ehatune::test
