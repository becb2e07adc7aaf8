#pragma once
// The errors handlers answer with: a status, `{"error": {"code", "message", "path"}}`, and
// sometimes headers (Allow, Retry-After). `path` is a JSON pointer into the request body for
// body errors ("" is the whole body), "query:<name>" or "header:<name>" for a query parameter or
// header, and "" otherwise.

#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "ehatune/wire/documents.hpp"

namespace ehatune::server::detail {

class ApiError : public std::runtime_error {
 public:
  using Headers = std::vector<std::pair<std::string, std::string>>;
  ApiError(int status, std::string code, const std::string& message, std::string path = {},
           Headers headers = {})
      : std::runtime_error(message),
        status_(status),
        code_(std::move(code)),
        path_(std::move(path)),
        headers_(std::move(headers)) {}

  [[nodiscard]] int status() const { return status_; }
  [[nodiscard]] const std::string& code() const { return code_; }
  [[nodiscard]] const std::string& path() const { return path_; }
  [[nodiscard]] const Headers& headers() const { return headers_; }

 private:
  int status_;
  std::string code_;
  std::string path_;
  Headers headers_;
};

/// The error document (wire::doc::to_json(ErrorInfo); the client reads it with error_from_json).
inline nlohmann::json error_body(const std::string& code, const std::string& message,
                                 const std::string& path) {
  return wire::doc::to_json(wire::doc::ErrorInfo{code, message, path});
}

}  // namespace ehatune::server::detail
