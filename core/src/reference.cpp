#include "ehatune/core/reference.hpp"

#include <cmath>
#include <numbers>

namespace ehatune {

ReferenceSample sample(const Reference& reference, double t) {
  struct Visitor {
    double t;
    ReferenceSample operator()(const StepReference& s) const {
      return ReferenceSample{t >= s.t0 ? s.amplitude : 0.0, 0.0, 0.0, 0.0};
    }
    ReferenceSample operator()(const SineReference& s) const {
      // x_r = A sin(w t): x_r' = A w cos, x_r'' = -A w^2 sin, x_r''' = -A w^3 cos.
      const double w = 2.0 * std::numbers::pi * s.frequency;
      const double sn = std::sin(w * t);
      const double cs = std::cos(w * t);
      const double a = s.amplitude;
      return ReferenceSample{a * sn, a * w * cs, -a * w * w * sn, -a * w * w * w * cs};
    }
  };
  return std::visit(Visitor{t}, reference);
}

}  // namespace ehatune
