#include "progress.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ostream>

namespace ehatune::cli {

std::string format_eta(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "--";
  const auto s = static_cast<long long>(std::llround(seconds));
  char buf[32];
  if (s < 60) {
    std::snprintf(buf, sizeof buf, "%llds", s);
  } else if (s < 3600) {
    std::snprintf(buf, sizeof buf, "%lldm%02llds", s / 60, s % 60);
  } else {
    std::snprintf(buf, sizeof buf, "%lldh%02lldm", s / 3600, (s % 3600) / 60);
  }
  return buf;
}

std::string progress_text(std::size_t iteration, std::size_t total, double gbest_cost,
                          std::optional<double> eta_seconds) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "%zu/%zu  gbest %.8g  ETA %s", iteration, total, gbest_cost,
                eta_seconds ? format_eta(*eta_seconds).c_str() : "--");
  return buf;
}

namespace {
/// "[#####...............] " (nothing when the total is unknown).
std::string bar(std::size_t iteration, std::size_t total, std::size_t width) {
  std::string line;
  if (total > 0) {
    const std::size_t filled = std::min(width, iteration * width / total);
    line.reserve(width + 3);
    line.push_back('[');
    line.append(filled, '#');
    line.append(width - filled, '.');
    line.append("] ");
  }
  return line;
}
}  // namespace

std::string progress_line(std::size_t iteration, std::size_t total, double gbest_cost,
                          std::optional<double> eta_seconds, std::size_t width) {
  std::string line = bar(iteration, total, width);
  line.append(progress_text(iteration, total, gbest_cost, eta_seconds));
  return line;
}

ProgressDisplay::ProgressDisplay(std::ostream& out, bool terminal, std::string id,
                                 std::size_t total)
    : out_(out),
      terminal_(terminal),
      id_(std::move(id)),
      total_(total),
      step_(total <= 20 ? 1 : (total + 19) / 20) {}

void ProgressDisplay::start(const std::string& status) {
  if (terminal_) {
    std::string line = bar(0, total_, 20);
    line.append("0/" + std::to_string(total_) + "  " + id_ + " " + status);
    draw(line);
  } else {
    out_ << id_ << " " << status << ", " << total_ << " iterations\n" << std::flush;
  }
}

std::optional<double> ProgressDisplay::eta(std::size_t iteration) const {
  if (!first_time_ || iteration <= first_iteration_ || total_ == 0) return std::nullopt;
  const double elapsed = std::chrono::duration<double>(Clock::now() - *first_time_).count();
  const double per_iteration = elapsed / static_cast<double>(iteration - first_iteration_);
  return per_iteration * static_cast<double>(total_ - std::min(iteration, total_));
}

void ProgressDisplay::iteration(const client::IterationProgress& p) {
  if (p.total_iterations > 0) total_ = p.total_iterations;
  if (!first_time_) {
    first_time_ = Clock::now();
    first_iteration_ = p.iteration;
  }
  last_iteration_ = p.iteration;
  last_gbest_ = p.gbest_cost;
  if (p.phase == client::Phase::polish) {
    polish_step(p);
    return;
  }
  const bool last = p.iteration >= total_;
  if (terminal_) {
    // At most 20 redraws a second, but always the first and the last.
    const auto now = Clock::now();
    if (!last && p.iteration != first_iteration_ &&
        now - last_draw_ < std::chrono::milliseconds(50)) {
      return;
    }
    last_draw_ = now;
    draw(progress_line(p.iteration, total_, p.gbest_cost, eta(p.iteration)));
  } else if (p.iteration == 1 || last || p.iteration % step_ == 0) {
    out_ << id_ << " iteration "
         << progress_text(p.iteration, total_, p.gbest_cost, eta(p.iteration)) << "\n"
         << std::flush;
  }
}

void ProgressDisplay::polish_step(const client::IterationProgress& p) {
  // Polish entries continue the iteration count past the swarm's budget: the bar stays full and
  // the line counts Nelder-Mead steps instead (at most 20 redraws a second; on a log the first
  // step and every tenth).
  if (polish_first_iteration_ == 0) polish_first_iteration_ = p.iteration;
  const std::size_t step = p.iteration - polish_first_iteration_ + 1;
  char buf[96];
  std::snprintf(buf, sizeof buf, "polish step %zu  gbest %.8g", step, p.gbest_cost);
  if (terminal_) {
    const auto now = Clock::now();
    if (step != 1 && now - last_draw_ < std::chrono::milliseconds(50)) return;
    last_draw_ = now;
    draw(bar(total_, total_, 20) + buf);
  } else if (step == 1 || step % 10 == 0) {
    out_ << id_ << " " << buf << "\n" << std::flush;
  }
}

void ProgressDisplay::draw(const std::string& line) {
  std::string padded = line;
  if (padded.size() < drawn_width_) padded.append(drawn_width_ - padded.size(), ' ');
  drawn_width_ = line.size();
  out_ << "\r" << padded << std::flush;
  on_line_ = true;
}

void ProgressDisplay::break_line() {
  if (on_line_) out_ << "\n" << std::flush;
  on_line_ = false;
  drawn_width_ = 0;
}

void ProgressDisplay::finish(const client::JobInfo& job) {
  ProgressSummary s;
  s.status = std::string(client::to_string(job.status));
  s.iteration = job.progress.iteration;
  s.iterations = job.progress.iterations;
  s.evaluations = job.progress.evaluations;
  s.best_cost = job.best_cost;
  s.elapsed_seconds = job.progress.elapsed_seconds;
  s.error_message = job.error_message;
  finish(s);
}

void ProgressDisplay::finish(const ProgressSummary& s) {
  break_line();
  char buf[64];
  if (polish_first_iteration_ != 0 && s.iteration >= polish_first_iteration_) {
    // The swarm's iterations, then the polish's steps (its entries continue the count).
    out_ << id_ << " " << s.status << ": " << polish_first_iteration_ - 1 << "/" << s.iterations
         << " iterations + " << s.iteration - polish_first_iteration_ + 1 << " polish steps, "
         << s.evaluations << " evaluations";
  } else {
    out_ << id_ << " " << s.status << ": " << s.iteration << "/" << s.iterations << " iterations, "
         << s.evaluations << " evaluations";
  }
  if (s.best_cost) {
    std::snprintf(buf, sizeof buf, "%.8g", *s.best_cost);
    out_ << ", gbest " << buf;
  }
  if (s.elapsed_seconds) {
    std::snprintf(buf, sizeof buf, "%.1f", *s.elapsed_seconds);
    out_ << ", " << buf << " s";
  }
  if (s.error_message && !s.error_message->empty()) out_ << " (" << *s.error_message << ")";
  out_ << "\n" << std::flush;
}

}  // namespace ehatune::cli
