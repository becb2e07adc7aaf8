#include "ehatune/core/nelder_mead.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "check.hpp"

namespace ehatune {

using detail::describe;
using detail::require;

std::string_view to_string(TuningPhase phase) {
  switch (phase) {
    case TuningPhase::pso:
      return "pso";
    case TuningPhase::polish:
      return "polish";
  }
  return "unknown";
}

std::string_view to_string(PolishStep step) {
  switch (step) {
    case PolishStep::initial:
      return "initial";
    case PolishStep::reflect:
      return "reflect";
    case PolishStep::expand:
      return "expand";
    case PolishStep::contract:
      return "contract";
    case PolishStep::shrink:
      return "shrink";
  }
  return "unknown";
}

std::string_view to_string(PolishStop stop) {
  switch (stop) {
    case PolishStop::evaluations:
      return "evaluations";
    case PolishStop::converged:
      return "converged";
    case PolishStop::cancelled:
      return "cancelled";
  }
  return "unknown";
}

void validate(const NelderMeadSettings& s, std::size_t dimension) {
  require(s.evaluations >= dimension, "polish evaluations", s.evaluations,
          ">= " + describe(dimension) + " (the initial simplex: one point per dimension)");
  const auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  require(positive(s.reflection), "reflection", s.reflection, "finite and > 0");
  require(std::isfinite(s.expansion) && s.expansion > s.reflection, "expansion", s.expansion,
          "finite and > reflection = " + describe(s.reflection));
  require(positive(s.contraction) && s.contraction < 1.0, "contraction", s.contraction,
          "in (0, 1)");
  require(positive(s.shrink) && s.shrink < 1.0, "shrink", s.shrink, "in (0, 1)");
  require(positive(s.initial_step) && s.initial_step <= 0.5, "initial_step", s.initial_step,
          "in (0, 0.5]");
  require(std::isfinite(s.spread_tolerance) && s.spread_tolerance >= 0.0, "spread_tolerance",
          s.spread_tolerance, "finite and >= 0");
}

namespace {

/// Evaluations a step needs before it starts: reflection + expansion, then one contraction.
constexpr std::size_t kStepMinimum = 3;

Standing standing_of(const PolishState& s, std::size_t v) {
  return Standing{s.costs[v], s.violations[v], s.status[v]};
}

/// Mean Euclidean distance of the vertices to their centroid, each dimension divided by its
/// range (the swarm's diversity measure, on the simplex).
double simplex_diversity(const PolishState& s, const SearchBox& box) {
  const std::size_t dim = s.dimension;
  const std::size_t n = s.vertex_count();
  std::vector<double> centroid(dim, 0.0);
  for (std::size_t v = 0; v < n; ++v)
    for (std::size_t d = 0; d < dim; ++d) centroid[d] += s.vertices[v * dim + d];
  for (double& c : centroid) c /= static_cast<double>(n);
  double total = 0.0;
  for (std::size_t v = 0; v < n; ++v) {
    double sq = 0.0;
    for (std::size_t d = 0; d < dim; ++d) {
      const double diff = (s.vertices[v * dim + d] - centroid[d]) / (box.upper[d] - box.lower[d]);
      sq += diff * diff;
    }
    total += std::sqrt(sq);
  }
  return total / static_cast<double>(n);
}

/// Vertices best first in Deb's order; a stable sort, so ties keep their earlier order (an
/// incumbent stays ahead of a new point that only equals it).
void sort_vertices(PolishState& s) {
  const std::size_t n = s.vertex_count();
  const std::size_t dim = s.dimension;
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return better(standing_of(s, a), standing_of(s, b));
  });
  PolishState sorted = s;
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t v = order[k];
    std::copy_n(s.vertices.begin() + static_cast<std::ptrdiff_t>(v * dim), dim,
                sorted.vertices.begin() + static_cast<std::ptrdiff_t>(k * dim));
    sorted.costs[k] = s.costs[v];
    sorted.status[k] = s.status[v];
    sorted.violations[k] = s.violations[v];
  }
  s = std::move(sorted);
}

/// Accumulates one step's evaluations into its report.
struct StepTally {
  double best_cost = std::numeric_limits<double>::infinity();
  double sum = 0.0;
  std::size_t ok = 0;
  std::size_t failed = 0;
  std::size_t plant_steps = 0;
  std::size_t count = 0;

