#include "ehatune/core/batch_evaluator.hpp"

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/info.h>
#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/task_arena.h>
#include <oneapi/tbb/task_group.h>
#include <algorithm>
#include <atomic>

#include "check.hpp"

namespace ehatune {

struct BatchEvaluator::Impl {
  explicit Impl(int threads) : arena(threads) {}
  tbb::task_arena arena;
  mutable std::atomic<std::size_t> evaluations{0};
};

BatchEvaluator::BatchEvaluator(std::size_t threads)
    : impl_(std::make_unique<Impl>(threads == 0 ? tbb::info::default_concurrency()
                                                : static_cast<int>(threads))) {}
BatchEvaluator::~BatchEvaluator() = default;
BatchEvaluator::BatchEvaluator(BatchEvaluator&&) noexcept = default;
BatchEvaluator& BatchEvaluator::operator=(BatchEvaluator&&) noexcept = default;

std::size_t BatchEvaluator::threads() const {
  return static_cast<std::size_t>(impl_->arena.max_concurrency());
}

std::size_t BatchEvaluator::evaluations() const {
  return impl_->evaluations.load();
}

void BatchEvaluator::evaluate(const Problem& problem, std::span<const double> xs,
                              std::span<Evaluation> out, const CancelToken& cancel) const {
  const std::size_t d = problem.dimension();
  detail::require(xs.size() == out.size() * d, "candidate buffer size", xs.size(),
                  detail::describe(out.size() * d) + " (candidates x dimension)");
  // Every slot starts cancelled; each candidate that runs overwrites its own.
  std::fill(out.begin(), out.end(), Evaluation{2.0 * kFailurePenalty, SimStatus::cancelled});
  // A task is a group of up to problem.preferred_batch() candidates (one lane group); groups
  // are made no larger than an equal share per thread, so 30 particles on 2 threads are two
  // groups of 15, on 8 threads eight of 4. A candidate's result does not depend on its group.
  const std::size_t n = out.size();
  const std::size_t threads = this->threads();
  const std::size_t share = (n + threads - 1) / std::max<std::size_t>(threads, 1);
  const std::size_t group = std::max<std::size_t>(1, std::min(problem.preferred_batch(), share));
  const std::size_t groups = (n + group - 1) / group;
  tbb::task_group_context context;
  impl_->arena.execute([&] {
    tbb::parallel_for(
        tbb::blocked_range<std::size_t>(0, groups, 1),
        [&](const tbb::blocked_range<std::size_t>& range) {
          for (std::size_t g = range.begin(); g != range.end(); ++g) {
            const std::size_t begin = g * group;
            const std::size_t count = std::min(group, n - begin);
            problem.evaluate_batch(xs.subspan(begin * d, count * d), out.subspan(begin, count),
                                   cancel);
          }
          if (cancel.cancelled()) context.cancel_group_execution();
        },
        tbb::simple_partitioner(), context);
  });
  impl_->evaluations.fetch_add(out.size());
}

}  // namespace ehatune
