#include "ehatune/core/problem.hpp"

#include "check.hpp"

namespace ehatune {

void Problem::evaluate_batch(std::span<const double> xs, std::span<Evaluation> out,
                             const CancelToken& cancel) const {
  const std::size_t d = dimension();
  detail::require(xs.size() == out.size() * d, "candidate buffer size", xs.size(),
                  detail::describe(out.size() * d) + " (candidates x dimension)");
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (cancel.cancelled()) {
      out[i] = Evaluation{2.0 * kFailurePenalty, SimStatus::cancelled};
      continue;
    }
    out[i] = evaluate(xs.subspan(i * d, d));
  }
}

}  // namespace ehatune