  void add(const Evaluation& e) {
    best_cost = std::min(best_cost, e.cost);
    plant_steps += e.plant_steps;
    ++count;
    if (e.status == SimStatus::ok) {
      sum += e.cost;
      ++ok;
    } else {
      ++failed;
    }
  }
};

Standing standing_of(const Evaluation& e) {
  return Standing{e.cost, e.violation, e.status};
}

}  // namespace

NelderMead::NelderMead(NelderMeadSettings settings, SearchBox box)
    : settings_(settings), box_(std::move(box)) {
  validate(box_);
  validate(settings_, box_.dimension());
}

void NelderMead::check_compatible(const PolishState& s) const {
  const std::size_t dim = box_.dimension();
  require(s.dimension == dim, "polish state dimension", s.dimension, describe(dim));
  require(s.vertices.size() == (dim + 1) * dim, "polish state vertex coordinates",
          s.vertices.size(), describe((dim + 1) * dim) + " ((dimension + 1) x dimension)");
  require(s.costs.size() == dim + 1 && s.status.size() == dim + 1 && s.violations.size() == dim + 1,
          "polish state cost/status/violation counts", s.costs.size(), describe(dim + 1));
  require(s.steps >= 1, "polish state steps", s.steps, ">= 1 (the initial simplex)");
  require(s.evaluations >= dim && s.evaluations <= settings_.evaluations,
          "polish state evaluations", s.evaluations,
          "within [" + describe(dim) + ", " + describe(settings_.evaluations) + "] (the budget)");
  for (std::size_t i = 0; i < s.vertices.size(); ++i) {
    const std::size_t d = i % dim;
    require(s.vertices[i] >= box_.lower[d] && s.vertices[i] <= box_.upper[d],
            "polish vertex coordinate [" + std::to_string(i) + "]", s.vertices[i],
            "within [" + describe(box_.lower[d]) + ", " + describe(box_.upper[d]) + "]");
  }
}

std::optional<IterationReport> NelderMead::initial(
    const Problem& problem, const BatchEvaluator& evaluator, std::span<const double> start,
    const Standing& start_standing, PolishState& state, const CancelToken& cancel) const {
  const std::size_t dim = box_.dimension();
  require(problem.dimension() == dim, "problem dimension", problem.dimension(), describe(dim));
  require(start.size() == dim, "polish start size", start.size(), describe(dim));
  // Vertex 0 is the start; vertex 1 + d steps 5 % of the range along d (inwards at a bound).
  std::vector<double> points(dim * dim);
  for (std::size_t k = 0; k < dim; ++k) {
    for (std::size_t d = 0; d < dim; ++d) points[k * dim + d] = start[d];
    const double delta = settings_.initial_step * (box_.upper[k] - box_.lower[k]);
    const double up = start[k] + delta;
    points[k * dim + k] =
        std::clamp(up <= box_.upper[k] ? up : start[k] - delta, box_.lower[k], box_.upper[k]);
  }
  std::vector<Evaluation> evals(dim);
  evaluator.evaluate(problem, points, evals, cancel);
  if (cancel.cancelled()) return std::nullopt;

  PolishState s;
  s.pso_iteration = state.pso_iteration;
  s.pso_evaluations = state.pso_evaluations;
  s.dimension = dim;
  s.vertices.assign(start.begin(), start.end());
  s.vertices.insert(s.vertices.end(), points.begin(), points.end());
  s.costs.push_back(start_standing.cost);
  s.status.push_back(start_standing.status);
  s.violations.push_back(start_standing.violation);
  StepTally tally;
  for (const Evaluation& e : evals) {
    s.costs.push_back(e.cost);
    s.status.push_back(e.status);
    s.violations.push_back(e.violation);
    tally.add(e);
  }
  sort_vertices(s);
  s.steps = 1;
  s.evaluations = dim;
  state = std::move(s);

  IterationReport r;
  r.iteration = state.steps;
  r.evaluations = state.evaluations;
  r.gbest_position.assign(state.vertices.begin(),
                          state.vertices.begin() + static_cast<std::ptrdiff_t>(dim));
  r.gbest_cost = state.costs[0];
  r.gbest_status = state.status[0];
  r.gbest_violation = state.violations[0];
  r.best_cost = tally.best_cost;
  if (tally.ok > 0) r.mean_cost = tally.sum / static_cast<double>(tally.ok);
  r.failed = tally.failed;
  r.diversity = simplex_diversity(state, box_);
  r.plant_steps = tally.plant_steps;
  r.phase = TuningPhase::polish;
  r.polish_step = PolishStep::initial;
  return r;
}

