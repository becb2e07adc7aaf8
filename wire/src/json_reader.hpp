#pragma once
// Strict reading of JSON objects: every key read is recorded, finish() rejects the rest; every
// error names the JSON pointer of the offending value.

#include <cmath>
#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "ehatune/wire/json_text.hpp"
#include "ehatune/wire/spec_error.hpp"

namespace ehatune::wire::detail {

using nlohmann::json;

using wire::pointer_token;

inline std::string type_name(const json& j) {
  if (j.is_number_integer() || j.is_number_unsigned()) return "integer";
  if (j.is_number_float()) return "number";
  return j.type_name();
}

[[noreturn]] inline void fail(const std::string& code, const std::string& path,
                              const std::string& message) {
  throw SpecError(code, path, (path.empty() ? std::string("/") : path) + ": " + message);
}

inline std::string format_number(double v) {
  json j = v;
  return j.dump();
}

/// A finite JSON number at `path`.
inline double as_number(const json& j, const std::string& path) {
  if (!j.is_number()) fail("wrong_type", path, "expected a number, got " + type_name(j));
  const double v = j.get<double>();
  if (!std::isfinite(v)) fail("invalid_value", path, "expected a finite number");
  return v;
}

class ObjectReader {
 public:
  ObjectReader(const json& object, std::string path) : object_(object), path_(std::move(path)) {
    if (!object_.is_object())
      fail("wrong_type", path_, "expected an object, got " + type_name(object_));
  }

  [[nodiscard]] const std::string& path() const { return path_; }
  [[nodiscard]] std::string child(const std::string& key) const {
    return path_ + "/" + pointer_token(key);
  }
  [[nodiscard]] bool has(const std::string& key) const { return object_.contains(key); }

  /// The raw value, or nullptr when absent. Marks the key as known.
  const json* get(const std::string& key) {
    known_.insert(key);
    const auto it = object_.find(key);
    return it == object_.end() ? nullptr : &*it;
  }

  /// A finite number, `fallback` when absent.
  double number(const std::string& key, double fallback) {
    const json* j = get(key);
    return j ? as_number(*j, child(key)) : fallback;
  }

  /// A non-negative integer within [lo, hi], `fallback` when absent.
  std::uint64_t integer(const std::string& key, std::uint64_t fallback, std::uint64_t lo,
                        std::uint64_t hi) {
    const json* j = get(key);
    if (!j) return fallback;
    const std::string at = child(key);
    std::uint64_t v = 0;
    if (j->is_number_unsigned()) {
      v = j->get<std::uint64_t>();
    } else if (j->is_number_integer()) {
      if (j->get<std::int64_t>() < 0) {
        fail("out_of_range", at,
             "expected an integer >= " + std::to_string(lo) + ", got " + j->dump());
      }
      v = j->get<std::uint64_t>();
    } else if (j->is_number_float()) {
      const double d = j->get<double>();
      if (!std::isfinite(d) || d != std::floor(d)) {
        fail("wrong_type", at, "expected an integer, got " + j->dump());
      }
      // 2^64 rounds to static_cast<double>(UINT64_MAX) and would overflow the cast below.
      if (d < 0 || d >= 0x1p64 || d > static_cast<double>(hi)) {
        fail("out_of_range", at,
             "expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                 "], got " + j->dump());
      }
      v = static_cast<std::uint64_t>(d);
    } else {
      fail("wrong_type", at, "expected an integer, got " + type_name(*j));
    }
    if (v < lo || v > hi) {
      fail("out_of_range", at,
           "expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " +
               std::to_string(v));
    }
    return v;
  }

  /// A string, `fallback` when absent.
  std::string string(const std::string& key, const std::string& fallback) {
    const json* j = get(key);
    if (!j) return fallback;
    if (!j->is_string()) fail("wrong_type", child(key), "expected a string, got " + type_name(*j));
    return j->get<std::string>();
  }

  /// A boolean, `fallback` when absent.
  bool boolean(const std::string& key, bool fallback) {
    const json* j = get(key);
    if (!j) return fallback;
    if (!j->is_boolean())
      fail("wrong_type", child(key), "expected a boolean, got " + type_name(*j));
    return j->get<bool>();
  }

  /// Rejects every key that was not read.
  void finish() const {
    for (const auto& [key, value] : object_.items()) {
      if (!known_.contains(key)) {
        std::string names;
        for (const auto& k : known_) names += (names.empty() ? "" : ", ") + k;
        fail("unknown_key", child(key), "unknown key \"" + key + "\" (known: " + names + ")");
      }
    }
  }

 private:
  const json& object_;
  std::string path_;
  std::set<std::string> known_;
};

}  // namespace ehatune::wire::detail
