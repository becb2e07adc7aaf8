#pragma once
// Bearer-token authentication of the /v1 routes. With tokens configured, a request to a path
// under /v1 needs `Authorization: Bearer <token>` with one of them: without one (or with another
// scheme) it is answered 401 with `WWW-Authenticate: Bearer realm="ehatune"`, with a token that
// is not configured 403. Tokens are compared in constant time (the time depends on the length
// of the presented token only, never on where it differs), against every configured token.
// /healthz, /readyz and /metrics stay open (probes and scrapers; they reveal no job data).
// The tokens can be replaced while requests are checked (`ehatune serve` on SIGHUP); a request
// is checked against the set in force when it arrives.

#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

namespace ehatune::server::detail {

/// a == b, in time that depends on b.size() only.
[[nodiscard]] bool constant_time_equal(std::string_view a, std::string_view b);

class BearerAuth {
 public:
  enum class Verdict { allowed, missing, invalid };

  /// No tokens: authentication is off and every request is allowed.
  explicit BearerAuth(std::vector<std::string> tokens)
      : tokens_(std::make_shared<const std::vector<std::string>>(std::move(tokens))) {}

  [[nodiscard]] bool enabled() const { return !current()->empty(); }
  /// Puts `tokens` in force for the requests checked from now on. Authentication that is on
  /// stays on: an empty set is refused (std::invalid_argument), as it is at start.
  void replace(std::vector<std::string> tokens);
  /// True for the paths that need a token: "/v1" and everything under "/v1/".
  [[nodiscard]] static bool protects(std::string_view path);
  /// The verdict on a request to a protected path; `authorization` is the header's value (empty
  /// when absent).
  [[nodiscard]] Verdict check(std::string_view authorization) const;

 private:
  [[nodiscard]] std::shared_ptr<const std::vector<std::string>> current() const;

  mutable std::mutex mutex_;  // guards the pointer only; a set of tokens is never changed
  std::shared_ptr<const std::vector<std::string>> tokens_;
};

}  // namespace ehatune::server::detail
