#pragma once
/// @file result.hpp
/// What every client call returns: a value or a ClientError, never an exception for an expected
/// failure (a server that is down, a bad spec, a job that is not finished).

#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <variant>

namespace ehatune::client {

/// Why a call failed.
enum class ErrorKind {
  transport,    ///< no answer: connection refused, reset, DNS, TLS (`code` names it)
  http,         ///< the server answered an error status (`http_status`, and its `code`, `path`)
  protocol,     ///< the server answered something that is not the API's JSON
  timeout,      ///< the call's deadline passed (ClientOptions::timeout, or wait's timeout)
  interrupted,  ///< the caller asked to stop (WaitOptions::should_stop)
};
[[nodiscard]] std::string_view to_string(ErrorKind kind);

/// A failed call, as a value to branch on.
struct ClientError {
  ErrorKind kind = ErrorKind::transport;
  int http_status = 0;  ///< the HTTP status for `http` (and for `protocol` when there was one)
  /// The server's `error.code` for `http` ("out_of_range", "job_not_found", "queue_full", ...);
  /// for `transport` the connection failure ("connection", "read", "write",
  /// "connection_timeout", "ssl_connection", ...); "timeout" (a call's deadline), "wait_timeout"
  /// (wait()'s deadline), "interrupted", "bad_json" or "unexpected_document" otherwise.
  std::string code;
  std::string message;  ///< for people
  /// The server's `error.path`: a JSON pointer into the request body ("/tuner/particles"),
  /// "query:<name>" or "header:<name>"; empty when it named none.
  std::string path;
  std::optional<int> retry_after_seconds;  ///< the last answer's Retry-After, if any
  int attempts = 0;                        ///< requests sent (1 + retries)

  /// One line: "HTTP 400 out_of_range at /tuner/particles: ...", "transport (connection): ...".
  [[nodiscard]] std::string describe() const;
};

/// Thrown only by Result::value() on an error result: a programming error, not a failure.
class BadResultAccess : public std::logic_error {
 public:
  explicit BadResultAccess(const ClientError& error)
      : std::logic_error("Result::value() called on an error: " + error.describe()) {}
};

/// A value of type T or a ClientError.
template <class T>
class [[nodiscard]] Result {
 public:
  Result(T value) : v_(std::in_place_index<0>, std::move(value)) {}            // NOLINT: implicit
  Result(ClientError error) : v_(std::in_place_index<1>, std::move(error)) {}  // NOLINT

  [[nodiscard]] bool ok() const { return v_.index() == 0; }
  explicit operator bool() const { return ok(); }

  /// The value; throws BadResultAccess when this is an error.
  [[nodiscard]] const T& value() const& {
    check();
    return std::get<0>(v_);
  }
  [[nodiscard]] T& value() & {
    check();
    return std::get<0>(v_);
  }
  [[nodiscard]] T&& value() && {
    check();
    return std::get<0>(std::move(v_));
  }
  const T& operator*() const& { return value(); }
  const T* operator->() const { return &value(); }

  /// The error; a default ClientError when this holds a value.
  [[nodiscard]] const ClientError& error() const {
    static const ClientError none{};
    return ok() ? none : std::get<1>(v_);
  }

 private:
  void check() const {
    if (!ok()) throw BadResultAccess(std::get<1>(v_));
  }
  std::variant<T, ClientError> v_;
};

}  // namespace ehatune::client
