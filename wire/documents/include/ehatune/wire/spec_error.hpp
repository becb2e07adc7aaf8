#pragma once
/// @file spec_error.hpp
/// The error a bad job spec raises: which JSON path, and why.

#include <stdexcept>
#include <string>

namespace ehatune::wire {

/// A rejected spec. `path()` is a JSON pointer ("/tuner/bounds/kp"; "" for the document root),
/// `code()` a stable machine-readable reason ("unknown_key", "wrong_type", "out_of_range",
/// "invalid_value", "missing_key", "over_limit", "malformed_json").
class SpecError : public std::runtime_error {
 public:
  SpecError(std::string code, std::string path, const std::string& message)
      : std::runtime_error(message), code_(std::move(code)), path_(std::move(path)) {}

  [[nodiscard]] const std::string& code() const { return code_; }
  [[nodiscard]] const std::string& path() const { return path_; }

 private:
  std::string code_;
  std::string path_;
};

}  // namespace ehatune::wire
