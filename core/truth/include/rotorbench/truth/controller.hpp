#pragma once
// The truth vehicle's flight controller: a cascade position -> velocity -> acceleration ->
// attitude -> body rate -> torque -> mixer -> motor commands, run at its own rate on the sensed
// signals (gyro after the FC filter, attitude, velocity and position estimates).
//
// - Position and velocity: P on position, PI on velocity (with a clamped integrator), giving a
//   desired acceleration a_des; the thrust vector is f = m (a_des - g e_z) (NED).
// - Attitude: desired body z axis -f/|f| with the yaw setpoint (Lee, Leok, McClamroch,
//   "Geometric tracking control of a quadrotor UAV on SE(3)", IEEE CDC 2010): rotation error
//   e_R = vee(R_d^T R - R^T R_d) / 2, rate setpoint w_sp = -K_R e_R + feed-forward. In attitude
//   mode (doublets) the roll and pitch setpoints are given directly and only the vertical
//   loop stays closed.
// - Rate: PID on the body rates with the derivative on the (filtered) measurement, not on
//   the error, and a conditionally-integrated, clamped integrator (anti-windup); the torque is
//   J_ds alpha_cmd + w x J_ds w with the datasheet inertia.
// - Mixer: the pseudo-inverse of the allocation matrix of the DATASHEET geometry (the
//   controller believes the datasheet), with yaw given up first and the collective shifted
//   next when a rotor would leave its thrust range.
// - Commands: rotor speed sqrt(T_i / kT) (micro class) or the voltage of the datasheet's
//   steady-state motor relation V = R kQ w^2 / Ke + Ke w (heavy class). The mixer's upper thrust
//   limit follows the measured battery voltage through the same relation (the speed the motor
//   can reach on that voltage), as autopilots scale their output range with the battery
//   voltage, so that a sagging battery costs climb rate before it costs attitude authority.
#include <Eigen/Core>
#include <array>

#include "rotorbench/truth/rigid_body.hpp"

