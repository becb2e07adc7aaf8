#pragma once
/// @file batch_evaluator.hpp
/// The one piece of code that evaluates a batch of candidates in parallel (oneTBB), used by every
/// tuner. Each candidate writes its own preallocated slot and all random draws happen outside, so
/// the results do not depend on the number of threads.

#include <cstddef>
#include <memory>
#include <span>

#include "ehatune/core/cancel_token.hpp"
#include "ehatune/core/problem.hpp"

namespace ehatune {

class BatchEvaluator {
 public:
  /// `threads` = 0 uses all hardware threads. Owns a task arena of that size, so one job cannot
  /// take more threads than it was given.
  explicit BatchEvaluator(std::size_t threads = 0);
  ~BatchEvaluator();
  BatchEvaluator(BatchEvaluator&&) noexcept;
  BatchEvaluator& operator=(BatchEvaluator&&) noexcept;

  [[nodiscard]] std::size_t threads() const;

  /// Evaluates `out.size()` candidates of `problem` stored row-major in `xs`. Returns after all
  /// have been evaluated or, once `cancel` is raised, skipped (status cancelled). Each task gets
  /// one group of consecutive candidates for Problem::evaluate_batch(): at most
  /// `problem.preferred_batch()` (the lane group width) and at most an equal share per thread
  /// (30 candidates on 2 threads: two groups of 15), so the threads finish together.
  /// Throws std::invalid_argument when `xs.size() != out.size() * problem.dimension()`.
  void evaluate(const Problem& problem, std::span<const double> xs, std::span<Evaluation> out,
                const CancelToken& cancel = {}) const;

  /// Total candidates evaluated through this evaluator.
  [[nodiscard]] std::size_t evaluations() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ehatune
