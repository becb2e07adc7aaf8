#pragma once
// The lane kernel's interface inside core: a block of up to kCapacity candidates in structure-of-
// arrays layout, advanced T_c/h RK4 steps at a time by the widest Highway target the CPU has.

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "ehatune/core/eha_plant.hpp"

namespace ehatune::detail {

/// Coefficient rows of LaneBlock::coef, in EhaPlant::Coefficients order.
enum LaneCoefficient : std::size_t {
  kCoPs,
  kCoPr,
  kCoKv,
  kCoCi,
  kCoCe,
  kCoA,
  kCoXs,
  kCoVline,
  kCoBeta,
  kCoB,
  kCoKs,
  kCoWnSq,
  kCoTwoZetaWn,
  kCoInvM,
  kCoDeltaSq,
  kLaneCoefficients
};

/// One group of lanes. Lanes `[lanes, kCapacity)` are padding; every lane whose `ended` is not 0
/// on entry (padding, lanes that already ended) is inert: its state is not advanced.
struct LaneBlock {
  /// Two AVX-512 vectors of doubles; a multiple of every target's lane count.
  static constexpr std::size_t kCapacity = 16;
  std::size_t lanes = 0;               ///< lanes in use
  std::size_t steps = 0;               ///< RK4 steps per advance_lanes() call (T_c / h)
  double h = 0.0;                      ///< RK4 step [s]
  bool friction = false;               ///< some lane's rig has friction (per-lane libm calls)
  alignas(64) double x[6][kCapacity];  ///< state rows, EhaPlant::Index order
  alignas(64) double u[kCapacity];     ///< held command [V]
  alignas(64) double coef[kLaneCoefficients][kCapacity];
  /// In: 0 active, anything else inert. Out, for lanes active on entry: 0 still active, or
  /// `j` in 1..steps when the j-th step left |x_p| < x_s false (end stop, or non-finite x_p);
  /// that lane's state is the one after step j.
  alignas(64) double ended[kCapacity];
  const EhaPlant* plants[kCapacity];  ///< for friction (padding repeats lane 0)
};

/// Lane `i` of `b` takes the plant coefficients `c` (lane_engine.cpp).
void put_coefficients(LaneBlock& b, std::size_t i, const EhaPlant::Coefficients& c);
/// Lane `i` of `b` takes the state `x`.
void put_state(LaneBlock& b, std::size_t i, const EhaPlant::State& x);
/// The state of lane `i` of `b`.
[[nodiscard]] EhaPlant::State get_state(const LaneBlock& b, std::size_t i);

/// Advances every active lane `steps` RK4 steps (classic RK4, docs/model.md) under its held
/// command, stopping a lane at the first step whose `x_p` fails `|x_p| < x_s`.
void advance_lanes(LaneBlock& block);

/// Doubles per vector of the target advance_lanes() dispatches to.
[[nodiscard]] std::size_t lane_vector_width();
/// Its name ("AVX3", "AVX2", "SSE4", "EMU128", ...).
[[nodiscard]] std::string dispatched_lane_target();
/// The Highway targets compiled into this binary that the CPU supports, best first.
[[nodiscard]] std::vector<std::int64_t> compiled_lane_targets();
[[nodiscard]] std::string lane_target_label(std::int64_t target);
/// Restricts dispatch to `target` (0: every supported target again).
void set_lane_target(std::int64_t target);

}  // namespace ehatune::detail
