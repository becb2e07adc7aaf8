#pragma once
/// @file polish_json.hpp
/// JSON of the Nelder-Mead polish (/work/notes/contract.md "Polish"): the spec's
/// `tuner.polish`, the result's `polish` object, and the `polish` object of a swarm checkpoint
/// (exact: doubles round-trip, so a resumed polish continues bit-identically).

#include <nlohmann/json.hpp>
#include <string>

#include "ehatune/core/nelder_mead.hpp"
#include "ehatune/core/polish_state.hpp"

namespace ehatune::wire {

/// `{"method": "nelder_mead", "evaluations": N}` (both optional: nelder_mead, 200). Throws
/// SpecError naming the path (`at` is the object's pointer) for an unknown method or key, or N
/// outside [1, `max_evaluations`]. The budget's lower bound by dimension is checked with the spec.
[[nodiscard]] NelderMeadSettings read_polish(const nlohmann::json& j, const std::string& at,
                                             std::size_t max_evaluations);
/// The normalised `tuner.polish`.
[[nodiscard]] nlohmann::json to_json(const NelderMeadSettings& settings);
/// The result's `polish` object.
[[nodiscard]] nlohmann::json to_json(const PolishSummary& summary);
/// The checkpoint's `polish` object.
[[nodiscard]] nlohmann::json to_json(const PolishState& state);
/// Throws SpecError naming the path (`at` is the object's pointer).
[[nodiscard]] PolishState polish_state_from_json(const nlohmann::json& j, const std::string& at);

}  // namespace ehatune::wire
