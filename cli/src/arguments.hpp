#pragma once
// What a subcommand was given, after CLI11 (command_line.cpp) has parsed and checked the command
// line: its flags, its options' values (as text) and its positional arguments.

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
  Arguments() = default;
  /// `flags`: the flags given (names without "--"); `options`: name -> value of the options
  /// given; `positional`: the positional arguments in order.
  Arguments(std::set<std::string> flags, std::map<std::string, std::string> options,
            std::vector<std::string> positional)
      : flags_(std::move(flags)),
        options_(std::move(options)),
        positional_(std::move(positional)) {}

  [[nodiscard]] bool flag(const std::string& name) const { return flags_.contains(name); }
  [[nodiscard]] std::optional<std::string> option(const std::string& name) const;
  /// Every option given, by name.
  [[nodiscard]] const std::map<std::string, std::string>& options() const { return options_; }
  /// An option as an unsigned integer, or `fallback`; throws UsageError when not a number.
  [[nodiscard]] std::size_t unsigned_option(const std::string& name, std::size_t fallback) const;
  [[nodiscard]] const std::vector<std::string>& positional() const { return positional_; }

 private:
  std::set<std::string> flags_;
  std::map<std::string, std::string> options_;
  std::vector<std::string> positional_;
};

}  // namespace ehatune::cli