std::optional<PolishStop> NelderMead::finished(const PolishState& s) const {
  const std::size_t n = s.vertex_count();
  bool all_ok = true;
  bool all_feasible = true;
  bool all_infeasible = true;
  for (std::size_t v = 0; v < n; ++v) {
    all_ok = all_ok && s.status[v] == SimStatus::ok;
    all_feasible = all_feasible && s.violations[v] == 0.0;
    all_infeasible = all_infeasible && s.violations[v] > 0.0;
  }
  if (all_ok && (all_feasible || all_infeasible)) {
    // Spread of Deb's ranking quantity; vertex 0 is the best, so its value is the lowest.
    const std::vector<double>& q = all_feasible ? s.costs : s.violations;
    const double worst = *std::max_element(q.begin(), q.end());
    if (worst - q[0] <= settings_.spread_tolerance * std::abs(q[0])) return PolishStop::converged;
  }
  if (settings_.evaluations - std::min(settings_.evaluations, s.evaluations) < kStepMinimum) {
    return PolishStop::evaluations;
  }
  return std::nullopt;
}

std::optional<IterationReport> NelderMead::step(const Problem& problem,
                                                const BatchEvaluator& evaluator, PolishState& state,
                                                const CancelToken& cancel) const {
  check_compatible(state);
  const std::size_t dim = box_.dimension();
  require(problem.dimension() == dim, "problem dimension", problem.dimension(), describe(dim));
  const std::size_t remaining = settings_.evaluations - state.evaluations;
  require(remaining >= kStepMinimum, "polish evaluations remaining", remaining,
          ">= " + describe(kStepMinimum) + " (a step's reflection, expansion and contraction)");

  const std::size_t worst = dim;  // vertices are sorted: the last is the worst
  const auto at = [&](std::size_t v, std::size_t d) { return state.vertices[v * dim + d]; };
  // Centroid of all vertices but the worst, summed in vertex order.
  std::vector<double> c(dim, 0.0);
  for (std::size_t v = 0; v < worst; ++v)
    for (std::size_t d = 0; d < dim; ++d) c[d] += at(v, d);
  for (double& x : c) x /= static_cast<double>(dim);
  const auto point = [&](auto&& coordinate) {
    std::vector<double> p(dim);
    for (std::size_t d = 0; d < dim; ++d)
      p[d] = std::clamp(coordinate(d), box_.lower[d], box_.upper[d]);
    return p;
  };

  // Reflection x_r = c + alpha (c - x_w) and expansion x_e = c + gamma (c - x_w), one batch.
  const std::vector<double> xr =
      point([&](std::size_t d) { return c[d] + settings_.reflection * (c[d] - at(worst, d)); });
  const std::vector<double> xe =
      point([&](std::size_t d) { return c[d] + settings_.expansion * (c[d] - at(worst, d)); });
  std::vector<double> batch = xr;
  batch.insert(batch.end(), xe.begin(), xe.end());
  std::vector<Evaluation> re(2);
  evaluator.evaluate(problem, batch, re, cancel);
  if (cancel.cancelled()) return std::nullopt;

  StepTally tally;
  tally.add(re[0]);
  tally.add(re[1]);
  const Standing fr = standing_of(re[0]);
  const Standing fe = standing_of(re[1]);
  PolishState s = state;
  const auto replace_worst = [&](const std::vector<double>& x, const Evaluation& e) {
    std::copy(x.begin(), x.end(), s.vertices.begin() + static_cast<std::ptrdiff_t>(worst * dim));
    s.costs[worst] = e.cost;
    s.status[worst] = e.status;
    s.violations[worst] = e.violation;
  };

  PolishStep kind = PolishStep::reflect;
  if (better(fr, standing_of(state, 0))) {
    // Better than the best: expand when that is better still.
    if (better(fe, fr)) {
      replace_worst(xe, re[1]);
      kind = PolishStep::expand;
    } else {
      replace_worst(xr, re[0]);
    }
  } else if (better(fr, standing_of(state, worst - 1))) {
    replace_worst(xr, re[0]);  // between the best and the second worst
  } else {
    // Contraction: outside (towards x_r) when x_r beats the worst, else inside (towards x_w).
    const bool outside = better(fr, standing_of(state, worst));
    const std::vector<double> xc = point([&](std::size_t d) {
      return c[d] + settings_.contraction * ((outside ? xr[d] : at(worst, d)) - c[d]);
    });
    std::vector<Evaluation> ce(1);
    evaluator.evaluate(problem, xc, ce, cancel);
    if (cancel.cancelled()) return std::nullopt;
    tally.add(ce[0]);
    const Standing fc = standing_of(ce[0]);
    const bool accepted = outside ? !better(fr, fc) : better(fc, standing_of(state, worst));
    if (accepted) {
      replace_worst(xc, ce[0]);
      kind = PolishStep::contract;
    } else {
      // Shrink towards the best: x_i = x_1 + sigma (x_i - x_1), as many as the budget pays.
      kind = PolishStep::shrink;
      const std::size_t moved = std::min(dim, remaining - tally.count);
      std::vector<double> shrunk(moved * dim);
      for (std::size_t k = 0; k < moved; ++k) {
        const std::vector<double> p = point(
            [&](std::size_t d) { return at(0, d) + settings_.shrink * (at(k + 1, d) - at(0, d)); });
        std::copy(p.begin(), p.end(), shrunk.begin() + static_cast<std::ptrdiff_t>(k * dim));
      }
      std::vector<Evaluation> se(moved);
      if (moved > 0) {
        evaluator.evaluate(problem, shrunk, se, cancel);
        if (cancel.cancelled()) return std::nullopt;
      }
      for (std::size_t k = 0; k < moved; ++k) {
        tally.add(se[k]);
        std::copy_n(shrunk.begin() + static_cast<std::ptrdiff_t>(k * dim), dim,
                    s.vertices.begin() + static_cast<std::ptrdiff_t>((k + 1) * dim));
        s.costs[k + 1] = se[k].cost;
        s.status[k + 1] = se[k].status;
        s.violations[k + 1] = se[k].violation;
      }
    }
  }
  sort_vertices(s);
  s.evaluations += tally.count;
  ++s.steps;
  state = std::move(s);

  IterationReport r;
  r.iteration = state.steps;
  r.evaluations = state.evaluations;
  r.gbest_position.assign(state.vertices.begin(),
                          state.vertices.begin() + static_cast<std::ptrdiff_t>(dim));
  r.gbest_cost = state.costs[0];
  r.gbest_status = state.status[0];
  r.gbest_violation = state.violations[0];
  r.best_cost = tally.best_cost;
  if (tally.ok > 0) r.mean_cost = tally.sum / static_cast<double>(tally.ok);
  r.failed = tally.failed;
  r.diversity = simplex_diversity(state, box_);
  r.plant_steps = tally.plant_steps;
  r.phase = TuningPhase::polish;
  r.polish_step = kind;
  return r;
}