namespace rb::truth {

/// What the controller knows of the vehicle: the datasheet.
struct ControllerModel {
  double mass_kg = 1.0;
  Eigen::Vector3d inertia_diag_kg_m2 = Eigen::Vector3d::Ones();
  std::array<Eigen::Vector3d, kRotors> rotor_position_B_m{};
  std::array<int, kRotors> spin{{1, -1, 1, -1}};
  double kT = 1e-5, kQ = 1e-7;
  double max_speed_rad_s = 1000.0;
  bool speed_commands = true;  ///< micro: rotor speed commands; heavy: voltage commands
  double ke_V_s_per_rad = 0.01, resistance_ohm = 0.1, max_voltage_V = 25.2;
};

struct ControllerGains {
  Eigen::Vector3d rate_kp = Eigen::Vector3d(12, 12, 6);     ///< [1/s] angular acceleration per rad/s
  Eigen::Vector3d rate_ki = Eigen::Vector3d(24, 24, 6);     ///< [1/s^2]
  Eigen::Vector3d rate_kd = Eigen::Vector3d(0.02, 0.02, 0);  ///< [-] on the measured angular acceleration
  Eigen::Vector3d rate_i_limit = Eigen::Vector3d(4, 4, 2);  ///< integrator clamp [rad/s^2 / ki units: rad/s^2]
  double dterm_cutoff_Hz = 40.0;
  Eigen::Vector3d att_kp = Eigen::Vector3d(5, 5, 3);        ///< [1/s]
  Eigen::Vector3d rate_limit = Eigen::Vector3d(4, 4, 3);    ///< [rad/s]
  double pos_kp_xy = 0.7, vel_kp_xy = 1.6, vel_ki_xy = 0.3;  ///< [1/s], [1/s], [1/s^2]
  double pos_kp_z = 1.2, vel_kp_z = 3.0, vel_ki_z = 1.2;
  double max_speed_xy = 6.0, max_speed_z = 3.5;              ///< [m/s]
  double max_tilt_rad = 0.6;
  double min_thrust_fraction = 0.02;  ///< of the maximum, per rotor
  double rate_Hz = 500.0;
};

/// Where the vehicle should be (world NED) or, in attitude mode, how it should be tilted.
struct Setpoint {
  Eigen::Vector3d position_W_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity_W_m_s = Eigen::Vector3d::Zero();  ///< feed-forward
  Eigen::Vector3d accel_W_m_s2 = Eigen::Vector3d::Zero();    ///< feed-forward
  double yaw_rad = 0.0;
  double yaw_rate_rad_s = 0.0;  ///< feed-forward
  bool attitude_mode = false;   ///< roll/pitch from the fields below, horizontal loops held
  double roll_rad = 0.0, pitch_rad = 0.0;
};

/// The sensed signals.
struct Sensed {
  Eigen::Matrix3d R_WB = Eigen::Matrix3d::Identity();  ///< attitude estimate
  Eigen::Vector3d omega_B_rad_s = Eigen::Vector3d::Zero();  ///< gyro
  Eigen::Vector3d v_W_m_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d p_W_m = Eigen::Vector3d::Zero();
  double vbat_V = 0.0;  ///< measured battery voltage (0: unknown, the datasheet's full-battery limit)
};

struct ControllerOutput {
  std::array<double, kRotors> command{};   ///< rad/s (speed) or V (voltage)
  std::array<double, kRotors> thrust_N{};  ///< what the mixer asked of each rotor
  double collective_N = 0.0;
  Eigen::Vector3d torque_B_N_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d rate_sp_B_rad_s = Eigen::Vector3d::Zero();
  bool saturated = false;
};

/// Allocation matrix of the given geometry: [T; tau_x; tau_y; tau_z] = A [T_1 .. T_N] for rotor
/// thrusts T_i along -z_B at r_i (FRD): tau = r_i x (-T_i e_z) = (-y_i T_i, x_i T_i, 0), and the
/// drag torque s_i (kQ/kT) T_i about +z_B for a ccw rotor (s_i = +1).
Eigen::Matrix4d allocationMatrix(const ControllerModel& m);
/// Moore-Penrose pseudo-inverse A^T (A A^T)^-1 of a full-row-rank allocation.
Eigen::Matrix4d mixerMatrix(const Eigen::Matrix4d& allocation);
/// Steady-state voltage of the datasheet motor at speed w: R kQ w^2 / Ke + Ke w.
double steadyVoltage_V(const ControllerModel& m, double w_rad_s);
/// Inverse of steadyVoltage_V (positive root).
double speedForVoltage_rad_s(const ControllerModel& m, double V);

class Controller {
 public:
  Controller(const ControllerModel& model, const ControllerGains& gains);
  /// Starts in hover with the given collective thrust [N] (sets the vertical integrator) and,
  /// optionally, the body torque [N m] the rate integrators hold (a trimmed start).
  void reset(const Sensed& s, double collective_N, const Eigen::Vector3d& trim_torque_B_N_m = Eigen::Vector3d::Zero());
  /// One update (dt = 1 / rate_Hz).
  ControllerOutput update(const Sensed& s, const Setpoint& sp);
  /// Thrust demanded by a command (the mixer's inverse map, per rotor).
  double thrustForCommand_N(double command) const;
  const ControllerModel& model() const { return m_; }
  const ControllerGains& gains() const { return g_; }
 private:
  // The stages of update(), in their order.
  Eigen::Vector3d accelerationCommand(const Sensed& s, const Setpoint& sp);
  Eigen::Matrix3d attitudeCommand(const Sensed& s, const Setpoint& sp, Eigen::Vector3d accel_W_m_s2,
                                  double* collective_N) const;
  Eigen::Vector3d rateCommand(const Sensed& s, const Setpoint& sp, const Eigen::Matrix3d& R_desired) const;
  Eigen::Vector3d torqueCommand(const Sensed& s, const Eigen::Vector3d& rate_sp_B_rad_s);
  void mix(double collective_N, const Eigen::Vector3d& torque_B_N_m, double vbat_V, ControllerOutput* out);

  ControllerModel m_;
  ControllerGains g_;
  Eigen::Matrix4d mixer_;
  double dt_;
  Eigen::Vector3d vel_i_ = Eigen::Vector3d::Zero();   ///< velocity integrators [m/s^2]
  Eigen::Vector3d rate_i_ = Eigen::Vector3d::Zero();  ///< rate integrators [rad/s^2]
  Eigen::Vector3d w_filt_ = Eigen::Vector3d::Zero();  ///< D-term filter state
  Eigen::Vector3d w_filt_prev_ = Eigen::Vector3d::Zero();
  bool last_saturated_ = false;
  double thrust_max_ = 0.0, thrust_min_ = 0.0;
};

}  // namespace rb::truth
