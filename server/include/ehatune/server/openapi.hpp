#pragma once
/// @file openapi.hpp
/// The OpenAPI 3 document of the HTTP API (server/openapi.json, compiled in), served at
/// GET /v1/openapi.json. A test checks that it names exactly the routes of routes.hpp.

#include <string_view>

namespace ehatune::server {

[[nodiscard]] std::string_view openapi_document();

}  // namespace ehatune::server
