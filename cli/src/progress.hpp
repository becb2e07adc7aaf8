#pragma once
// Progress of a job on a stream, the same for a local `tune` and a followed job (`submit --wait`,
// `wait`, `paper`): on a terminal one line redrawn with \r,
//   [#######.............] 37/100  gbest 0.00174203  ETA 7s
// otherwise plain lines (every iteration up to 20, else about 20 lines in all, and the last):
//   job-3 iteration 37/100  gbest 0.00174203  ETA 7s

#include <chrono>
#include <cstddef>
#include <iosfwd>
#include <optional>
#include <string>

#include "ehatune/client/types.hpp"

namespace ehatune::cli {

/// "7s", "3m12s", "1h05m".
[[nodiscard]] std::string format_eta(double seconds);

/// `I/N  gbest C  ETA E` (ETA "--" when unknown).
[[nodiscard]] std::string progress_text(std::size_t iteration, std::size_t total, double gbest_cost,
                                        std::optional<double> eta_seconds);

/// The bar line (without \r): `[###.....] I/N  gbest C  ETA E` (ETA "--" when unknown; no bar
/// when N is 0).
[[nodiscard]] std::string progress_line(std::size_t iteration, std::size_t total, double gbest_cost,
                                        std::optional<double> eta_seconds, std::size_t width = 20);

/// How a run ended, for the final line.
struct ProgressSummary {
  std::string status;  ///< "succeeded", "failed", "cancelled"
  std::size_t iteration = 0;
  std::size_t iterations = 0;
  std::size_t evaluations = 0;
  std::optional<double> best_cost;
  std::optional<double> elapsed_seconds;
  std::optional<std::string> error_message;
};

class ProgressDisplay {
 public:
  ProgressDisplay(std::ostream& out, bool terminal, std::string id, std::size_t total);
  ProgressDisplay(const ProgressDisplay&) = delete;
  ProgressDisplay& operator=(const ProgressDisplay&) = delete;

  /// Before any iteration: "job-3 queued, 100 iterations" (a bar at 0 on a terminal).
  void start(const std::string& status);
  void iteration(const client::IterationProgress& p);
  /// Ends the bar's line (a newline on a terminal, when a bar is shown). Idempotent.
  void break_line();
  /// The final line: "job-3 succeeded: 100/100 iterations, 3000 evaluations, gbest ..., 11.2 s".
  void finish(const client::JobInfo& job);
  void finish(const ProgressSummary& summary);

 private:
  void draw(const std::string& line);
  /// A history entry of the Nelder-Mead polish (phase "polish").
  void polish_step(const client::IterationProgress& p);
  [[nodiscard]] std::optional<double> eta(std::size_t iteration) const;

  using Clock = std::chrono::steady_clock;
  std::ostream& out_;
  bool terminal_;
  std::string id_;
  std::size_t total_;
  std::size_t step_;
  bool on_line_ = false;  ///< a bar is drawn and its line not ended
  std::size_t drawn_width_ = 0;
  std::optional<Clock::time_point> first_time_;
  std::size_t first_iteration_ = 0;
  Clock::time_point last_draw_{};
  std::size_t last_iteration_ = 0;
  double last_gbest_ = 0.0;
  std::size_t polish_first_iteration_ = 0;  ///< iteration of the first polish entry (0: none yet)
};

}  // namespace ehatune::cli
