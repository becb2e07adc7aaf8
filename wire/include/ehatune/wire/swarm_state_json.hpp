#pragma once
/// @file swarm_state_json.hpp
/// Exact JSON round trip of a PSO swarm (checkpoints): doubles are written with 17 significant
/// digits and RNG words as integers, so a restored swarm continues bit-identically.

#include <nlohmann/json.hpp>

#include "ehatune/core/pso.hpp"

namespace ehatune::wire {

[[nodiscard]] nlohmann::json to_json(const SwarmState& state);
/// Throws SpecError (path inside the document) when the document is not a swarm state.
[[nodiscard]] SwarmState swarm_state_from_json(const nlohmann::json& document);

}  // namespace ehatune::wire