PolishResult NelderMead::run(const Problem& problem, const BatchEvaluator& evaluator,
                             std::span<const double> start, const Standing& start_standing,
                             const PolishRunControl& control) const {
  PolishResult result;
  if (control.resume) {
    check_compatible(*control.resume);
    result.state = *control.resume;
  } else {
    if (control.cancel.cancelled()) {
      result.stop = PolishStop::cancelled;
      return result;
    }
    std::optional<IterationReport> report =
        initial(problem, evaluator, start, start_standing, result.state, control.cancel);
    if (!report) {
      result.stop = PolishStop::cancelled;
      return result;
    }
    result.history.push_back(*report);
    if (control.observer) control.observer(*report, result.state);
  }
  for (;;) {
    if (const std::optional<PolishStop> stop = finished(result.state)) {
      result.stop = *stop;
      break;
    }
    if (control.cancel.cancelled()) {
      result.stop = PolishStop::cancelled;
      break;
    }
    std::optional<IterationReport> report = step(problem, evaluator, result.state, control.cancel);
    if (!report) {
      result.stop = PolishStop::cancelled;
      break;
    }
    result.history.push_back(*report);
    if (control.observer) control.observer(*report, result.state);
  }
  return result;
}

SwarmState with_polish(SwarmState swarm, const PolishState& state) {
  require(!swarm.polish, "swarm polish state", "present", "absent (the swarm's own state)");
  PolishState p = state;
  p.pso_iteration = swarm.iteration;
  p.pso_evaluations = swarm.evaluations;
  swarm.iteration += p.steps;
  swarm.evaluations += p.evaluations;
  swarm.polish = std::move(p);
  return swarm;
}

