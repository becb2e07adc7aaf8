#pragma once
/// @file rk4.hpp
/// Classic fourth-order Runge-Kutta step (global error O(h^4)).

namespace ehatune {

/// One RK4 step of `x' = f(x)`:
/// `k1 = f(x)`, `k2 = f(x + h/2 k1)`, `k3 = f(x + h/2 k2)`, `k4 = f(x + h k3)`,
/// `x(t+h) = x + h/6 (k1 + 2 k2 + 2 k3 + k4)`.
template <class State, class Derivative>
[[nodiscard]] State rk4_step(const State& x, double h, const Derivative& f) {
  const State k1 = f(x);
  const State k2 = f(State(x + (0.5 * h) * k1));
  const State k3 = f(State(x + (0.5 * h) * k2));
  const State k4 = f(State(x + h * k3));
  return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

}  // namespace ehatune
