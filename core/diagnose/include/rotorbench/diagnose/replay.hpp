#pragma once
// Replay of a log through the model, the two ways the gap diagnosis compares a
// model with a flight:
//  * equation error: at every row the model's derivative at the logged state (rotor speeds
//    imposed) against the measured angular acceleration and specific force. Cheap, O(rows), no
//    integration, so the candidate fits use it (EquationErrorReplay prepares a log once);
//  * output error by multiple shooting: a multirotor is open-loop unstable, so short windows are
//    integrated (RK4), each re-anchored to the logged state at its start, driven either by the
//    measured rotor speeds (airframe and aerodynamics only) or by the logged inputs through the
//    motor model (adds the motor model), so the gap splits between the motor model and the rest.
// Both return diag::Prediction (diagnose/types.hpp) with Log CSV v1 channel names, SI.
//
// What the replay builds from a log row (columns by Log CSV v1 name, NaN = missing): attitude
// from qw..qz, else phi/theta/psi, else level; body rates from p, q, r (required); rotor speeds
// from w1..wN (required); velocity from vx, vy, vz, else at rest; height from z, else 100 m up
// (no ground effect). The vehicle's sensor effect (rate-gyro latency and low-pass), when on, is
// applied to the predicted rate channels, since the logged rates went through it.
// Bad input (missing column, time not increasing, too few rows, options out of range, inputs of
// another kind than the vehicle's) is an InputError naming the log file and the column or option.
#include <cstddef>
#include <string>
#include <vector>

#include "rotorbench/diagnose/types.hpp"
#include "rotorbench/io/log_csv.hpp"
#include "rotorbench/physics/model.hpp"

