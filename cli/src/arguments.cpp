#include "arguments.hpp"

#include <charconv>

namespace ehatune::cli {

Arguments::Arguments(const std::vector<std::string>& args, std::set<std::string> flags,
                     std::set<std::string> options) {
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a.size() > 2 && a.starts_with("--")) {
      std::string name = a.substr(2);
      std::optional<std::string> value;
      if (const auto eq = name.find('='); eq != std::string::npos) {
        value = name.substr(eq + 1);
        name = name.substr(0, eq);
      }
      if (flags.contains(name)) {
        if (value) throw UsageError("--" + name + " takes no value");
        flags_.insert(name);
      } else if (options.contains(name)) {
        if (!value) {
          if (i + 1 >= args.size()) throw UsageError("--" + name + " needs a value");
          value = args[++i];
        }
        options_[name] = *value;
      } else {
        throw UsageError("unknown option --" + name);
      }
    } else {
      positional_.push_back(a);
    }
  }
}

std::optional<std::string> Arguments::option(const std::string& name) const {
  const auto it = options_.find(name);
  if (it == options_.end()) return std::nullopt;
  return it->second;
}

std::size_t Arguments::unsigned_option(const std::string& name, std::size_t fallback) const {
  const auto v = option(name);
  if (!v) return fallback;
  std::size_t out = 0;
  const auto [ptr, ec] = std::from_chars(v->data(), v->data() + v->size(), out);
  if (ec != std::errc() || ptr != v->data() + v->size()) {
    throw UsageError("--" + name + " expects a non-negative integer, got \"" + *v + "\"");
  }
  return out;
}

void Arguments::expect_positional(std::size_t count, const std::string& what) const {
  if (positional_.size() != count) {
    throw UsageError("expected " + what + ", got " + std::to_string(positional_.size()) +
                     " argument(s)");
  }
}

}  // namespace ehatune::cli
