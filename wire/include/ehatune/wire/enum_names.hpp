#pragma once
/// @file enum_names.hpp
/// The names the documents give enum values, one table per enum, for the enums that live outside
/// the core (the core's own enums, SimStatus, ControllerType, TuningMethod, StopReason, Metric,
/// TunedParameter, each have one table behind their to_string / *_from_string). The server's
/// JobStatus and the client's JobState both read and write a job's status through
/// kJobStatusNames. Core-free, so that the client's public headers may include it.

#include <array>
#include <cstddef>
#include <optional>
#include <string_view>

namespace ehatune::wire {

/// A job's `status`, in the order of the enums that mirror it (server::JobStatus,
/// client::JobState: queued, running, succeeded, failed, cancelled).
inline constexpr std::array<std::string_view, 5> kJobStatusNames{"queued", "running", "succeeded",
                                                                 "failed", "cancelled"};

/// The name of `value`, an enumerator of an enum numbered 0 .. N-1 in the order of `names`
/// ("unknown" past the table).
template <class Enum, std::size_t N>
[[nodiscard]] constexpr std::string_view enum_name(const std::array<std::string_view, N>& names,
                                                   Enum value) {
  const auto i = static_cast<std::size_t>(value);
  return i < N ? names[i] : std::string_view("unknown");
}

/// The enumerator named `name`, or nullopt.
template <class Enum, std::size_t N>
[[nodiscard]] constexpr std::optional<Enum> enum_value(const std::array<std::string_view, N>& names,
                                                       std::string_view name) {
  for (std::size_t i = 0; i < N; ++i)
    if (names[i] == name) return static_cast<Enum>(i);
  return std::nullopt;
}

}  // namespace ehatune::wire
