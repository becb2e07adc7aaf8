#include "arguments.hpp"

#include <charconv>

namespace ehatune::cli {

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

}  // namespace ehatune::cli
