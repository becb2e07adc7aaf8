// Bearer-token authentication: with tokens configured, every /v1 route of the route table
// answers 401 without a token, 403 with a wrong one and its normal success with a good one;
// /healthz, /readyz and /metrics stay open. Also the token comparison and the tokens file.

#include "auth.hpp"

#include <regex>

#include "ehatune/server/config_file.hpp"
#include "ehatune/server/routes.hpp"
#include "server_test_support.hpp"
#include "store_test_support.hpp"

namespace ehatune::test {
namespace {

using server::detail::BearerAuth;
using server::detail::constant_time_equal;

const std::string kToken = "lab-token-0123456789abcdef";
const std::string kOtherToken = "second.token_0123456789+/=";

TEST(ConstantTimeEqual, ComparesContentAndLength) {
  EXPECT_TRUE(constant_time_equal("abcdef", "abcdef"));
  EXPECT_FALSE(constant_time_equal("abcdef", "abcdeg"));
  EXPECT_FALSE(constant_time_equal("abcdef", "abcde"));
  EXPECT_FALSE(constant_time_equal("abcdef", "abcdefabcdef"));  // cycled a must not match
  EXPECT_FALSE(constant_time_equal("abc", ""));
  EXPECT_TRUE(constant_time_equal("", ""));
}

TEST(BearerAuth, ReadsTheAuthorizationHeader) {
  const BearerAuth off({});
  EXPECT_FALSE(off.enabled());
  EXPECT_EQ(off.check(""), BearerAuth::Verdict::allowed);
  const BearerAuth auth({kToken, kOtherToken});
  EXPECT_EQ(auth.check(""), BearerAuth::Verdict::missing);
  EXPECT_EQ(auth.check("Bearer"), BearerAuth::Verdict::missing);
  EXPECT_EQ(auth.check("Bearer   "), BearerAuth::Verdict::missing);
  EXPECT_EQ(auth.check("Basic " + kToken), BearerAuth::Verdict::missing);
  EXPECT_EQ(auth.check("Bearer" + kToken), BearerAuth::Verdict::missing);
  EXPECT_EQ(auth.check("Bearer " + kToken), BearerAuth::Verdict::allowed);
  EXPECT_EQ(auth.check("bearer  " + kOtherToken + " "), BearerAuth::Verdict::allowed);
  EXPECT_EQ(auth.check("Bearer " + kToken + "x"), BearerAuth::Verdict::invalid);
  EXPECT_EQ(auth.check("Bearer " + kToken.substr(1)), BearerAuth::Verdict::invalid);
  EXPECT_TRUE(BearerAuth::protects("/v1/jobs"));
  EXPECT_TRUE(BearerAuth::protects("/v1"));
  EXPECT_TRUE(BearerAuth::protects("/v1/nonexistent"));
  EXPECT_FALSE(BearerAuth::protects("/v10/jobs"));
  EXPECT_FALSE(BearerAuth::protects("/healthz"));
  EXPECT_FALSE(BearerAuth::protects("/metrics"));
}

TEST(BearerAuth, ReplacedTokensAreInForceForTheNextCheckAndOnStaysOn) {
  BearerAuth auth({kToken});
  auth.replace({kOtherToken});
  EXPECT_EQ(auth.check("Bearer " + kToken), BearerAuth::Verdict::invalid);
  EXPECT_EQ(auth.check("Bearer " + kOtherToken), BearerAuth::Verdict::allowed);
  EXPECT_THROW(auth.replace({}), std::invalid_argument);
  EXPECT_TRUE(auth.enabled());
  EXPECT_EQ(auth.check("Bearer " + kOtherToken), BearerAuth::Verdict::allowed);
}

TEST(AuthTokensFile, OneTokenPerLineWithCommentsAndClearErrors) {
  TempDir dir;
  const std::string path = dir.file("tokens");
  write_bytes(path, "# lab tokens\n\n" + kToken + "\n  " + kOtherToken + "  \r\n");
  EXPECT_EQ(server::load_auth_tokens(path), (std::vector<std::string>{kToken, kOtherToken}));
  const auto error = [&](const std::string& text) {
    write_bytes(path, text);
    try {
      (void)server::load_auth_tokens(path);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("loaded");
  };
  EXPECT_NE(error("# nothing\n\n").find("no tokens"), std::string::npos);
  const std::string short_token = error(kToken + "\nshort\n");
  EXPECT_NE(short_token.find(path + ":2"), std::string::npos) << short_token;
  EXPECT_EQ(short_token.find("short"), std::string::npos) << "a token was printed";
  EXPECT_NE(error("has a space 0123456789abcdef\n").find(":1"), std::string::npos);
  EXPECT_NE(error("x").find("16 to 4096"), std::string::npos);
  std::filesystem::remove(path);
  EXPECT_THROW((void)server::load_auth_tokens(path), std::invalid_argument);
}

json get_json_with(httplib::Client& c, const std::string& path, const httplib::Headers& h) {
  return body_of(c.Get(path.c_str(), h));
}

/// Polls a job (with a token) until it has `status`.
void wait_for_status(httplib::Client& c, const std::string& id, const std::string& status,
                     const httplib::Headers& h) {
  const auto deadline = std::chrono::steady_clock::now() + 60s;
  while (get_json_with(c, "/v1/jobs/" + id, h).at("status") != status) {
    ASSERT_LT(std::chrono::steady_clock::now(), deadline) << id << " never " << status;
    std::this_thread::sleep_for(10ms);
  }
}

/// A request of every route of the table, and the status it answers with a good token.
struct RouteCall {
  const server::Route* route;
  std::string path;
  std::string body;
  int success;
};

httplib::Result call(httplib::Client& c, const RouteCall& r, const httplib::Headers& headers) {
  if (r.route->method == "POST") return c.Post(r.path.c_str(), headers, r.body, "application/json");
  if (r.route->method == "DELETE") return c.Delete(r.path.c_str(), headers);
  return c.Get(r.path.c_str(), headers);
}

TEST(Authentication, EveryV1RouteNeedsAGoodTokenAndTheProbesStayOpen) {
  server::ServerConfig config = test_config();
  config.auth_tokens = {kToken, kOtherToken};
  TestServer server(config);
  auto client = server.client();
  const httplib::Headers good{{"Authorization", "Bearer " + kToken}};
  const httplib::Headers good2{{"Authorization", "Bearer " + kOtherToken}};
  const httplib::Headers bad{{"Authorization", "Bearer not-the-token-0123456789"}};

  // A finished job for the reads, a cancelled one for DELETE (200 when cancelled again).
  const std::string finished = submit(client, small_spec(2, 2, 0.02), good);
  const std::string cancelled = submit(client, small_spec(4, 10000, 0.05), good);
  ASSERT_FALSE(finished.empty() || cancelled.empty());
  wait_for_status(client, finished, "succeeded", good);
  wait_for_status(client, cancelled, "running", good);
  ASSERT_EQ(client.Delete(("/v1/jobs/" + cancelled).c_str(), good)->status, 202);
  wait_for_status(client, cancelled, "cancelled", good);

  std::vector<RouteCall> calls;
  for (const server::Route& r : server::routes()) {
    RouteCall c{&r, std::string(r.path), "", 200};
    const std::string id = r.operation == server::Operation::cancel_job ? cancelled : finished;
    c.path = std::regex_replace(c.path, std::regex("\\{id\\}"), id);
    switch (r.operation) {
      case server::Operation::create_job:
        c.body = small_spec(2, 2, 0.02).dump();
        c.success = 201;
        break;
      case server::Operation::simulate:
      case server::Operation::ziegler_nichols:
        c.body = json{{"simulation", {{"duration", 0.1}}}}.dump();
        break;
      default:
        break;
    }
    calls.push_back(c);
  }
  ASSERT_EQ(calls.size(), server::routes().size());
  for (const RouteCall& c : calls) {
    const std::string what = std::string(c.route->method) + " " + c.path;
    const bool open = !BearerAuth::protects(c.route->path);
    const auto none = call(client, c, {});
    const auto wrong = call(client, c, bad);
    const auto right = call(client, c, good);
    ASSERT_TRUE(none && wrong && right) << what;
    if (open) {
      EXPECT_EQ(none->status, 200) << what;
      EXPECT_EQ(wrong->status, 200) << what;
    } else {
      EXPECT_EQ(none->status, 401) << what;
      EXPECT_EQ(none->get_header_value("WWW-Authenticate").rfind("Bearer", 0), 0u) << what;
      EXPECT_EQ(json::parse(none->body).at("error").at("code"), "unauthorized") << what;
      EXPECT_EQ(wrong->status, 403) << what;
      EXPECT_EQ(json::parse(wrong->body).at("error").at("code"), "forbidden") << what;
    }
    EXPECT_EQ(right->status, c.success) << what << ": " << right->body;
  }
  // Either configured token works; unknown /v1 paths do not reveal themselves without one.
  EXPECT_EQ(client.Get("/v1/jobs", good2)->status, 200);
  EXPECT_EQ(client.Get("/v1/nonexistent")->status, 401);
  EXPECT_EQ(client.Get("/v1/nonexistent", good)->status, 404);
}

TEST(Authentication, OffWithoutTokens) {
  TestServer server;
  auto client = server.client();
  EXPECT_EQ(client.Get("/v1/jobs")->status, 200);
  EXPECT_EQ(client.Get("/v1/jobs", {{"Authorization", "Bearer whatever-0123456789"}})->status, 200);
}

}  // namespace
}  // namespace ehatune::test
