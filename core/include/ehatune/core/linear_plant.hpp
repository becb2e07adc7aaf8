#pragma once
/// @file linear_plant.hpp
/// A single-input single-output linear plant `x' = A x + B u`, `y = C x`, behind the same interface
/// as EhaPlant, so the closed-loop simulator and the tuners run on it unchanged (used to check the
/// methods against analytic results).

#include <Eigen/Core>
#include <cmath>
#include <limits>

namespace ehatune {

/// Linear plant of fixed order N. `y = C x` is the "position"; velocity and acceleration are
/// `C A x` and `C A^2 x + C A B u`, exact when the relative degree is at least 3 (as for
/// `1/(s+1)^3`); the simulator reads them for the derivative terms of the controllers.
template <int N>
class LinearPlant final {
 public:
  using State = Eigen::Matrix<double, N, 1>;
  using Matrix = Eigen::Matrix<double, N, N>;
  using Input = Eigen::Matrix<double, N, 1>;
  using Output = Eigen::Matrix<double, 1, N>;

  LinearPlant(const Matrix& a, const Input& b, const Output& c,
              double stroke = std::numeric_limits<double>::infinity())
      : a_(a), b_(b), c_(c), ca_(c * a), ca2_(c * a * a), stroke_(stroke) {}

  [[nodiscard]] State initial_state() const { return State::Zero(); }
  [[nodiscard]] State derivative(const State& x, double u) const { return a_ * x + b_ * u; }
  [[nodiscard]] double position(const State& x) const { return c_.dot(x); }
  [[nodiscard]] double velocity(const State& x) const { return ca_.dot(x); }
  /// `C A^2 x`: exact for relative degree >= 3 (then `C A B = 0`).
  [[nodiscard]] double acceleration(const State& x) const { return ca2_.dot(x); }
  [[nodiscard]] bool at_stroke_limit(const State& x) const {
    return std::abs(position(x)) >= stroke_;
  }
  [[nodiscard]] double stroke_limit() const { return stroke_; }
  [[nodiscard]] const Matrix& a() const { return a_; }
  [[nodiscard]] const Input& b() const { return b_; }

 private:
  Matrix a_;
  Input b_;
  Output c_;
  Output ca_;
  Output ca2_;
  double stroke_;
};

/// `1/(s+1)^3` in controllable canonical form: `x''' + 3 x'' + 3 x' + x = u`, `y = x`.
[[nodiscard]] inline LinearPlant<3> triple_lag_plant() {
  Eigen::Matrix3d a;
  a << 0, 1, 0, 0, 0, 1, -1, -3, -3;
  return LinearPlant<3>(a, Eigen::Vector3d(0, 0, 1), Eigen::RowVector3d(1, 0, 0));
}

}  // namespace ehatune
