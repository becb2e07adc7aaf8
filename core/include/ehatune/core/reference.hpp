#pragma once
/// @file reference.hpp
/// Position references with exact derivatives up to the third (the SMC's equivalent control needs
/// `x_r'''`).

#include <variant>

namespace ehatune {

/// Step `x_r = amplitude` for `t >= t0` (0 before), all derivatives zero.
struct StepReference {
  double amplitude = 0.01;  ///< [m]
  double t0 = 0.0;          ///< step time [s]
};

/// Sine `x_r = amplitude sin(2 pi f t)`.
struct SineReference {
  double amplitude = 0.01;  ///< [m]
  double frequency = 1.0;   ///< [Hz]
};

using Reference = std::variant<StepReference, SineReference>;

/// The reference and its first three time derivatives at one instant.
struct ReferenceSample {
  double r = 0.0;   ///< x_r [m]
  double r1 = 0.0;  ///< x_r' [m/s]
  double r2 = 0.0;  ///< x_r'' [m/s^2]
  double r3 = 0.0;  ///< x_r''' [m/s^3]
};

/// Evaluates the reference at time `t` [s].
[[nodiscard]] ReferenceSample sample(const Reference& reference, double t);

}  // namespace ehatune
