#pragma once
// A small parser for `command POSITIONAL... --flag --key value` command lines.

#include <map>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace ehatune::cli {

/// Bad usage: the message says what was wrong.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class Arguments {
 public:
  /// `flags` take no value, `options` take one (`--key value` or `--key=value`).
  Arguments(const std::vector<std::string>& args, std::set<std::string> flags,
            std::set<std::string> options);

  [[nodiscard]] bool flag(const std::string& name) const { return flags_.contains(name); }
  [[nodiscard]] std::optional<std::string> option(const std::string& name) const;
  /// An option as an unsigned integer, or `fallback`; throws UsageError when not a number.
  [[nodiscard]] std::size_t unsigned_option(const std::string& name, std::size_t fallback) const;
  [[nodiscard]] const std::vector<std::string>& positional() const { return positional_; }
  /// Exactly `count` positional arguments, else UsageError naming `what`.
  void expect_positional(std::size_t count, const std::string& what) const;

 private:
  std::set<std::string> flags_;
  std::map<std::string, std::string> options_;
  std::vector<std::string> positional_;
};

}  // namespace ehatune::cli
