#pragma once
// A simulation run: model + integrator + maneuver (open-loop schedule or PID cascade) + sensor
// model + divergence watch. step() advances one fixed dt and allocates nothing.
#include <functional>
#include <string>
#include <vector>

#include "rotorbench/io/log_csv.hpp"
#include "rotorbench/physics/integrators.hpp"
#include "rotorbench/sim/control.hpp"
#include "rotorbench/sim/maneuver.hpp"
#include "rotorbench/sim/metrics.hpp"
#include "rotorbench/sim/trim.hpp"

namespace rb {

struct RunOptions {
  double dt_s = 1e-4;                  ///< integration step (thesis 000 §3.4)
  IntegratorKind integrator = IntegratorKind::Rk4;
  double duration_s = 0.0;             ///< 0: the maneuver's duration
  double log_rate_Hz = 1000.0;         ///< rows per simulated second in the log
  double max_body_rate_rad_s = 200.0;  ///< divergence threshold on |omega_B|
};

/// Where the inputs come from: the maneuver, the user's per-motor values, or the user's
/// setpoints through the PID cascade (the GUI's manual and assisted modes).
enum class InputMode { Maneuver, Manual, Assisted };

/// Simulation's limits on a finite state after a step: |omega_B| <= max_body_rate, above the ground
/// (z_W <= 0, unless on the gimbal), |v_W| <= 300 m/s, every |w_i| <= propeller.max_speed.
/// Returns false with *why = one line naming the value, the limit and t_s.
bool stateWithinLimits(const Model& model, const State& x, double t_s, double max_body_rate_rad_s, std::string* why);
/// Every rotor's input finite and inside Model::inputRange; false with *why naming motor, value,
/// range and t_s. Inputs are checked, never clamped.
bool inputsWithinRange(const Model& model, const RotorArray& u, double t_s, std::string* why);

class Simulation {
 public:
  /// Trim at the maneuver's condition and start there. Returns "" or why it cannot start.
  std::string init(const Vehicle& v, const Maneuver& m, const RunOptions& o);
  /// Advance one dt. Returns false once finished or diverged (see reason()).
  bool step();

  /// Hold these per-motor inputs (vehicle input unit) from the next step on; range-checked
  /// like any input. Switches to InputMode::Manual.
  void setManualInputs(const RotorArray& u);
  /// Fly these setpoints through the cascade. Returns "" or why not (no [controller]).
  std::string setAssistedSetpoint(const Setpoint& sp);
  /// Back to the maneuver's own schedule.
  void useManeuverInputs();
  /// Replace the state (e.g. with the first row of a log being replayed). Returns "" or why it
  /// is not usable (not finite, not a unit quaternion).
  std::string setState(const State& x);
  InputMode inputMode() const { return mode_; }

  double time() const { return t_; }
  long steps() const { return steps_; }
  bool finished() const { return finished_; }
  bool diverged() const { return diverged_; }
  const std::string& reason() const { return reason_; }
  const State& state() const { return x_; }
  const Input& input() const { return u_; }
  const Model& model() const { return model_; }
  const Maneuver& maneuver() const { return man_; }
  const RunOptions& options() const { return opt_; }
  const TrimResult& trimResult() const { return trim_; }
  const Setpoint& setpoint() const { return sp_; }
  /// Rates as the (optional) sensor model reports them: delayed and low-passed.
  const Eigen::Vector3d& measuredRates() const { return gyro_meas_; }
  long saturationSteps() const { return saturated_steps_; }
  /// The current sample, with every term evaluated at the current state.
  LogRow sample(Terms* terms = nullptr) const;

 private:
  void computeInput();
  void runController(const Setpoint& sp);
  void updateSensor();
  bool checkState();

