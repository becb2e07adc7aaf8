#include "ehatune/server/config.hpp"

#include "ehatune/server/postgres_job_store.hpp"

#include <charconv>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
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

/// A finite number of seconds >= 0 ("0.5").
double parse_seconds(std::string_view value, std::string_view source) {
  double out = 0.0;
  const auto [ptr, ec] = std::from_chars(value.data(), value.data() + value.size(), out);
  if (value.empty() || ec != std::errc() || ptr != value.data() + value.size() ||
      !std::isfinite(out) || out < 0.0) {
    throw std::invalid_argument(std::string(source) +
                                ": expected a number of seconds >= 0, got \"" + std::string(value) +
                                "\"");
  }
  return out;
}

/// A whole number with a unit: "30d", "12h", "15m", "90s"; "0" keeps jobs forever.
std::chrono::seconds parse_duration(std::string_view value, std::string_view source) {
  const auto bad = [&] {
    return std::invalid_argument(std::string(source) +
                                 ": expected a duration such as 30d, 12h, 15m or 90s (0: "
                                 "forever), got \"" +
                                 std::string(value) + "\"");
  };
  if (value == "0") return std::chrono::seconds(0);
  if (value.size() < 2) throw bad();
  std::uint64_t unit = 0;
  switch (value.back()) {
    case 's':
      unit = 1;
      break;
    case 'm':
      unit = 60;
      break;
    case 'h':
      unit = 3600;
      break;
    case 'd':
      unit = 86400;
      break;
    default:
      throw bad();
  }
  const std::string_view digits = value.substr(0, value.size() - 1);
  std::uint64_t n = 0;
  const auto [ptr, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), n);
  if (ec != std::errc() || ptr != digits.data() + digits.size() || n > 3'200'000'000 / unit) {
    throw bad();
  }
  return std::chrono::seconds(static_cast<std::int64_t>(n * unit));
}

std::string format_duration(std::chrono::seconds d) {
  const auto s = d.count();
  if (s == 0) return "0";
  if (s % 86400 == 0) return std::to_string(s / 86400) + "d";
  if (s % 3600 == 0) return std::to_string(s / 3600) + "h";
  if (s % 60 == 0) return std::to_string(s / 60) + "m";
  return std::to_string(s) + "s";
}

}  // namespace

