#pragma once
/// @file identification.hpp
/// Plant identification (docs/model.md "Identification"): fit named rig parameters to a measured
/// response. The data are samples `(t_i, x_p_i)` with either the command `u_i` (open loop) or the
/// reference `x_r_i` (closed loop with the job's controller), each held from `t_i` to `t_(i+1)`
/// (zero-order hold), every `t_i = n_i T_c` on the control grid. A candidate rig is replayed from
/// rest at `t = 0` through the data's last time; the cost is
/// `sqrt(mean_i (x_p_sim(t_i) - x_p_i)^2)`.
///
/// The replay runs in the lane engine's kernel (one lane per candidate rig, lane_engine.hpp):
/// the RK4 steps between two control instants are exactly those of a closed-loop run, only the
/// command at the instant comes from the data (open loop) or from the controller on the held
/// measured reference (closed loop). detail::replay_scalar is the same replay on the scalar path
/// (EhaPlant::derivative and rk4_step); both give the same bits.

#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "ehatune/core/cancel_token.hpp"
#include "ehatune/core/controller.hpp"
#include "ehatune/core/eha_plant.hpp"
#include "ehatune/core/objective.hpp"
#include "ehatune/core/problem.hpp"
#include "ehatune/core/pso.hpp"
#include "ehatune/core/rig_params.hpp"
#include "ehatune/core/simulator.hpp"

namespace ehatune {

/// A rig parameter the identification may fit, by its `plant` name.
struct IdentifiableParameter {
  std::string_view name;
  double RigParams::*member = nullptr;
};
/// Every fittable rig parameter, in RigParams order: all of RigParams but `u_max` (the
/// controller's rail and, open loop, not a property of the response).
[[nodiscard]] const std::vector<IdentifiableParameter>& identifiable_parameters();
/// The parameter of that name, nullopt when unknown or not fittable.
[[nodiscard]] std::optional<IdentifiableParameter> identifiable_parameter(std::string_view name);

/// One searched rig parameter. With `log_scale` the optimiser moves in `log10(value)`.
struct IdentifiedDimension {
  std::string name;  ///< an identifiable_parameters() name
  double lower = 0.0;
  double upper = 1.0;
  bool log_scale = false;
};
/// docs/model.md: searched in log10 when the range spans more than a decade,
/// `lower > 0 and upper > 10 lower`.
[[nodiscard]] bool spans_decades(double lower, double upper);

enum class IdentificationMode { open_loop, closed_loop };
[[nodiscard]] std::string_view to_string(IdentificationMode mode);

/// The measured response. `input` is the command `u_i` [V] (open loop) or the reference `x_r_i`
/// [m] (closed loop); `t` [s], `x_p` [m]. All three have the same length.
struct MeasuredData {
  IdentificationMode mode = IdentificationMode::open_loop;
  std::vector<double> t;
  std::vector<double> input;
  std::vector<double> x_p;
  [[nodiscard]] std::size_t size() const { return t.size(); }
};

/// Most samples a data set may hold, and fewest.
inline constexpr std::size_t kMaxDataSamples = 1'000'000;
inline constexpr std::size_t kMinDataSamples = 10;

/// Control instants `n_i = t_i / T_c`, after checking: sizes equal and within the limits, every
/// value finite, `t_i >= 0` on the grid to 1e-9 relative (`|t_i/T_c - n_i| <= 1e-9 max(1, n_i)`),
/// `n_i` strictly increasing. Throws std::invalid_argument naming the first offending sample.
[[nodiscard]] std::vector<std::size_t> control_instants(const MeasuredData& data,
                                                        double control_period);

/// The data on the control grid, ready to replay.
struct ReplayData {
  IdentificationMode mode = IdentificationMode::open_loop;
  std::vector<std::size_t> instants;  ///< n_i, strictly increasing
  std::vector<double> input;          ///< u_i [V] or x_r_i [m]
  std::vector<double> x_p;            ///< measured x_p_i [m]
  std::vector<double> t;              ///< t_i as given [s]
};
/// control_instants() and the values. Throws std::invalid_argument as control_instants().
[[nodiscard]] ReplayData make_replay_data(const MeasuredData& data, double control_period);

/// The replay of one candidate rig.
struct ReplayResult {
  SimStatus status = SimStatus::ok;
  std::string message;          ///< why it failed, empty when ok
  double time_reached = 0.0;    ///< [s]
  std::size_t plant_steps = 0;  ///< RK4 steps taken
  /// Over the samples reached: e_i = x_p_i - x_p_sim(t_i) (so `rmse` is the fit RMSE), the
  /// command applied at t_i as u; no step metrics.
  Metrics metrics;
  /// x_p_sim(t_i) of every sample reached (filled only when asked).
  std::vector<double> simulated;
  /// The command applied at each sample reached [V] (filled only when asked).
  std::vector<double> command;
};

/// What the replay needs besides the rigs.
struct ReplaySetup {
  const ReplayData* data = nullptr;
  SimConfig timing{};  ///< control_period and step (duration unused)
  /// Closed loop: the controller (its parameters; a fresh state per lane). Null open loop.
  const Controller* controller = nullptr;
  std::optional<CancelToken> cancel;  ///< checked every control period
  bool keep_samples = false;          ///< fill ReplayResult::simulated and command
};

/// Replays every rig (`out[i]` for `plants[i]`) in the lane engine's kernel. At each control
/// instant `k = 0 .. n_last`: when `k = n_i` the position is sampled (`x_p_sim(t_i)`) and the
/// held input becomes sample i's (before `n_0` it is 0: no command, or a zero reference); the
/// command `u_k` is the held `u_i` (open loop, applied as given) or `controller.step` on
/// `e = x_r_i - x_p`, `e' = -v_p`, `e'' = -a_p`, `x_r''' = 0` (closed loop, saturated there);
/// then RK4 advances `T_c/h` steps under `u_k`. A lane that diverges or hits an end stop ends
/// with that status, as in simulate(). Throws std::invalid_argument for a bad setup.
void replay_lanes(std::span<const EhaPlant* const> plants, const ReplaySetup& setup,
                  std::span<ReplayResult> out);

namespace detail {
/// The same replay on the scalar path (tests compare its bits with replay_lanes).
[[nodiscard]] ReplayResult replay_scalar(const EhaPlant& plant, const ReplaySetup& setup);
}  // namespace detail

/// Identification as a Problem: a candidate sets the identified rig parameters of `base`
/// (log10 coordinates where the dimension says so), its cost is the replay's RMSE (a failed
/// replay or a rig that is not physical: the failure penalty of evaluate_cost, as a failed
/// simulation). Candidates are replayed in lanes, lane_group_width() at a time.
class IdentificationProblem final : public Problem {
 public:
  /// Throws std::invalid_argument for no dimension, an unknown or repeated parameter, bad
  /// bounds, a closed loop without controller parameters, or data that do not check.
  IdentificationProblem(RigParams base, std::vector<IdentifiedDimension> dimensions,
                        const MeasuredData& data, SimConfig timing,
                        std::optional<ControllerParams> controller);