PolishPhase::PolishPhase(const std::optional<NelderMeadSettings>& settings, PsoRunControl& run)
    : settings_(settings) {
  if (!settings_) {
    require(!(run.resume && run.resume->polish), "resumed swarm polish state", "present",
            "absent (the job has no polish)");
    return;
  }
  observer_ = run.observer;
  cancel_ = run.cancel;
  if (run.resume && run.resume->polish) {
    // Back to the swarm's own state; it finds its budget (or stop rule) reached and returns.
    resume_ = std::move(run.resume->polish);
    run.resume->polish.reset();
    require(run.resume->iteration == resume_->pso_iteration + resume_->steps,
            "resumed swarm iteration", run.resume->iteration,
            describe(resume_->pso_iteration + resume_->steps) + " (PSO iterations + polish steps)");
    run.resume->iteration = resume_->pso_iteration;
    run.resume->evaluations = resume_->pso_evaluations;
  }
  if (observer_) {
    run.observer = [observer = observer_](const IterationReport& r, const SwarmState& s) {
      IterationReport marked = r;
      marked.phase = TuningPhase::pso;
      observer(marked, s);
    };
  }
}

void PolishPhase::run(const Problem& problem, const BatchEvaluator& evaluator, const SearchBox& box,
                      PsoResult& result) {
  best_ = result.state.gbest_position;
  if (!settings_) return;
  for (IterationReport& r : result.history) r.phase = TuningPhase::pso;
  const bool cancelled = result.stop == StopReason::cancelled;
  if ((cancelled || result.state.iteration == 0) && !resume_) return;

  const NelderMead nm(*settings_, box);
  const SwarmState own = result.state;
  const Standing gbest{own.gbest_cost, own.gbest_violation, own.gbest_status};
  PolishResult polished;
  if (cancelled) {
    // Cancelled before the resumed polish could go on: its last state stands.
    nm.check_compatible(*resume_);
    polished.state = *resume_;
    polished.stop = PolishStop::cancelled;
  } else {
    PolishRunControl control;
    control.cancel = cancel_;
    control.resume = resume_;
    control.observer = [&](const IterationReport& r, const PolishState& s) {
      if (!observer_) return;
      IterationReport shifted = r;
      shifted.iteration += own.iteration;
      shifted.evaluations += own.evaluations;
      observer_(shifted, with_polish(own, s));
    };
    polished = nm.run(problem, evaluator, own.gbest_position, gbest, control);
  }
  for (IterationReport r : polished.history) {
    r.iteration += own.iteration;
    r.evaluations += own.evaluations;
    result.history.push_back(std::move(r));
  }
  if (polished.stop == PolishStop::cancelled) result.stop = StopReason::cancelled;
  PolishSummary summary;
  summary.budget = settings_->evaluations;
  summary.evaluations = polished.state.evaluations;
  summary.cost_before = own.gbest_cost;
  summary.cost_after = own.gbest_cost;
  summary.stop = polished.stop;
  if (polished.state.steps > 0) {
    const PolishState& p = polished.state;
    if (better(Standing{p.costs[0], p.violations[0], p.status[0]}, gbest)) {
      best_.assign(p.vertices.begin(),
                   p.vertices.begin() + static_cast<std::ptrdiff_t>(p.dimension));
      summary.cost_after = p.costs[0];
    }
    result.state = with_polish(own, p);
  }
  summary_ = summary;
}

std::span<const double> PolishPhase::best_position(const PsoResult& result) const {
  if (best_.empty()) return result.state.gbest_position;
  return best_;
}

}  // namespace ehatune