const std::vector<std::string>& setting_names() {
  static const std::vector<std::string> names{"host",
                                              "port",
                                              "threads",
                                              "max-running-jobs",
                                              "queue-limit",
                                              "data-dir",
                                              "db",
                                              "checkpoint-every",
                                              "checkpoint-seconds",
                                              "retention",
                                              "auth-tokens",
                                              "max-connections",
                                              "max-event-streams",
                                              "header-timeout",
                                              "keep-alive-timeout",
                                              "io-timeout",
                                              "http-workers",
                                              "tls-cert",
                                              "tls-key",
                                              "worker-nice",
                                              "lease-seconds",
                                              "replica-id",
                                              "db-password"};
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
  } else if (name == "data-dir" || name == "db" || name == "auth-tokens") {
    if (value.empty()) throw std::invalid_argument(std::string(source) + ": empty path");
    (name == "data-dir" ? config.data_dir
     : name == "db"     ? config.db
                        : config.auth_tokens_file) = std::string(value);
  } else if (name == "checkpoint-every") {
    config.checkpoint_every = parse_unsigned(value, 1'000'000, source);
  } else if (name == "checkpoint-seconds") {
    config.checkpoint_seconds = parse_seconds(value, source);
  } else if (name == "retention") {
    config.retention = parse_duration(value, source);
  } else if (name == "max-connections" || name == "max-event-streams") {
    const std::size_t n = parse_unsigned(value, 1'000'000, source);
    if (n == 0) throw std::invalid_argument(std::string(source) + ": must be at least 1");
    (name == "max-connections" ? config.max_connections : config.max_event_streams) = n;
  } else if (name == "header-timeout" || name == "keep-alive-timeout" || name == "io-timeout") {
    const double s = parse_seconds(value, source);
    if (!(s >= 0.001) || s > 3600.0) {
      throw std::invalid_argument(std::string(source) +
                                  ": expected seconds in [0.001, 3600], got \"" +
                                  std::string(value) + "\"");
    }
    (name == "header-timeout"       ? config.header_timeout
     : name == "keep-alive-timeout" ? config.keep_alive_timeout
                                    : config.io_timeout) = s;
  } else if (name == "http-workers") {
    config.http_workers = parse_unsigned(value, 256, source);
  } else if (name == "tls-cert" || name == "tls-key") {
    if (value.empty()) throw std::invalid_argument(std::string(source) + ": empty path");
    (name == "tls-cert" ? config.tls_cert : config.tls_key) = std::string(value);
  } else if (name == "worker-nice") {
    config.worker_idle = value == "idle";
    if (!config.worker_idle) {
      config.worker_nice = static_cast<int>(parse_unsigned(value, 19, source));
    }
  } else if (name == "lease-seconds") {
    config.lease_seconds = parse_seconds(value, source);
    if (config.lease_seconds < 0.3 || config.lease_seconds > 3600.0) {
      throw std::invalid_argument(std::string(source) + ": expected seconds in [0.3, 3600], got \"" +
                                  std::string(value) + "\"");
    }
  } else if (name == "replica-id" || name == "db-password") {
    (name == "replica-id" ? config.replica_id : config.db_password) = std::string(value);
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
  if (config.checkpoint_every == 0 && !(config.checkpoint_seconds > 0.0)) {
    throw std::invalid_argument("checkpoint-every 0 needs checkpoint-seconds > 0");
  }
  if (config.max_connections == 0 || config.max_event_streams == 0) {
    throw std::invalid_argument("max-connections and max-event-streams: must be >= 1");
  }
  if (config.tls_cert.empty() != config.tls_key.empty()) {
    throw std::invalid_argument(config.tls_cert.empty() ? "tls-key needs tls-cert as well"
                                                        : "tls-cert needs tls-key as well");
  }
  if (config.worker_nice < 0 || config.worker_nice > 19) {
    throw std::invalid_argument("worker-nice: must be in [0, 19]");
  }
}

std::string setting_value(const ServerConfig& config, std::string_view name) {
  if (name == "host") return config.host;
  if (name == "port") return std::to_string(config.port);
  if (name == "threads") return std::to_string(config.threads);
  if (name == "max-running-jobs") return std::to_string(config.max_running_jobs);
  if (name == "queue-limit") return std::to_string(config.queue_limit);
  if (name == "data-dir") return config.data_dir;
  if (name == "db") return redact_postgres_uri(config.db);  // a password in the URI: never shown
  if (name == "checkpoint-every") return std::to_string(config.checkpoint_every);
  if (name == "checkpoint-seconds") return nlohmann::json(config.checkpoint_seconds).dump();
  if (name == "retention") return format_duration(config.retention);
  if (name == "auth-tokens") return config.auth_tokens_file;
  if (name == "max-connections") return std::to_string(config.max_connections);
  if (name == "max-event-streams") return std::to_string(config.max_event_streams);
  if (name == "header-timeout") return nlohmann::json(config.header_timeout).dump();
  if (name == "keep-alive-timeout") return nlohmann::json(config.keep_alive_timeout).dump();
  if (name == "io-timeout") return nlohmann::json(config.io_timeout).dump();
  if (name == "http-workers") return std::to_string(config.http_workers);
  if (name == "tls-cert") return config.tls_cert;
  if (name == "tls-key") return config.tls_key;
  if (name == "worker-nice") {
    return config.worker_idle ? std::string("idle") : std::to_string(config.worker_nice);
  }
  if (name == "lease-seconds") return nlohmann::json(config.lease_seconds).dump();
  if (name == "replica-id") return config.replica_id;
  if (name == "db-password") return config.db_password.empty() ? "" : "(hidden)";  // never shown
  throw std::invalid_argument("unknown setting \"" + std::string(name) + "\"");
}

}  // namespace ehatune::server