  Model model_;
  Maneuver man_;
  RunOptions opt_;
  TrimResult trim_;
  CascadeController ctrl_;
  Setpoint sp_;
  InputMode mode_ = InputMode::Maneuver;
  RotorArray manual_u_ = RotorArray::Zero();
  Setpoint assisted_sp_;
  State x_;
  State x_prev_;  // last good state, to explain a failure
  Input u_;
  Dopri5Stats dp_;
  double t_ = 0.0;
  double t_end_ = 0.0;
  long steps_ = 0;
  long ctrl_every_ = 1;
  long saturated_steps_ = 0;
  bool finished_ = false;
  bool diverged_ = false;
  std::string reason_;
  std::array<Eigen::Array<double, kMaxRotors, 1>, 4> axis_sign_{};
  std::vector<Eigen::Vector3d> delay_line_;  // sized at init, never resized in step()
  std::size_t delay_head_ = 0;
  Eigen::Vector3d gyro_meas_ = Eigen::Vector3d::Zero();
  double lpf_alpha_ = 1.0;
  double last_battery_V_ = 0.0;
};

struct ChannelMetrics {
  std::string channel;
  double start_s = 0.0;
  double target = 0.0;
  StepMetrics metrics;
};

struct RunSummary {
  bool diverged = false;
  std::string reason;
  double t_end_s = 0.0;
  long steps = 0;
  long rows = 0;
  Eigen::Vector3d peak_euler_rad = Eigen::Vector3d::Zero();
  Eigen::Vector3d peak_rate_rad_s = Eigen::Vector3d::Zero();
  double w_min_rad_s = 0.0, w_max_rad_s = 0.0;
  double climb_rate_end_m_s = 0.0;
  long saturation_steps = 0;
  std::vector<ChannelMetrics> metrics;  ///< closed-loop step/doublet segments (seed 003 metrics)
};

/// Seed 003 metrics of every closed-loop step or doublet segment (first half of a doublet) of a
/// maneuver, from sampled responses: ys[0..2] = phi, theta, psi [rad], ys[3..5] = p, q, r [rad/s].
std::vector<ChannelMetrics> maneuverMetrics(const Maneuver& m, const std::vector<double>& t,
                                            const std::array<std::vector<double>, 6>& ys);

/// Run to the end, writing every log sample to `log` (may be null) and flushing it on stop.
/// `before_step` (may be empty) runs before every step, e.g. to feed a replayed log's inputs.
RunSummary runSimulation(Simulation* sim, LogCsvWriter* log, const std::function<void()>& before_step = {});
/// Receives every row a run logs.
using LogSink = std::function<void(const LogRow&)>;
/// runSimulation with the logged rows handed to `sink` (may be empty) instead of a file: the same
/// rows, the same summary (the Python module keeps them in memory).
RunSummary runSimulationRows(Simulation* sim, const LogSink& sink, const std::function<void()>& before_step = {});

/// Open-loop replay of a log (`rotorbench run --replay`, the GUI's replay): start `sim` at hover
/// trim on v for the log's duration, overwrite the state with what the log's first row holds
/// (q_WB or Euler angles, body rates, NED velocity, rotor speeds), and hold each row's inputs
/// (the family of v's motor.input: u, thr, duty, wcmd or T) until the next row. Returns "" or
/// why the log cannot be replayed on v (an input column missing, an empty input cell).
std::string startReplay(Simulation* sim, const Vehicle& v, const LogData& log, const RunOptions& o);
/// The rows of `log` from the first to the last where every input of the family of `k`
/// (rotors 1..n) is present: autopilot logs start and stop their actuator topics at other times
/// than their gyro. *dropped (may be null) = rows left out.
LogData inputSpan(const LogData& log, InputKind k, int n_rotors, std::size_t* dropped);
/// Run a replay started by startReplay to its end (or its divergence), logging as runSimulation.
RunSummary runReplay(Simulation* sim, const LogData& log, LogCsvWriter* out);
/// runReplay with the logged rows handed to `sink` (may be empty).
RunSummary runReplayRows(Simulation* sim, const LogData& log, const LogSink& sink);

}  // namespace rb