namespace rb::diag {

/// What drives the rotors in the output-error replay.
enum class Drive {
  MeasuredSpeeds,  ///< logged w1..wN imposed (interpolated at every RK4 stage): isolates airframe and aero
  Inputs,          ///< logged inputs (u, thr, duty, wcmd or T by motor.input) through the motor model
};
const char* toString(Drive d);

struct EquationErrorOptions {
  /// Width W of the centred local quadratic (Savitzky-Golay) fit [s]: its slope gives the
  /// measured angular acceleration, its value smooths the measured specific force, and the
  /// predicted channels go through the very same filter. It sets the comparison's bandwidth: the
  /// slope's gain against an ideal derivative is 1 - (2 pi f W)^2 / 40 at low f (at 0.05 s: 1 %
  /// at 2 Hz, 6 % at 5 Hz, half at 16 Hz). Rows within W/2 of the log's ends get NaN.
  double smoothing_s = 0.05;
  /// The rotor speeds are taken at t - time_offset_s (interpolated): > 0 when the outputs lag
  /// the rotor speeds, the sign of TimeOffset::lag_s (io/log_import.hpp) [s].
  double time_offset_s = 0.0;
};

struct OutputErrorOptions {
  double window_s = 0.5;          ///< multiple-shooting window [s]
  double dt_s = 1e-3;             ///< RK4 step, shortened to land on every log row (thesis: 1e-4) [s]
  Drive drive = Drive::MeasuredSpeeds;
  double time_offset_s = 0.0;     ///< drive (speeds or inputs) taken at t - time_offset_s [s]
  double max_body_rate_rad_s = 200.0;  ///< |omega_B| beyond this cuts a window off (as RunOptions)
  /// The windows are the vehicles of one batch (core/batch), stepped together; false: every
  /// window through the scalar engine (the same bits: for checks and timing).
  bool vectorise = true;
};

/// What a replay did: its short report.
struct ReplayReport {
  std::string method;               ///< "equation error" or "output error, measured speeds, 0.5 s windows"
  std::size_t rows = 0;             ///< rows of the log
  std::size_t samples_predicted = 0;  ///< rows with a finite prediction of the first rate channel
  int windows_run = 0;              ///< output error: windows integrated
  int windows_diverged = 0;         ///< cut off at a non-finite state, |omega| or rotor speed over its limit
  int windows_skipped = 0;          ///< anchor row not finite (e.g. a NaN cell): not run
  int windows_vectorised = 0;       ///< windows stepped by the batch's vectorised kernel (the rest: scalar)
  std::vector<double> diverged_at_s;  ///< log time of each cut
  std::string summary() const;      ///< one line for the terminal
};

namespace detail {
/// Local quadratic least squares (Savitzky-Golay) on a non-uniform time grid: for every row k,
/// weights over the rows within +-width/2 of t_k give the fitted value and slope at t_k.
struct LocalQuadratic {
  std::vector<std::size_t> first, start;
  std::vector<int> count;  ///< 0: no fit at this row (its window is cut by the log's ends)
  std::vector<double> value_w, slope_w;
  /// Throws InputError(file, 0, option) if a window holds fewer than 3 distinct times.
  void build(const std::vector<double>& t, double width_s, const std::string& file, const char* option);
  double value(std::size_t k, const std::vector<double>& y) const;  ///< NaN where count is 0
  double slope(std::size_t k, const std::vector<double>& y) const;
  /// Values (slope = false) or slopes at row k of three sequences in one pass over the weights.
  void apply3(std::size_t k, bool slope, const std::vector<double>* const y[3], double out[3]) const;
};
}  // namespace detail

/// A log prepared for repeated equation-error evaluation: the logged states, the measured
/// angular accelerations and the smoothing weights are computed once (O(rows x window));
/// evaluate() then costs one model derivative and a few weighted sums per row and allocates
/// nothing once `out` has been filled by an earlier call. Uses an internal workspace: one object
/// per thread.
class EquationErrorReplay {
 public:
  /// n_rotors: the vehicle's rotor count (w1..wN must be logged).
  EquationErrorReplay(const LogData& log, int n_rotors, const EquationErrorOptions& o = {});
  /// Predicted "pdot","qdot","rdot" and, when ax, ay, az are logged, "ax","ay","az" for model m
  /// (m's rotor count must be n_rotors). m's motor model plays no part: the speeds are imposed
  /// and the rotor-acceleration torque follows from the logged speeds themselves.
  void evaluate(const Model& m, Prediction* out, ReplayReport* report = nullptr);
  /// Re-interpolate the rotor speeds for another time offset (EquationErrorOptions::time_offset_s):
  /// O(rows), no allocation, so a latency fit need not prepare the log again.
  void setTimeOffset(double time_offset_s);
  std::size_t rows() const { return t_.size(); }

 private:
  Prediction base_;  // t_s, measured channels, NaN predictions, window = -1
  std::vector<double> t_;
  std::vector<State> x_;  // logged states, rotor speeds at t - time offset
  std::vector<double> w_log_[kMaxRotors];  // rotor speeds as logged
  std::vector<double> w_bridged_[kMaxRotors];  // the same, gaps bridged linearly, ends held
  detail::LocalQuadratic sg_;
  int n_ = 0;
  double smoothing_s_ = 0.0;
  bool has_sf_ = false;
  std::vector<double> work_[7];  // angular accelerations (then their integrals), specific forces, spin sum
  std::vector<double> sensor_work_;
};

/// Equation error of model m on a log (builds an EquationErrorReplay and evaluates it once).
Prediction equationError(const Model& m, const LogData& log, const EquationErrorOptions& o = {},
                         ReplayReport* report = nullptr);

/// Output error by multiple shooting: predicted "p","q","r"; "phi","theta","psi" when the log
/// has an attitude; "w1".."wN" for drive Inputs; "vz" and "ax","ay","az" when logged.
/// Prediction::window is the window index of each row (-1: not replayed). A window that diverges
/// is cut off at that row (NaN after it) and counted in the report.
Prediction outputError(const Vehicle& v, const LogData& log, const OutputErrorOptions& o = {},
                       ReplayReport* report = nullptr);


}  // namespace rb::diag
