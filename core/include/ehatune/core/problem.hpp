#pragma once
/// @file problem.hpp
/// What an optimiser minimises: a pure function of a candidate vector, with a batch entry point.

#include <cstddef>
#include <span>

#include "ehatune/core/cancel_token.hpp"
#include "ehatune/core/objective.hpp"

namespace ehatune {

/// A minimisation problem over R^d. Implementations are immutable and thread-safe: evaluate() is
/// called concurrently from the batch evaluator's threads.
class Problem {
 public:
  Problem() = default;
  Problem(const Problem&) = default;
  Problem& operator=(const Problem&) = default;
  virtual ~Problem() = default;

  [[nodiscard]] virtual std::size_t dimension() const = 0;
  /// Cost of one candidate `x` (size dimension()). Must be a pure function of `x`.
  [[nodiscard]] virtual Evaluation evaluate(std::span<const double> x) const = 0;

  /// Evaluates `count = out.size()` candidates stored row-major in `xs` (count x dimension()).
  /// The default loops over evaluate(), checking `cancel` before each candidate (a skipped one
  /// gets status cancelled and the penalty cost). A vectorised kernel (several candidates in
  /// lockstep in SIMD lanes) overrides this with the same results.
  virtual void evaluate_batch(std::span<const double> xs, std::span<Evaluation> out,
                              const CancelToken& cancel) const;

  /// Candidates per evaluate_batch() call the problem runs best (its lane group width); the
  /// batch evaluator hands each task at most this many. 1 unless a lane kernel overrides it.
  [[nodiscard]] virtual std::size_t preferred_batch() const { return 1; }
};

}  // namespace ehatune