  [[nodiscard]] std::size_t dimension() const override { return dimensions_.size(); }
  [[nodiscard]] Evaluation evaluate(std::span<const double> x) const override;
  void evaluate_batch(std::span<const double> xs, std::span<Evaluation> out,
                      const CancelToken& cancel) const override;
  [[nodiscard]] std::size_t preferred_batch() const override;

  /// The box in optimiser coordinates.
  [[nodiscard]] SearchBox box() const;
  /// Parameter values of a candidate in optimiser coordinates.
  [[nodiscard]] std::vector<double> values(std::span<const double> x) const;
  /// `base` with the candidate's parameter values.
  [[nodiscard]] RigParams rig(std::span<const double> x) const;
  /// The replay of one candidate, with its samples.
  [[nodiscard]] ReplayResult replay(std::span<const double> x) const;
  /// Replay length `t_last = n_last T_c` [s] (the `T` of the failure penalty).
  [[nodiscard]] double span() const;
  /// RK4 steps of one replay, `n_last T_c / h`.
  [[nodiscard]] std::size_t steps_per_replay() const;

  [[nodiscard]] const std::vector<IdentifiedDimension>& dimensions() const { return dimensions_; }
  [[nodiscard]] const ReplayData& data() const { return data_; }

 private:
  /// The candidate's plant, or nullopt (with why) when its rig is not physical.
  std::optional<EhaPlant> plant_of(std::span<const double> x, std::string& why) const;
  [[nodiscard]] Evaluation cost_of(const ReplayResult& r) const;

  RigParams base_;
  std::vector<IdentifiedDimension> dimensions_;
  std::vector<double RigParams::*> members_;
  ReplayData data_;
  SimConfig timing_;
  std::optional<Controller> controller_;
};

/// What an identification job found.
struct IdentificationOutcome {
  IdentificationMode mode = IdentificationMode::open_loop;
  std::size_t samples = 0;
  std::vector<IdentifiedDimension> dimensions;
  std::vector<double> values;  ///< fitted value of each dimension
  RigParams rig;               ///< the spec's rig with the fitted values
  double fit_rmse = 0.0;       ///< [m]
  ReplayResult replay;         ///< the fitted rig's replay, with its samples
  std::vector<double> t;       ///< the data's times [s]
  std::vector<double> measured;
};

}  // namespace ehatune
