#include "ehatune/server/config.hpp"

#include <charconv>
#include <limits>
#include <stdexcept>

namespace ehatune::server {

namespace {

std::uint64_t parse_unsigned(std::string_view value, std::uint64_t max, std::string_view source) {
  std::uint64_t out = 0;
  const auto [ptr, ec] = std::from_chars(value.data(), value.data() + value.size(), out);
  if (value.empty() || ec != std::errc() || ptr != value.data() + value.size() || out > max) {
    throw std::invalid_argument(std::string(source) + ": expected an integer in [0, " +
                                std::to_string(max) + "], got \"" + std::string(value) + "\"");
  }
  return out;
}

}  // namespace

const std::vector<std::string>& setting_names() {
  static const std::vector<std::string> names{"host", "port", "threads", "max-running-jobs",
                                              "queue-limit"};
  return names;
}

void apply_setting(ServerConfig& config, std::string_view name, std::string_view value,
                   std::string_view source) {
  if (name == "host") {
    if (value.empty()) throw std::invalid_argument(std::string(source) + ": empty host");
    config.host = std::string(value);
  } else if (name == "port") {
    config.port = static_cast<std::uint16_t>(parse_unsigned(value, 65535, source));
  } else if (name == "threads") {
    config.threads = parse_unsigned(value, 4096, source);
  } else if (name == "max-running-jobs") {
    config.max_running_jobs = parse_unsigned(value, 1024, source);
    if (config.max_running_jobs == 0) {
      throw std::invalid_argument(std::string(source) + ": at least 1 job must be able to run");
    }
  } else if (name == "queue-limit") {
    config.queue_limit = parse_unsigned(value, 1'000'000, source);
  } else {
    throw std::invalid_argument("unknown setting \"" + std::string(name) + "\"");
  }
}

std::string environment_variable(std::string_view name) {
  std::string out = "EHATUNE_";
  for (char c : name) {
    out += c == '-' ? '_' : static_cast<char>(c >= 'a' && c <= 'z' ? c - 'a' + 'A' : c);
  }
  return out;
}

void apply_environment(ServerConfig& config,
                       const std::function<const char*(const char*)>& lookup) {
  for (const std::string& name : setting_names()) {
    const std::string variable = environment_variable(name);
    if (const char* value = lookup(variable.c_str())) {
      apply_setting(config, name, value, variable);
    }
  }
}

void validate(const ServerConfig& config) {
  if (config.host.empty()) throw std::invalid_argument("host: empty");
  if (config.max_running_jobs == 0) throw std::invalid_argument("max-running-jobs: must be >= 1");
  if (config.max_body_bytes == 0) throw std::invalid_argument("max_body_bytes: must be >= 1");
  if (config.http_threads == 0) throw std::invalid_argument("http_threads: must be >= 1");
}

}  // namespace ehatune::server
