#pragma once
// The truth generator's top level: vehicle classes, hidden effects, the nominal datasheet, and
// fly(), which simulates a seeded flight of the truth vehicle (rigid_body, rotor, motor,
// controller, sensors) and returns its log as columns of doubles.
//
// Log columns (SI): t [s]; p, q, r [rad/s] body FRD rates as the gyro reports them after the
// FC filter; ax, ay, az [m/s^2] body specific force (az about -9.81 in hover); qw, qx, qy, qz
// the attitude ESTIMATE (scalar-first Hamilton q_WB); vx, vy, vz [m/s] NED velocity estimate;
// z [m] NED down position of the CoG estimate (ground at z = 0, negative above it);
// w1..w4 [rad/s] rotor speed telemetry; wcmd1..wcmd4 [rad/s] (micro) or u1..u4 [V] (heavy)
// motor commands; vbat [V] battery terminal voltage. NaN: no sample of that stream on the row.
#include <Eigen/Core>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "rotorbench/truth/controller.hpp"
#include "rotorbench/truth/motor.hpp"
#include "rotorbench/truth/rigid_body.hpp"
#include "rotorbench/truth/rotor.hpp"
#include "rotorbench/truth/sensors.hpp"

namespace rb::truth {

/// Micro: a 34.7 g Crazyflie-2.1-like quad (45 mm props, 65 mm motor-to-motor side, 92 mm
/// diagonal, brushed coreless motors behind a speed governor, rotor speed commands). Heavy: a
/// 3 kg quad of the QC730 / DJI-S class (0.73 m motor-to-motor diagonal, 16 x 5.5 in props,
/// 6S, voltage commands).
enum class VehicleClass { Micro, Heavy };

enum class Hidden {
  None,                          ///< nothing beyond the always-present small effects
  InertiaX, InertiaY, InertiaZ,  ///< true principal moment scaled by the factor
  Mass,                          ///< extra mass at the CoG (factor)
  ThrustCoeff, TorqueCoeff,      ///< blade chord and profile drag changed so that static kT or kQ differs by the factor
  ArmLength,                     ///< true arms longer/shorter by the factor
  CogOffset,                     ///< CoG offset in body x/y by the magnitude [m]
  ThrustImbalance,               ///< one rotor's blades give (1 + d) static thrust
  RateDamping,                   ///< extra body damping torque -D w, D = magnitude x the rate loop's effective damping
  BodyDrag,                      ///< fuselage CdA raised to the magnitude [m^2] (x and y; z 1.6 x)
  RotorDrag,                     ///< rotor H-force and flapping raised by the factor
  GroundEffect,                  ///< flights near the ground; magnitude = lowest rotor height in rotor diameters
  MotorLag,                      ///< ESC governor / command filter slower: effective lag factor
  BackEmf,                       ///< true Ke (= Kt) differs from the datasheet by the factor
  BatterySag,                    ///< internal resistance x magnitude and a low start state of charge
  RotorInertia,                  ///< true rotor inertia x factor
  Latency,                       ///< extra sensor delay [s] (gyro and accelerometer, log and controller)
  SensorLowpass,                 ///< gyro low-pass cutoff [Hz] much lower than the datasheet's
  // Outside any candidate library: real dynamics.
  Payload,                       ///< suspended payload, mass = magnitude x vehicle mass, string 0.3-1 m (micro 0.1-0.3 m)
  Gust,                          ///< Dryden turbulence (sigma_u = magnitude [m/s]) + discrete 1-cos gusts in a mean wind
  LooseArm                       ///< one arm's torsional resonance at magnitude [Hz], damping ratio 0.02-0.1
};

struct CaseSpec {
  VehicleClass vehicle = VehicleClass::Micro;
  Hidden hidden = Hidden::None;
  double magnitude = 0.0;  ///< 0: drawn from magnitudeRange with the seed
  double duration_s = 20.0;
  double log_rate_Hz = 500.0;
  unsigned long seed = 1;
};

struct Log {
  std::vector<std::string> columns;                       ///< in order
  std::map<std::string, std::vector<double>> data;        ///< one vector per column, equal lengths; NaN = no sample
  std::vector<std::pair<std::string, std::string>> meta;  ///< vehicle, hidden, magnitude, seed, flight, segments, ...
  double magnitude = 0.0;                                 ///< the hidden magnitude actually used
};

/// Flies the case. flight_index 0 is the training flight, 1 the held-out flight: different
/// segment sequences (and sensor noise) of the same vehicle, hidden effect and magnitude.
/// Throws std::runtime_error naming the case if the state goes non-finite, the tilt exceeds
/// 80 degrees or a rotor hub touches the ground.
Log fly(const CaseSpec& spec, int flight_index);

/// What a careful user would put in the preset of the UNFAULTED vehicle, from the design data
/// and the rig tests of this model.
struct Datasheet {
  std::string name;
  double mass_kg = 0.0;
  Eigen::Vector3d inertia_diag_kg_m2 = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> rotor_position_B_m;  ///< hubs relative to the nominal CoG, FRD
  /// +1 = ccw seen from above: the rotor's angular velocity points along -z_B (up) and its drag
  /// torque on the airframe points along +z_B (nose right); -1 = cw, the opposite.
  std::vector<int> spin;
  double kT_N_per_rad2_s2 = 0.0, kQ_N_m_per_rad2_s2 = 0.0;  ///< static stand fit of the BEMT rotor
  double prop_diameter_m = 0.0;
  double prop_pitch_m = 0.0;  ///< effective (zero-lift line) pitch at 0.75 R
  double rotor_inertia_kg_m2 = 0.0;
  double max_speed_rad_s = 0.0;  ///< steady speed at full duty on a full battery
  /// First-order lag fitted to simulated steps of the motor + ESC with the propeller (speed
  /// governor for the micro class, voltage ESC for the heavy class), up and down.
  double tau_up_s = 0.0, tau_down_s = 0.0;
  /// DC motor (Ke = Kt in SI) and battery. Heavy class: the ESC applies the voltage
  /// u * V_terminal / (cells * cell_full_V) for a command u [V] (after a 4 ms command filter).
  double ke_V_s_per_rad = 0.0, resistance_ohm = 0.0;
  int cells = 0;
  double cell_full_V = 0.0, internal_resistance_ohm = 0.0, capacity_Ah = 0.0;
  double gyro_latency_s = 0.0, gyro_cutoff_Hz = 0.0;  ///< the FC's gyro transport delay and (biquad) low-pass cutoff
  /// Transport delay of the ESC's rotor-speed telemetry: a logged speed is the rotor's that long
  /// before its row's time.
  double telemetry_delay_s = 0.0;
  double controller_rate_Hz = 0.0;
};
Datasheet datasheet(VehicleClass c);

const char* toString(Hidden h);
bool hiddenFromString(const std::string& s, Hidden* h);
const char* toString(VehicleClass c);
/// The range magnitudes are drawn from. For the two-sided factors (inertia, kT, kQ, arm length,
/// back-EMF) the draw avoids the middle of the range (see README): it is the hull given here.
std::pair<double, double> magnitudeRange(VehicleClass c, Hidden h);
/// All Hidden values, in declaration order.
std::vector<Hidden> allHidden();

// ---------------------------------------------------------------------------------------------
// Lower level: the truth vehicle, the flight plan and the simulation, for tests and studies.

/// Every true parameter of one vehicle (one seed, one hidden effect).
struct TruthVehicle {
  VehicleClass cls = VehicleClass::Micro;
  BodyParams body;
  Eigen::Vector3d cog_offset_B_m = Eigen::Vector3d::Zero();  ///< true CoG relative to the geometric centre
  std::array<BladeGeometry, kRotors> blades{};
  std::array<DcMotorParams, kRotors> motors{};
  std::array<double, 3> neighbour_distance_m{};               ///< adjacent, adjacent, diagonal hub distances
  GovernorParams governor;                                     ///< micro
  double esc_vref_V = 25.2, esc_tau_s = 0.004;                 ///< heavy
  BatteryParams battery;
  double avionics_current_A = 0.1;
  Eigen::Vector3d body_cda_m2 = Eigen::Vector3d::Zero();       ///< quadratic drag per body axis
  Eigen::Vector3d rate_damping_N_m_s = Eigen::Vector3d::Zero();
  double payload_cda_m2 = 0.0;
  // Wind (Gust case).
  bool wind = false;
  Eigen::Vector3d mean_wind_W_m_s = Eigen::Vector3d::Zero();
  double turbulence_sigma_u_m_s = 0.0;
  // Sensors and estimator.
  double imu_rate_Hz = 1000.0;
  ImuChannelConfig gyro, accel;
  EstimatorErrorConfig estimator;
  double telemetry_quantum_rad_s = 1.0, telemetry_delay_s = 0.002, telemetry_noise = 0.002;
  double estimate_delay_s = 0.003, accel_offset_s = 2.5e-4;
  double vbat_noise_V = 0.005, vbat_quantum_V = 0.01;
  // Controller (believes the datasheet).
  ControllerModel ctrl_model;
  ControllerGains ctrl_gains;
  // Bookkeeping.
  std::vector<std::pair<std::string, std::string>> notes;  ///< secondary draws, for the log's meta
};

/// Builds the truth vehicle of a case; *magnitude receives the magnitude used.
TruthVehicle makeVehicle(const CaseSpec& spec, double* magnitude);

enum class SegmentKind { Hover, RollDoublet, PitchDoublet, YawDoublet, Translate, Vertical, GroundHover, TouchAndGo };
struct Segment {
  SegmentKind kind = SegmentKind::Hover;
  double t0_s = 0.0, duration_s = 1.0;
  double amplitude = 0.0;  ///< rad (attitude doublets), rad/s (yaw), m/s (translate, vertical, up > 0), rotor diameters (ground)
  double width_s = 0.0;    ///< doublet pulse width
  double heading_rad = 0.0;  ///< translation direction in the world (0 = north)
  std::string text() const;
};
struct FlightPlan {
  std::vector<Segment> segments;
  Eigen::Vector3d start_W_m = Eigen::Vector3d::Zero();  ///< CoG start position
  double duration_s = 20.0;
};
FlightPlan makePlan(const TruthVehicle& v, Hidden hidden, double magnitude, double duration_s, std::uint64_t seed);

struct SimOptions {
  double log_rate_Hz = 500.0;
  double preroll_s = 2.0;
  double step_s = 1.0 / 4000.0;
  bool sensor_errors = true;     ///< bias, scale, misalignment, noise, vibration, quantisation
  bool estimator_errors = true;
  bool log_artifacts = true;     ///< jitter, dropouts, clock offsets
  std::string case_name = "truth flight";
  /// false: a failing flight ends early instead of throwing; the log stops there and its meta
  /// has "failure" (for studying a failure).
  bool throw_on_failure = true;
};
/// Truth alongside the log (per log row), for tests.
struct TruthTrace {
  std::vector<double> t_s;
  std::vector<Eigen::Vector3d> p_W_m, v_W_m_s, omega_B_rad_s, euler_rad;  ///< euler: roll, pitch, yaw (3-2-1)
  std::vector<std::array<double, kRotors>> w_rad_s;
  std::vector<Eigen::Vector3d> rate_sp_B_rad_s;
};
Log simulate(const TruthVehicle& v, const FlightPlan& plan, const SimOptions& o, std::uint64_t noise_seed,
             TruthTrace* truth = nullptr);

/// Everything fly() simulates for a case: the vehicle with this flight's sensor biases and
/// estimator offsets, the plan, the options and the noise seed.
struct PreparedFlight {
  TruthVehicle vehicle;
  FlightPlan plan;
  SimOptions options;
  std::uint64_t noise_seed = 0;
  double magnitude = 0.0;
};
PreparedFlight prepareFlight(const CaseSpec& spec, int flight_index);

}  // namespace rb::truth
