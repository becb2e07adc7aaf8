#pragma once
/// @file enum_names.hpp
/// The names the documents give enum values: one table per enum that crosses the wire, in the
/// order of the enumerators of every enum that mirrors it. The writers (wire's core-dependent
/// part: wire::name(SimStatus) etc. in core_documents.hpp, and the server's JobStatus) and the
/// readers (the core-free document types of documents.hpp that the client uses) both go through
/// these tables, so a name is spelt in exactly one place. Core-free and JSON-free.
///
/// The core keeps to_string() of its own enums for its messages and tests;
/// tests/test_result_json.cpp holds every core to_string() to these tables.

#include <array>
#include <cstddef>
#include <optional>
#include <string_view>

namespace ehatune::wire {

/// A job's `status`, in the order of the enums that mirror it (server::JobStatus,
/// wire::doc::JobState: queued, running, succeeded, failed, cancelled).
inline constexpr std::array<std::string_view, 5> kJobStatusNames{"queued", "running", "succeeded",
                                                                 "failed", "cancelled"};

/// A simulation's `status` (core SimStatus, doc::SimStatus).
inline constexpr std::array<std::string_view, 4> kSimStatusNames{"ok", "diverged", "stroke_limit",
                                                                 "cancelled"};

/// `gains.controller` (core ControllerType, doc::ControllerType).
inline constexpr std::array<std::string_view, 2> kControllerTypeNames{"pid", "smc_pid"};

/// A result's and a job's `stop_reason` (core StopReason, doc::StopReason).
inline constexpr std::array<std::string_view, 4> kStopReasonNames{"iterations", "stalled",
                                                                  "time_budget", "cancelled"};

/// A result's `method` (core TuningMethod).
inline constexpr std::array<std::string_view, 3> kTuningMethodNames{"pso", "ziegler_nichols",
                                                                    "identify"};

/// A history entry's `phase` (doc::Phase, core TuningPhase), present only in jobs with a polish.
inline constexpr std::array<std::string_view, 2> kPhaseNames{"pso", "polish"};

/// A polish history entry's `step` (doc::PolishStep, core PolishStep): the Nelder-Mead move.
inline constexpr std::array<std::string_view, 5> kPolishStepNames{"initial", "reflect", "expand",
                                                                  "contract", "shrink"};

/// The result's `polish.stop` (doc::PolishStop, core PolishStop).
inline constexpr std::array<std::string_view, 3> kPolishStopNames{"evaluations", "converged",
                                                                  "cancelled"};

/// The result's `aggregate.method` (doc::AggregateMethod, core Aggregate): over the scenarios.
inline constexpr std::array<std::string_view, 3> kAggregateNames{"mean", "worst", "cvar"};

/// A scenario's `source` (doc::ScenarioSource, core ScenarioSource): listed in the spec or drawn
/// from `uncertainty`.
inline constexpr std::array<std::string_view, 2> kScenarioSourceNames{"list", "uncertainty"};

/// The result's `identification.mode` (doc::IdentificationMode, core IdentificationMode).
inline constexpr std::array<std::string_view, 2> kIdentificationModeNames{"open_loop",
                                                                          "closed_loop"};

/// The bound of a constraint in the result's `constraints.METRIC` (doc::Bound).
inline constexpr std::array<std::string_view, 2> kBoundNames{"max", "min"};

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
