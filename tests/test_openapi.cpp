// Must-show 7: the OpenAPI document parses, is OpenAPI 3, and names exactly the routes the server
// registers (routes.hpp, which the server registers from); every $ref resolves.

#include "ehatune/server/openapi.hpp"

#include <algorithm>
#include <set>

#include "ehatune/server/routes.hpp"
#include "server_test_support.hpp"

namespace ehatune::test {
namespace {

std::string lower(std::string_view s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

/// Every "$ref" value in the document.
void collect_refs(const json& j, std::vector<std::string>& out) {
  if (j.is_object()) {
    for (const auto& [key, value] : j.items()) {
      if (key == "$ref" && value.is_string()) out.push_back(value.get<std::string>());
      collect_refs(value, out);
    }
  } else if (j.is_array()) {
    for (const json& v : j) collect_refs(v, out);
  }
}

const json& document() {
  static const json doc = json::parse(server::openapi_document());
  return doc;
}

TEST(OpenApi, ParsesAsAnOpenApi3Document) {
  const json& doc = document();
  EXPECT_TRUE(doc.at("openapi").get<std::string>().starts_with("3."));
  EXPECT_FALSE(doc.at("info").at("title").get<std::string>().empty());
  EXPECT_TRUE(doc.at("paths").is_object());
  EXPECT_TRUE(doc.at("components").at("schemas").contains("Error"));
}

TEST(OpenApi, NamesEveryRegisteredRouteAndNoOther) {
  const json& paths = document().at("paths");
  const std::set<std::string> methods{"get",     "put",  "post",  "delete",
                                      "options", "head", "patch", "trace"};
  std::set<std::pair<std::string, std::string>> documented;
  std::set<std::string> operation_ids;
  for (const auto& [path, item] : paths.items()) {
    for (const auto& [key, operation] : item.items()) {
      if (!methods.contains(key)) continue;
      documented.emplace(path, key);
      operation_ids.insert(operation.at("operationId").get<std::string>());
      EXPECT_TRUE(operation.at("responses").is_object()) << path << " " << key;
    }
  }
  std::set<std::pair<std::string, std::string>> registered;
  for (const server::Route& r : server::routes()) {
    registered.emplace(std::string(r.path), lower(r.method));
    EXPECT_TRUE(operation_ids.contains(std::string(r.operation_id))) << r.operation_id;
    const json& op = paths.at(std::string(r.path)).at(lower(r.method));
    EXPECT_EQ(op.at("operationId"), r.operation_id);
  }
  EXPECT_EQ(documented, registered);
  EXPECT_EQ(operation_ids.size(), server::routes().size());
}

TEST(OpenApi, EveryReferenceResolves) {
  const json& doc = document();
  std::vector<std::string> refs;
  collect_refs(doc, refs);
  EXPECT_GT(refs.size(), 20u);
  for (const std::string& ref : refs) {
    ASSERT_TRUE(ref.starts_with("#/")) << ref;
    EXPECT_TRUE(doc.contains(json::json_pointer(ref.substr(1)))) << ref;
  }
}

TEST(OpenApi, TheServerServesTheDocumentAndItsRoutesAnswer) {
  TestServer server;
  auto client = server.client();
  const auto r = client.Get("/v1/openapi.json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(json::parse(r->body), document());
  // Every documented GET path without parameters answers something other than 404/405.
  for (const server::Route& route : server::routes()) {
    if (route.method != "GET" || route.path.find('{') != std::string_view::npos) continue;
    const auto answer = client.Get(std::string(route.path).c_str());
    ASSERT_TRUE(answer) << route.path;
    EXPECT_EQ(answer->status, 200) << route.path;
  }
}

TEST(Routes, PatternsAndAllowedMethodsComeFromTheTable) {
  EXPECT_EQ(server::path_pattern("/v1/jobs/{id}/history"), "/v1/jobs/([^/]+)/history");
  EXPECT_EQ(server::path_pattern("/v1/openapi.json"), "/v1/openapi\\.json");
  EXPECT_EQ(server::allowed_methods("/v1/jobs"), (std::vector<std::string>{"POST", "GET"}));
  EXPECT_EQ(server::allowed_methods("/v1/jobs/{id}"), (std::vector<std::string>{"GET", "DELETE"}));
  EXPECT_EQ(server::match_route_path("/v1/jobs/job-7/result"), "/v1/jobs/{id}/result");
  EXPECT_EQ(server::match_route_path("/v1/jobs/job-7/nothing"), "");
  EXPECT_EQ(server::match_route_path("/v1/openapiXjson"), "");
}

}  // namespace
}  // namespace ehatune::test
