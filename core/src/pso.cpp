#include "ehatune/core/pso.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "check.hpp"

namespace ehatune {

using detail::describe;
using detail::require;

void validate(const SearchBox& box) {
  require(!box.lower.empty(), "search box dimension", box.lower.size(), ">= 1");
  require(box.lower.size() == box.upper.size(), "upper bound count", box.upper.size(),
          describe(box.lower.size()) + " (one per lower bound)");
  for (std::size_t i = 0; i < box.lower.size(); ++i) {
    const std::string at = "bound[" + std::to_string(i) + "]";
    require(std::isfinite(box.lower[i]), at + ".lower", box.lower[i], "finite");
    require(std::isfinite(box.upper[i]), at + ".upper", box.upper[i], "finite");
    require(box.lower[i] < box.upper[i], at + ".upper", box.upper[i],
            "> lower = " + describe(box.lower[i]));
  }
}

void validate(const PsoSettings& s) {
  require(s.particles >= 1, "particles", s.particles, ">= 1");
  require(s.iterations >= 1, "iterations", s.iterations, ">= 1");
  require(std::isfinite(s.w_max) && std::isfinite(s.w_min) && s.w_min <= s.w_max, "w_min", s.w_min,
          "finite and <= w_max = " + describe(s.w_max));
  require(std::isfinite(s.c1) && s.c1 >= 0.0, "c1", s.c1, "finite and >= 0");
  require(std::isfinite(s.c2) && s.c2 >= 0.0, "c2", s.c2, "finite and >= 0");
  require(std::isfinite(s.velocity_clamp) && s.velocity_clamp > 0.0, "velocity_clamp",
          s.velocity_clamp, "finite and > 0");
  require(std::isfinite(s.stall_tolerance) && s.stall_tolerance >= 0.0, "stall_tolerance",
          s.stall_tolerance, "finite and >= 0");
  require(std::isfinite(s.max_seconds) && s.max_seconds >= 0.0, "max_seconds", s.max_seconds,
          "finite and >= 0");
}

bool better(const Standing& a, const Standing& b) {
  if (!std::isfinite(b.cost)) return a.cost < b.cost;  // unevaluated incumbent
  const bool a_failed = a.status != SimStatus::ok;
  const bool b_failed = b.status != SimStatus::ok;
  if (a_failed != b_failed) return !a_failed;
  if (a_failed) return a.cost < b.cost;
  const bool a_feasible = a.violation == 0.0;
  const bool b_feasible = b.violation == 0.0;
  if (a_feasible != b_feasible) return a_feasible;
  if (a_feasible) return a.cost < b.cost;
  return a.violation < b.violation;
}

std::string_view to_string(StopReason reason) {
  switch (reason) {
    case StopReason::iterations:
      return "iterations";
    case StopReason::stalled:
      return "stalled";
    case StopReason::time_budget:
      return "time_budget";
    case StopReason::cancelled:
      return "cancelled";
  }
  return "unknown";
}

ParticleSwarm::ParticleSwarm(PsoSettings settings, SearchBox box,
                             std::vector<std::vector<double>> initial)
    : settings_(settings), box_(std::move(box)), initial_(std::move(initial)) {
  validate(settings_);
  validate(box_);
  require(initial_.size() <= settings_.particles, "initial particle count", initial_.size(),
          "<= particles = " + describe(settings_.particles));
  for (std::size_t p = 0; p < initial_.size(); ++p) {
    require(initial_[p].size() == box_.dimension(), "initial[" + std::to_string(p) + "] size",
            initial_[p].size(), describe(box_.dimension()));
    for (std::size_t d = 0; d < box_.dimension(); ++d) {
      const double v = initial_[p][d];
      require(v >= box_.lower[d] && v <= box_.upper[d],
              "initial[" + std::to_string(p) + "][" + std::to_string(d) + "]", v,
              "within [" + describe(box_.lower[d]) + ", " + describe(box_.upper[d]) + "]");
    }
  }
  for (std::size_t d = 0; d < box_.dimension(); ++d) {
    max_velocity_.push_back(settings_.velocity_clamp * (box_.upper[d] - box_.lower[d]));
  }
}

SwarmState ParticleSwarm::initial_state() const {
  const std::size_t n = settings_.particles;
  const std::size_t dim = box_.dimension();
  SwarmState s;
  s.dimension = dim;
  s.positions.resize(n * dim);
  s.velocities.resize(n * dim);
  s.pbest_positions.resize(n * dim);
  s.pbest_costs.assign(n, std::numeric_limits<double>::infinity());
  s.pbest_status.assign(n, SimStatus::ok);
  s.pbest_violations.assign(n, 0.0);
  s.gbest_position.assign(dim, 0.0);
  s.gbest_cost = std::numeric_limits<double>::infinity();
  s.rng.reserve(n);
  for (std::size_t p = 0; p < n; ++p) {
    Rng rng(settings_.seed, p);
    for (std::size_t d = 0; d < dim; ++d) {
      // Both draws always happen, so a particle's stream does not depend on `initial`.
      const double x = rng.uniform(box_.lower[d], box_.upper[d]);
      const double v = rng.uniform(-max_velocity_[d], max_velocity_[d]);
      s.positions[p * dim + d] = p < initial_.size() ? initial_[p][d] : x;
      s.velocities[p * dim + d] = v;
    }
    s.rng.push_back(rng.state());
  }
  s.pbest_positions = s.positions;
  return s;
}

void ParticleSwarm::check_compatible(const SwarmState& s) const {
  const std::size_t n = settings_.particles;
  const std::size_t dim = box_.dimension();
  require(s.dimension == dim, "swarm state dimension", s.dimension, describe(dim));
  require(s.rng.size() == n, "swarm state particles", s.rng.size(), describe(n));
  require(s.positions.size() == n * dim && s.velocities.size() == n * dim &&
              s.pbest_positions.size() == n * dim,
          "swarm state position/velocity/pbest sizes", s.positions.size(), describe(n * dim));
  require(s.pbest_costs.size() == n && s.pbest_status.size() == n, "swarm state pbest cost count",
          s.pbest_costs.size(), describe(n));
  require(s.pbest_violations.size() == n, "swarm state pbest violation count",
          s.pbest_violations.size(), describe(n));
  require(s.gbest_position.size() == dim, "swarm state gbest size", s.gbest_position.size(),
          describe(dim));
  require(!s.polish, "swarm state polish", "present",
          "absent (a polish under way is split off first: PolishPhase)");
  require(s.iteration <= settings_.iterations, "swarm state iteration", s.iteration,
          "<= iterations = " + describe(settings_.iterations));
}

namespace {
/// Mean Euclidean distance to the centroid, each dimension divided by its range.
double diversity(const SwarmState& s, const SearchBox& box, const std::vector<double>& x) {
  const std::size_t n = s.particles();
  const std::size_t dim = s.dimension;
  std::vector<double> centroid(dim, 0.0);
  for (std::size_t p = 0; p < n; ++p)
    for (std::size_t d = 0; d < dim; ++d) centroid[d] += x[p * dim + d];
  for (double& c : centroid) c /= static_cast<double>(n);
  double total = 0.0;
  for (std::size_t p = 0; p < n; ++p) {
    double sq = 0.0;
    for (std::size_t d = 0; d < dim; ++d) {
      const double diff = (x[p * dim + d] - centroid[d]) / (box.upper[d] - box.lower[d]);
      sq += diff * diff;
    }
    total += std::sqrt(sq);
  }
  return total / static_cast<double>(n);
}
}  // namespace

std::optional<IterationReport> ParticleSwarm::iterate(const Problem& problem,
                                                      const BatchEvaluator& evaluator,
                                                      SwarmState& s,
                                                      const CancelToken& cancel) const {
  const std::size_t n = settings_.particles;
  const std::size_t dim = box_.dimension();
  require(problem.dimension() == dim, "problem dimension", problem.dimension(), describe(dim));
  require(s.iteration < settings_.iterations, "iteration", s.iteration,
          "< iterations = " + describe(settings_.iterations) + " (budget already spent)");

  std::vector<Evaluation> evals(n);
  evaluator.evaluate(problem, s.positions, evals, cancel);
  if (cancel.cancelled()) return std::nullopt;

  IterationReport report;
  report.best_cost = std::numeric_limits<double>::infinity();
  double sum = 0.0;
  std::size_t ok = 0;
  for (std::size_t p = 0; p < n; ++p) {
    const Evaluation& e = evals[p];
    report.best_cost = std::min(report.best_cost, e.cost);
    report.plant_steps += e.plant_steps;
    if (e.status == SimStatus::ok) {
      sum += e.cost;
      ++ok;
    } else {
      ++report.failed;
    }
    if (better(Standing{e.cost, e.violation, e.status},
               Standing{s.pbest_costs[p], s.pbest_violations[p], s.pbest_status[p]})) {
      s.pbest_costs[p] = e.cost;
      s.pbest_status[p] = e.status;
      s.pbest_violations[p] = e.violation;
      std::copy_n(s.positions.begin() + static_cast<std::ptrdiff_t>(p * dim), dim,
                  s.pbest_positions.begin() + static_cast<std::ptrdiff_t>(p * dim));
    }
  }
  // gbest: the best personal best in Deb's order, lowest index on ties.
  for (std::size_t p = 0; p < n; ++p) {
    if (better(Standing{s.pbest_costs[p], s.pbest_violations[p], s.pbest_status[p]},
               Standing{s.gbest_cost, s.gbest_violation, s.gbest_status})) {
      s.gbest_cost = s.pbest_costs[p];
      s.gbest_status = s.pbest_status[p];
      s.gbest_violation = s.pbest_violations[p];
      std::copy_n(s.pbest_positions.begin() + static_cast<std::ptrdiff_t>(p * dim), dim,
                  s.gbest_position.begin());
    }
  }
  report.diversity = diversity(s, box_, s.positions);
  s.evaluations += n;
  ++s.iteration;

  // Stall bookkeeping: progress is an improvement of more than stall_tolerance * |reference|,
  // or a lower total violation (failed runs cost >= kFailurePenalty, successful ones less).
  const auto failed = [](double cost) {
    return cost >= kFailurePenalty ? SimStatus::diverged : SimStatus::ok;
  };
  const double tolerated =
      s.stall_reference_cost - settings_.stall_tolerance * std::abs(s.stall_reference_cost);
  const bool progress =
      s.gbest_violation == s.stall_reference_violation
          ? s.gbest_cost < tolerated
          : better(Standing{s.gbest_cost, s.gbest_violation, failed(s.gbest_cost)},
                   Standing{s.stall_reference_cost, s.stall_reference_violation,
                            failed(s.stall_reference_cost)});
  if (s.iteration == 1 || progress) {
    s.stall_reference_cost = s.gbest_cost;
    s.stall_reference_violation = s.gbest_violation;
    s.last_improvement = s.iteration;
  }

  // Move the swarm for the next iteration (none after the last).
  if (s.iteration < settings_.iterations) {
    // Moves k = 0 .. K-2 follow the K evaluations; k_max = K-2 so the first move uses w_max and
    // the last w_min.
    const double k = static_cast<double>(s.iteration - 1);
    const double k_max = static_cast<double>(std::max<std::size_t>(settings_.iterations, 3) - 2);
    const double w = settings_.w_max - (settings_.w_max - settings_.w_min) * k / k_max;
    for (std::size_t p = 0; p < n; ++p) {
      Rng rng(s.rng[p]);
      for (std::size_t d = 0; d < dim; ++d) {
        const std::size_t i = p * dim + d;
        const double r1 = rng.uniform();
        const double r2 = rng.uniform();
        double v = w * s.velocities[i] +
                   settings_.c1 * r1 * (s.pbest_positions[i] - s.positions[i]) +
                   settings_.c2 * r2 * (s.gbest_position[d] - s.positions[i]);
        v = std::clamp(v, -max_velocity_[d], max_velocity_[d]);
        s.velocities[i] = v;
        s.positions[i] = std::clamp(s.positions[i] + v, box_.lower[d], box_.upper[d]);
      }
      s.rng[p] = rng.state();
    }
  }

  report.iteration = s.iteration;
  report.evaluations = s.evaluations;
  report.gbest_position = s.gbest_position;
  report.gbest_cost = s.gbest_cost;
  report.gbest_status = s.gbest_status;
  report.gbest_violation = s.gbest_violation;
  if (ok > 0) report.mean_cost = sum / static_cast<double>(ok);
  return report;
}

PsoResult ParticleSwarm::run(const Problem& problem, const BatchEvaluator& evaluator,
                             const PsoRunControl& control) const {
  using Clock = std::chrono::steady_clock;
  require(std::isfinite(control.elapsed_before) && control.elapsed_before >= 0.0, "elapsed_before",
          control.elapsed_before, "a finite number of seconds >= 0");
  const auto start = Clock::now();
  const auto elapsed = [&] {
    return control.elapsed_before + std::chrono::duration<double>(Clock::now() - start).count();
  };

  PsoResult result;
  if (control.resume) {
    check_compatible(*control.resume);
    result.state = *control.resume;
  } else {
    result.state = initial_state();
  }
  SwarmState& s = result.state;
  result.stop = StopReason::iterations;
  while (s.iteration < settings_.iterations) {
    // The stall rule is checked before each iteration, so a swarm restored at a stall point
    // stops where the uninterrupted run stopped.
    if (settings_.stall_iterations > 0 && s.iteration > 0 &&
        s.iteration - s.last_improvement >= settings_.stall_iterations) {
      result.stop = StopReason::stalled;
      break;
    }
    if (control.cancel.cancelled()) {
      result.stop = StopReason::cancelled;
      break;
    }
    if (settings_.max_seconds > 0.0 && elapsed() >= settings_.max_seconds) {
      result.stop = StopReason::time_budget;
      break;
    }
    std::optional<IterationReport> report = iterate(problem, evaluator, s, control.cancel);
    if (!report) {
      result.stop = StopReason::cancelled;
      break;
    }
    result.history.push_back(*report);
    if (control.observer) control.observer(*report, s);
  }
  result.elapsed_seconds = elapsed();
  return result;
}

}  // namespace ehatune
