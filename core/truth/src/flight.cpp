// The truth generator's top level: the two vehicle classes, the hidden effects, the datasheet,
// the wind field, the flight plans and the simulation loop. Method and parameter sources in
// ../README.md.
#include "rotorbench/truth/flight.hpp"

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace rb::truth {

using Eigen::Matrix3d;
using Eigen::Vector3d;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// ---------------------------------------------------------------------------------------------
// Design data of the two classes (values and their sources: README.md).

struct Envelope {
  double start_alt_m, min_alt_m, max_alt_m;
  double doublet_min_rad, doublet_max_rad, doublet_width_min_s, doublet_width_max_s;
  double yaw_rate_min, yaw_rate_max, yaw_width_min_s, yaw_width_max_s;
  double translate_min, translate_max, accel_limit;
  double vertical_min, vertical_max, vertical_accel;
  double ground_speed;  ///< vertical speed of the near-ground approaches
};

struct Design {
  const char* name;
  double mass_kg;
  Vector3d inertia_diag;
  Vector3d inertia_products;  ///< xy, xz, yz
  double hub_xy_m;            ///< |x| = |y| of every hub (X frame)
  double rotor_z_m;           ///< hub height in body z (negative: above the CoG)
  BladeGeometry blade;
  double rotor_inertia;
  DcMotorParams motor;
  double governor_tau_s, governor_filter_s;  ///< micro
  double esc_tau_s;                          ///< heavy
  bool speed_commands;
  int cells;
  double capacity_Ah, r_int_ohm, avionics_A;
  Vector3d cda;
  double cog_always_min_m, cog_always_max_m;
  double gyro_cutoff_Hz, accel_cutoff_Hz, latency_s;
  double gyro_noise, accel_noise, gyro_bias_sigma, accel_bias_sigma;
  double gyro_quantum, accel_quantum;
  double gyro_vib_hover, accel_vib_hover;  ///< per rotor at the hover speed
  double telemetry_quantum, telemetry_delay_s;
  double fit_w_min, fit_w_max;  ///< static stand fit range
  double ctrl_rate_Hz;
  ControllerGains gains;
  Envelope env;
  double payload_len_min, payload_len_max, payload_cda, payload_attach_z;
  double wind_min, wind_max;
  double arm_tip_mass_kg;
  Vector3d est_att_sigma, est_vel_sigma, est_pos_sigma;
};

Design microDesign() {
  Design d{};
  d.name = "truth_micro";
  d.mass_kg = 0.0347;
  d.inertia_diag = Vector3d(1.80e-5, 1.81e-5, 3.05e-5);
  d.inertia_products = Vector3d(1.6e-7, -2.2e-7, 1.1e-7);
  d.hub_xy_m = 0.0325;
  d.rotor_z_m = -0.006;
  BladeGeometry& b = d.blade;
  b.blades = 2;
  b.radius_m = 0.0225;
  b.root_cutout = 0.2;
  b.chord_75_m = 0.0070;
  b.chord_slope = -0.3;
  b.theta_75_rad = 16.0 * kDeg;
  b.twist_rad = -25.0 * kDeg;
  b.lift_slope_per_rad = 5.7;
  b.alpha_stall_rad = 0.24;
  b.cd0 = 0.033;
  b.cd2 = 1.2;
  b.reynolds_ref = 0.75 * 2100.0 * 0.0225 * 0.0070 / kAirViscosity_m2_s;
  b.re_exponent = 0.2;
  b.flap_fraction = 0.1;
  b.hub_moment_arm = 0.5;
  d.rotor_inertia = 4.0e-8;
  d.motor.resistance_ohm = 2.0;
  d.motor.inductance_H = 30e-6;
  d.motor.ke_V_s_per_rad = 6.8e-4;
  d.motor.viscous_N_m_s = 2e-10;
  d.motor.coulomb_N_m = 1.5e-5;
  d.motor.coulomb_smoothing_rad_s = 20.0;
  d.governor_tau_s = 0.030;
  d.governor_filter_s = 0.003;
  d.esc_tau_s = 0.004;
  d.speed_commands = true;
  d.cells = 1;
  d.capacity_Ah = 0.25;
  d.r_int_ohm = 0.05;
  d.avionics_A = 0.15;
  d.cda = Vector3d(3e-4, 3e-4, 6e-4);
  // Always present, below what a diagnosis should name: a CoG offset is a library effect, so the
  // one every vehicle has must give under about 3 % of the flight's torque. On 35 g with an
  // inertia of 1.8e-5 kg m^2, 5 um is already 1e-6 N m, a constant 0.1 rad/s^2.
  d.cog_always_min_m = 1.0e-6;
  d.cog_always_max_m = 5.0e-6;
  d.gyro_cutoff_Hz = 100.0;
  d.accel_cutoff_Hz = 30.0;
  d.latency_s = 0.001;
  d.gyro_noise = 0.014 * kDeg;        // BMI088-class, 0.014 deg/s/sqrt(Hz)
  d.accel_noise = 175e-6 * kGravity_m_s2;  // 175 ug/sqrt(Hz)
  d.gyro_bias_sigma = 0.3 * kDeg;
  d.accel_bias_sigma = 0.05;
  d.gyro_quantum = 2000.0 * kDeg / 32768.0;
  d.accel_quantum = 16.0 * kGravity_m_s2 / 32768.0;
  d.gyro_vib_hover = 0.02;
  d.accel_vib_hover = 0.5;
  d.telemetry_quantum = 10.0 * 2.0 * kPi / 60.0;  // 10 rpm
  d.telemetry_delay_s = 0.002;
  d.fit_w_min = 1000.0;
  d.fit_w_max = 2900.0;
  d.ctrl_rate_Hz = 500.0;
  ControllerGains& g = d.gains;
  g.rate_kp = Vector3d(14, 14, 7);
  g.rate_ki = Vector3d(28, 28, 7);
  g.rate_kd = Vector3d(0.02, 0.02, 0.0);
  g.rate_i_limit = Vector3d(150, 150, 40);
  g.dterm_cutoff_Hz = 40.0;
  g.att_kp = Vector3d(6, 6, 3.5);
  g.rate_limit = Vector3d(5, 5, 3.5);
  g.pos_kp_xy = 0.8;
  g.vel_kp_xy = 1.8;
  g.vel_ki_xy = 0.35;
  g.pos_kp_z = 1.2;
  g.vel_kp_z = 3.0;
  g.vel_ki_z = 1.5;
  g.max_speed_xy = 2.5;
  g.max_speed_z = 2.5;
  g.max_tilt_rad = 0.6;
  g.rate_Hz = d.ctrl_rate_Hz;
  d.env = {1.5, 0.6, 3.0, 10 * kDeg, 25 * kDeg, 0.20, 0.35, 1.0, 3.0, 0.3, 0.6, 0.5, 2.0, 1.5, 1.0, 2.0, 3.0, 0.15};
  d.payload_len_min = 0.1;
  d.payload_len_max = 0.3;
  d.payload_cda = 1.5e-4;
  d.payload_attach_z = 0.008;
  d.wind_min = 0.5;
  d.wind_max = 2.0;
  d.arm_tip_mass_kg = 0.003;
  d.est_att_sigma = Vector3d(0.15 * kDeg, 0.15 * kDeg, 0.5 * kDeg);
  d.est_vel_sigma = Vector3d(0.02, 0.02, 0.015);
  d.est_pos_sigma = Vector3d(0.02, 0.02, 0.005);
  return d;
}

Design heavyDesign() {
  Design d{};
  d.name = "truth_heavy";
  d.mass_kg = 3.0;
  d.inertia_diag = Vector3d(0.068, 0.072, 0.125);
  d.inertia_products = Vector3d(6e-4, -9e-4, 4e-4);
  d.hub_xy_m = 0.365 / std::sqrt(2.0);
  d.rotor_z_m = -0.04;
  BladeGeometry& b = d.blade;
  b.blades = 2;
  b.radius_m = 0.2032;  // 16 in
  b.root_cutout = 0.15;
  b.chord_75_m = 0.036;
  b.chord_slope = -0.5;
  b.theta_75_rad = 13.5 * kDeg;
  b.twist_rad = -20.0 * kDeg;
  b.lift_slope_per_rad = 5.7;
  b.alpha_stall_rad = 0.24;
  b.cd0 = 0.014;
  b.cd2 = 0.8;
  b.reynolds_ref = 0.75 * 300.0 * 0.2032 * 0.036 / kAirViscosity_m2_s;
  b.re_exponent = 0.15;
  b.flap_fraction = 0.1;
  b.hub_moment_arm = 0.5;
  d.rotor_inertia = 2.6e-4;
  d.motor.resistance_ohm = 0.15;
  d.motor.inductance_H = 100e-6;
  d.motor.ke_V_s_per_rad = 0.0434;  // 220 rpm/V
  d.motor.viscous_N_m_s = 1e-5;
  d.motor.coulomb_N_m = 0.006;
  d.motor.coulomb_smoothing_rad_s = 5.0;
  d.governor_tau_s = 0.03;
  d.governor_filter_s = 0.003;
  d.esc_tau_s = 0.004;
  d.speed_commands = false;
  d.cells = 6;
  d.capacity_Ah = 10.0;
  d.r_int_ohm = 0.018;
  d.avionics_A = 1.0;
  d.cda = Vector3d(0.012, 0.012, 0.025);
  // As for the micro class: well below the smallest CogOffset case.
  d.cog_always_min_m = 1e-4;
  d.cog_always_max_m = 3e-4;
  d.gyro_cutoff_Hz = 80.0;
  d.accel_cutoff_Hz = 20.0;
  d.latency_s = 0.001;
  d.gyro_noise = 0.004 * kDeg;
  d.accel_noise = 100e-6 * kGravity_m_s2;
  d.gyro_bias_sigma = 0.1 * kDeg;
  d.accel_bias_sigma = 0.03;
  d.gyro_quantum = 2000.0 * kDeg / 32768.0;
  d.accel_quantum = 16.0 * kGravity_m_s2 / 32768.0;
  d.gyro_vib_hover = 0.008;
  d.accel_vib_hover = 0.25;
  d.telemetry_quantum = 100.0 / 14.0 * 2.0 * kPi / 60.0;  // 100 eRPM, 14 pole pairs
  d.telemetry_delay_s = 0.005;
  d.fit_w_min = 200.0;
  d.fit_w_max = 540.0;
  d.ctrl_rate_Hz = 400.0;
  ControllerGains& g = d.gains;
  g.rate_kp = Vector3d(10, 10, 2.5);
  g.rate_ki = Vector3d(20, 20, 2.5);
  g.rate_kd = Vector3d(0.02, 0.02, 0.0);
  g.rate_i_limit = Vector3d(30, 30, 10);
  g.dterm_cutoff_Hz = 30.0;
  g.att_kp = Vector3d(5, 5, 2);
  g.rate_limit = Vector3d(3.5, 3.5, 1.2);
  g.pos_kp_xy = 0.7;
  g.vel_kp_xy = 1.5;
  g.vel_ki_xy = 0.3;
  g.pos_kp_z = 1.0;
  g.vel_kp_z = 2.5;
  g.vel_ki_z = 1.0;
  g.max_speed_xy = 6.0;
  g.max_speed_z = 3.5;
  g.max_tilt_rad = 0.6;
  g.rate_Hz = d.ctrl_rate_Hz;
  d.env = {10.0, 4.0, 25.0, 10 * kDeg, 25 * kDeg, 0.30, 0.50, 0.4, 0.9, 0.8, 1.2, 1.0, 5.0, 2.5, 1.0, 3.0, 2.0, 0.4};
  d.payload_len_min = 0.3;
  d.payload_len_max = 1.0;
  d.payload_cda = 0.015;
  d.payload_attach_z = 0.05;
  d.wind_min = 2.0;
  d.wind_max = 5.0;
  d.arm_tip_mass_kg = 0.25;
  d.est_att_sigma = Vector3d(0.15 * kDeg, 0.15 * kDeg, 0.5 * kDeg);
  d.est_vel_sigma = Vector3d(0.03, 0.03, 0.02);
  d.est_pos_sigma = Vector3d(0.05, 0.05, 0.01);
  return d;
}

const Design& design(VehicleClass c) {
  static const Design micro = microDesign();
  static const Design heavy = heavyDesign();
  return c == VehicleClass::Micro ? micro : heavy;
}

// Geometric hub positions (relative to the geometric centre, FRD), rotor order and spins:
// 1 front right ccw, 2 back right cw, 3 back left ccw, 4 front left cw.
std::array<Vector3d, kRotors> hubPositions(const Design& d) {
  const double a = d.hub_xy_m, z = d.rotor_z_m;
  return {{Vector3d(a, a, z), Vector3d(-a, a, z), Vector3d(-a, -a, z), Vector3d(a, -a, z)}};
}
constexpr std::array<int, kRotors> kSpin{{1, -1, 1, -1}};

double staticThrustSpeed(const BemtRotor& r, double thrust) {
  double lo = 1.0, hi = 1.0;
  while (staticPoint(r, hi).thrust_N < thrust) hi *= 2.0;
  for (int i = 0; i < 60; ++i) {
    const double mid = 0.5 * (lo + hi);
    (staticPoint(r, mid).thrust_N < thrust ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

double hoverSpeed(const Design& d) {
  return staticThrustSpeed(BemtRotor(d.blade), d.mass_kg * kGravity_m_s2 / kRotors);
}

// Voltage that holds speed w against the propeller's static torque and the friction.
double holdingVoltage(const DcMotorParams& m, const BemtRotor& r, double w) {
  const double Q = staticPoint(r, w).torque_N_m + frictionTorque_N_m(m, w);
  return m.ke_V_s_per_rad * w + m.resistance_ohm * Q / m.ke_V_s_per_rad;
}

// Battery terminal voltage with all motors holding speed w (fixed point on the sag).
double terminalAtSpeed(const Design& d, const BemtRotor& r, double ocv, double r_int, double w) {
  const double V = holdingVoltage(d.motor, r, w);
  const double i = (staticPoint(r, w).torque_N_m + frictionTorque_N_m(d.motor, w)) / d.motor.ke_V_s_per_rad;
  double vt = ocv;
  for (int k = 0; k < 30; ++k) {
    const double duty = std::min(V / vt, 1.0);
    vt = ocv - r_int * (kRotors * duty * i + d.avionics_A);
  }
  return vt;
}

// ---------------------------------------------------------------------------------------------
// Names and ranges.

struct HiddenName {
  Hidden h;
  const char* name;
};
const HiddenName kHiddenNames[] = {
    {Hidden::None, "none"},
    {Hidden::InertiaX, "inertia_x"},
    {Hidden::InertiaY, "inertia_y"},
    {Hidden::InertiaZ, "inertia_z"},
    {Hidden::Mass, "mass"},
    {Hidden::ThrustCoeff, "thrust_coeff"},
    {Hidden::TorqueCoeff, "torque_coeff"},
    {Hidden::ArmLength, "arm_length"},
    {Hidden::CogOffset, "cog_offset"},
    {Hidden::ThrustImbalance, "thrust_imbalance"},
    {Hidden::RateDamping, "rate_damping"},
    {Hidden::BodyDrag, "body_drag"},
    {Hidden::RotorDrag, "rotor_drag"},
    {Hidden::GroundEffect, "ground_effect"},
    {Hidden::MotorLag, "motor_lag"},
    {Hidden::BackEmf, "back_emf"},
    {Hidden::BatterySag, "battery_sag"},
    {Hidden::RotorInertia, "rotor_inertia"},
    {Hidden::Latency, "latency"},
    {Hidden::SensorLowpass, "sensor_lowpass"},
    {Hidden::Payload, "payload"},
    {Hidden::Gust, "gust"},
    {Hidden::LooseArm, "loose_arm"},
};

// Two-sided factors avoid the middle: drawn from [lo, a] or [b, hi].
bool twoSided(VehicleClass c, Hidden h, double* a, double* b) {
  switch (h) {
    case Hidden::InertiaX:
    case Hidden::InertiaY:
    case Hidden::InertiaZ: *a = 0.87; *b = 1.15; return true;
    case Hidden::ThrustCoeff: *a = 0.90; *b = 1.10; return true;
    case Hidden::TorqueCoeff: *a = c == VehicleClass::Micro ? 0.88 : 0.92; *b = 1.12; return true;
    case Hidden::ArmLength: *a = 0.93; *b = 1.07; return true;
    case Hidden::BackEmf: *a = 0.94; *b = 1.06; return true;
    default: return false;
  }
}

double drawMagnitude(VehicleClass c, Hidden h, Rng& rng) {
  const auto [lo, hi] = magnitudeRange(c, h);
  if (h == Hidden::None) return 0.0;
  double a, b;
  if (twoSided(c, h, &a, &b)) {
    const double wl = a - lo, wh = hi - b;
    const double u = rng.uniform() * (wl + wh);
    return u < wl ? lo + u : b + (u - wl);
  }
  return rng.uniform(lo, hi);
}

std::string fmt(double x, int prec = 4) {
  std::ostringstream s;
  s.precision(prec);
  s << x;
  return s.str();
}

std::string vecText(const Vector3d& v, int prec = 4) {
  return fmt(v.x(), prec) + " " + fmt(v.y(), prec) + " " + fmt(v.z(), prec);
}

// One-dimensional chord scale that gives the static kT the factor f (kQ follows the blade).
BladeGeometry scaleChordForThrust(const BladeGeometry& g0, double f, double w_min, double w_max) {
  const double kT0 = fitStatic(BemtRotor(g0), w_min, w_max, 8).kT_N_per_rad2_s2;
  double s = f;
  for (int it = 0; it < 20; ++it) {
    BladeGeometry g = g0;
    g.chord_75_m *= s;
    const double r = fitStatic(BemtRotor(g), w_min, w_max, 8).kT_N_per_rad2_s2 / (f * kT0);
    if (std::fabs(r - 1.0) < 1e-7) break;
    s /= std::pow(r, 1.2);  // kT grows a little slower than the chord
  }
  BladeGeometry g = g0;
  g.chord_75_m *= s;
  return g;
}

}  // namespace

// ---------------------------------------------------------------------------------------------

const char* toString(Hidden h) {
  for (const HiddenName& n : kHiddenNames)
    if (n.h == h) return n.name;
  return "?";
}

bool hiddenFromString(const std::string& s, Hidden* h) {
  for (const HiddenName& n : kHiddenNames)
    if (s == n.name) {
      *h = n.h;
      return true;
    }
  return false;
}

const char* toString(VehicleClass c) { return c == VehicleClass::Micro ? "micro" : "heavy"; }

std::vector<Hidden> allHidden() {
  std::vector<Hidden> v;
  for (const HiddenName& n : kHiddenNames) v.push_back(n.h);
  return v;
}

std::pair<double, double> magnitudeRange(VehicleClass c, Hidden h) {
  const bool micro = c == VehicleClass::Micro;
  switch (h) {
    case Hidden::None: return {0.0, 0.0};
    case Hidden::InertiaX:
    case Hidden::InertiaY:
    case Hidden::InertiaZ: return {0.70, 1.40};
    case Hidden::Mass: return {1.10, 1.30};
    // The blade keeps the other coefficient by a profile-drag change between x0.4 and x2.2
    // (see scaleToCoefficients); the heavy rotor's small profile share limits its range.
    case Hidden::ThrustCoeff: return micro ? std::pair{0.80, 1.20} : std::pair{0.80, 1.14};
    case Hidden::TorqueCoeff: return micro ? std::pair{0.75, 1.35} : std::pair{0.85, 1.35};
    case Hidden::ArmLength: return {0.85, 1.20};
    case Hidden::CogOffset: return micro ? std::pair{0.0015, 0.0035} : std::pair{0.011, 0.029};
    case Hidden::ThrustImbalance: return {0.05, 0.12};
    case Hidden::RateDamping: return {0.10, 0.30};
    case Hidden::BodyDrag: return micro ? std::pair{2.0e-3, 4.0e-3} : std::pair{0.05, 0.10};
    case Hidden::RotorDrag: return {3.0, 8.0};
    case Hidden::GroundEffect: return {0.35, 0.70};
    case Hidden::MotorLag: return {1.5, 3.0};
    case Hidden::BackEmf: return {0.85, 1.15};
    case Hidden::BatterySag: return {3.0, 6.0};
    case Hidden::RotorInertia: return {1.5, 3.0};
    case Hidden::Latency: return {0.004, 0.015};
    case Hidden::SensorLowpass: return {15.0, 40.0};
    case Hidden::Payload: return {0.10, 0.25};
    case Hidden::Gust: return micro ? std::pair{0.4, 1.0} : std::pair{0.8, 2.0};
    case Hidden::LooseArm: return {12.0, 30.0};
  }
  return {0.0, 0.0};
}

namespace {

Datasheet computeDatasheet(VehicleClass c) {
  const Design& d = design(c);
  Datasheet s;
  s.name = d.name;
  s.mass_kg = d.mass_kg;
  s.inertia_diag_kg_m2 = d.inertia_diag;
  for (const Vector3d& r : hubPositions(d)) s.rotor_position_B_m.push_back(r);
  s.spin.assign(kSpin.begin(), kSpin.end());
  const BemtRotor rotor(d.blade);
  const StaticFit fit = fitStatic(rotor, d.fit_w_min, d.fit_w_max);
  s.kT_N_per_rad2_s2 = fit.kT_N_per_rad2_s2;
  s.kQ_N_m_per_rad2_s2 = fit.kQ_N_m_per_rad2_s2;
  s.prop_diameter_m = 2.0 * d.blade.radius_m;
  s.prop_pitch_m = rotor.effectivePitch_m();
  s.rotor_inertia_kg_m2 = d.rotor_inertia;
  s.ke_V_s_per_rad = d.motor.ke_V_s_per_rad;
  s.resistance_ohm = d.motor.resistance_ohm;
  s.cells = d.cells;
  s.cell_full_V = 4.2;
  s.internal_resistance_ohm = d.r_int_ohm;
  s.capacity_Ah = d.capacity_Ah;
  s.gyro_latency_s = d.latency_s;
  s.gyro_cutoff_Hz = d.gyro_cutoff_Hz;
  s.telemetry_delay_s = d.telemetry_delay_s;
  s.controller_rate_Hz = d.ctrl_rate_Hz;
  // Maximum speed: full duty on a full battery, with the sag of all four motors.
  const double ocv = d.cells * 4.2;
  const auto load = [&](double w) { return staticPoint(rotor, w).torque_N_m; };
  double vt = ocv, wmax = 0.0;
  for (int it = 0; it < 40; ++it) {
    wmax = steadySpeed_rad_s(d.motor, vt, load);
    const double i = quasiSteadyCurrent_A(d.motor, vt, wmax);
    vt = ocv - d.r_int_ohm * (kRotors * i + d.avionics_A);
  }
  s.max_speed_rad_s = wmax;
  // Step responses of motor + ESC on the stand, 0.85 -> 1.15 -> 0.85 of the hover speed.
  const double wh = hoverSpeed(d);
  const MotorStand stand(d.motor, d.rotor_inertia, load);
  const double w_lo = 0.85 * wh, w_hi = 1.15 * wh;
  const double t_step = 0.05, T = 0.6;
  std::vector<double> tt, yy;
  const auto fitStep = [&](const StandResult& r, double y0, double y1) {
    tt.clear();
    yy.clear();
    for (std::size_t i = 0; i < r.t_s.size(); ++i) {
      tt.push_back(r.t_s[i]);
      yy.push_back(r.w_rad_s[i]);
    }
    return fitFirstOrderTau_s(tt, yy, t_step, y0, y1);
  };
  const double v_supply = terminalAtSpeed(d, rotor, ocv, d.r_int_ohm, wh);
  if (d.speed_commands) {
    const GovernorParams g = designGovernor(d.motor, d.rotor_inertia, 2.0 * s.kQ_N_m_per_rad2_s2 * wh, v_supply,
                                            d.governor_tau_s, d.governor_filter_s);
    const StandResult up = stand.runGovernor(g, [&](double t) { return t < t_step ? w_lo : w_hi; }, v_supply, w_lo, T);
    const StandResult dn = stand.runGovernor(g, [&](double t) { return t < t_step ? w_hi : w_lo; }, v_supply, w_hi, T);
    s.tau_up_s = fitStep(up, w_lo, up.w_rad_s.back());
    s.tau_down_s = fitStep(dn, w_hi, dn.w_rad_s.back());
  } else {
    const double vref = d.cells * 4.2;
    const double u_lo = holdingVoltage(d.motor, rotor, w_lo) * vref / v_supply;
    const double u_hi = holdingVoltage(d.motor, rotor, w_hi) * vref / v_supply;
    const StandResult up = stand.runVoltageEsc(vref, d.esc_tau_s, [&](double t) { return t < t_step ? u_lo : u_hi; },
                                               v_supply, w_lo, T);
    const StandResult dn = stand.runVoltageEsc(vref, d.esc_tau_s, [&](double t) { return t < t_step ? u_hi : u_lo; },
                                               v_supply, w_hi, T);
    s.tau_up_s = fitStep(up, up.w_rad_s.front(), up.w_rad_s.back());
    s.tau_down_s = fitStep(dn, dn.w_rad_s.front(), dn.w_rad_s.back());
  }
  return s;
}

}  // namespace

Datasheet datasheet(VehicleClass c) {
  // Computed once per class (thread-safe initialisation of the local static).
  static const std::array<Datasheet, 2> cache{{computeDatasheet(VehicleClass::Micro), computeDatasheet(VehicleClass::Heavy)}};
  return cache[c == VehicleClass::Micro ? 0 : 1];
}

// ---------------------------------------------------------------------------------------------

TruthVehicle makeVehicle(const CaseSpec& spec, double* magnitude_out) {
  const Design& d = design(spec.vehicle);
  const Datasheet ds = datasheet(spec.vehicle);
  const bool micro = spec.vehicle == VehicleClass::Micro;
  // Independent streams: the hidden draw, the vehicle's small imperfections, the secondary draws.
  Rng rng_m(spec.seed * 0x9E3779B97F4A7C15ULL + static_cast<std::uint64_t>(spec.hidden) * 7919 + (micro ? 11 : 13));
  Rng rng_v(spec.seed * 0xD1B54A32D192ED03ULL + (micro ? 101 : 103));
  Rng rng_s(spec.seed * 0x94D049BB133111EBULL + static_cast<std::uint64_t>(spec.hidden) * 104729 + 7);
  const Hidden h = spec.hidden;
  double mag = spec.magnitude;
  if (h == Hidden::None) mag = 0.0;
  else if (mag == 0.0) mag = drawMagnitude(spec.vehicle, h, rng_m);
  if (magnitude_out) *magnitude_out = mag;

  TruthVehicle v;
  v.cls = spec.vehicle;
  const std::array<Vector3d, kRotors> hubs_geo0 = hubPositions(d);
  std::array<Vector3d, kRotors> hubs = hubs_geo0;

  // Always present: small products of inertia, a small CoG offset, motor spread.
  Matrix3d J = d.inertia_diag.asDiagonal();
  const Vector3d pr = d.inertia_products.cwiseProduct(Vector3d(rng_v.uniform(0.5, 1.5), rng_v.uniform(0.5, 1.5),
                                                               rng_v.uniform(0.5, 1.5)));
  J(0, 1) = J(1, 0) = pr.x();
  J(0, 2) = J(2, 0) = pr.y();
  J(1, 2) = J(2, 1) = pr.z();
  const double cog_r = rng_v.uniform(d.cog_always_min_m, d.cog_always_max_m);
  const double cog_a = rng_v.uniform(0.0, 2.0 * kPi);
  v.cog_offset_B_m = Vector3d(cog_r * std::cos(cog_a), cog_r * std::sin(cog_a), rng_v.uniform(-0.5, 0.5) * cog_r);
  const auto spread = [&]() { return (rng_v.uniform() < 0.5 ? -1.0 : 1.0) * rng_v.uniform(0.01, 0.02); };
  for (int i = 0; i < kRotors; ++i) {
    v.motors[i] = d.motor;
    v.motors[i].resistance_ohm *= 1.0 + spread();
    v.motors[i].ke_V_s_per_rad *= 1.0 + spread();
    v.body.rotors[i].inertia_kg_m2 = d.rotor_inertia * (1.0 + spread());
    v.body.rotors[i].spin = kSpin[i];
    v.blades[i] = d.blade;
  }
  v.body.mass_kg = d.mass_kg;
  v.body_cda_m2 = d.cda;
  v.payload_cda_m2 = d.payload_cda;
  v.battery.cells = d.cells;
  v.battery.capacity_Ah = d.capacity_Ah;
  v.battery.internal_resistance_ohm = d.r_int_ohm;
  v.battery.soc0 = rng_s.uniform(0.97, 1.0);
  v.avionics_current_A = d.avionics_A;
  v.esc_vref_V = d.cells * 4.2;
  v.esc_tau_s = d.esc_tau_s;

  // Sensors (the per-flight biases are drawn in fly()).
  v.gyro.cutoff_Hz = d.gyro_cutoff_Hz;
  v.accel.cutoff_Hz = d.accel_cutoff_Hz;
  v.gyro.latency_s = v.accel.latency_s = d.latency_s;
  v.gyro.noise_density = d.gyro_noise;
  v.accel.noise_density = d.accel_noise;
  v.gyro.quantum = d.gyro_quantum;
  v.accel.quantum = d.accel_quantum;
  const auto scaleErr = [&]() {
    return Vector3d((rng_v.uniform() < 0.5 ? -1 : 1) * rng_v.uniform(0.005, 0.02),
                    (rng_v.uniform() < 0.5 ? -1 : 1) * rng_v.uniform(0.005, 0.02),
                    (rng_v.uniform() < 0.5 ? -1 : 1) * rng_v.uniform(0.005, 0.02));
  };
  const auto misalign = [&]() { return Vector3d(rng_v.normal(1e-3), rng_v.normal(1e-3), rng_v.normal(1e-3)); };
  const Vector3d gs = scaleErr(), gm = misalign(), as = scaleErr(), am = misalign();
  v.gyro.scale_misalign = scaleMisalignment(gs, gm);
  v.accel.scale_misalign = scaleMisalignment(as, am);
  const double wh = hoverSpeed(d);
  for (int i = 0; i < kRotors; ++i) {
    const double imb = rng_v.uniform(0.5, 1.5);
    v.gyro.vib_per_w2[i] = d.gyro_vib_hover * imb / (wh * wh);
    v.accel.vib_per_w2[i] = d.accel_vib_hover * imb / (wh * wh);
    v.gyro.vib_phase_rad[i] = rng_v.uniform(0.0, 2.0 * kPi);
    v.accel.vib_phase_rad[i] = rng_v.uniform(0.0, 2.0 * kPi);
  }
  v.estimator.attitude_sigma_rad = d.est_att_sigma;
  v.estimator.velocity_sigma_m_s = d.est_vel_sigma;
  v.estimator.position_sigma_m = d.est_pos_sigma;
  v.estimator.attitude_tau_s = 3.0;
  v.estimator.velocity_tau_s = 1.5;
  v.estimator.position_tau_s = 5.0;
  v.telemetry_quantum_rad_s = d.telemetry_quantum;
  v.telemetry_delay_s = d.telemetry_delay_s;

  // Controller: the datasheet.
  ControllerModel& cm = v.ctrl_model;
  cm.mass_kg = ds.mass_kg;
  cm.inertia_diag_kg_m2 = ds.inertia_diag_kg_m2;
  for (int i = 0; i < kRotors; ++i) {
    cm.rotor_position_B_m[i] = ds.rotor_position_B_m[i];
    cm.spin[i] = ds.spin[i];
  }
  cm.kT = ds.kT_N_per_rad2_s2;
  cm.kQ = ds.kQ_N_m_per_rad2_s2;
  cm.max_speed_rad_s = ds.max_speed_rad_s;
  cm.speed_commands = d.speed_commands;
  cm.ke_V_s_per_rad = ds.ke_V_s_per_rad;
  cm.resistance_ohm = ds.resistance_ohm;
  cm.max_voltage_V = ds.cells * ds.cell_full_V;
  v.ctrl_gains = d.gains;

  double governor_tau = d.governor_tau_s, governor_filter = d.governor_filter_s;

  // The hidden effect.
  switch (h) {
    case Hidden::None: break;
    case Hidden::InertiaX: J(0, 0) *= mag; break;
    case Hidden::InertiaY: J(1, 1) *= mag; break;
    case Hidden::InertiaZ: J(2, 2) *= mag; break;
    case Hidden::Mass: v.body.mass_kg *= mag; break;
    case Hidden::ThrustCoeff:
    case Hidden::TorqueCoeff: {
      const double kT = ds.kT_N_per_rad2_s2 * (h == Hidden::ThrustCoeff ? mag : 1.0);
      const double kQ = ds.kQ_N_m_per_rad2_s2 * (h == Hidden::TorqueCoeff ? mag : 1.0);
      const BladeGeometry g = scaleToCoefficients(d.blade, kT, kQ, d.fit_w_min, d.fit_w_max);
      for (auto& b : v.blades) b = g;
      v.notes.push_back({"blade_chord_scale", fmt(g.chord_75_m / d.blade.chord_75_m)});
      v.notes.push_back({"blade_drag_scale", fmt(g.cd0 / d.blade.cd0)});
      break;
    }
    case Hidden::ArmLength:
      for (Vector3d& r : hubs) {
        r.x() *= mag;
        r.y() *= mag;
      }
      break;
    case Hidden::CogOffset: {
      const double a = rng_s.uniform(0.0, 2.0 * kPi);
      v.cog_offset_B_m += Vector3d(mag * std::cos(a), mag * std::sin(a), 0.0);
      break;
    }
    case Hidden::ThrustImbalance: {
      const int j = rng_s.integer(0, kRotors - 1);
      v.blades[j] = scaleChordForThrust(d.blade, 1.0 + mag, d.fit_w_min, d.fit_w_max);
      v.notes.push_back({"imbalance_rotor", std::to_string(j + 1)});
      break;
    }
    case Hidden::RateDamping:
      v.rate_damping_N_m_s = mag * d.gains.rate_kp.cwiseProduct(d.inertia_diag);
      break;
    case Hidden::BodyDrag: v.body_cda_m2 = Vector3d(mag, mag, 1.6 * mag); break;
    case Hidden::RotorDrag:
      for (auto& b : v.blades) {
        b.hforce_scale = mag;
        b.flap_scale = mag;
      }
      break;
    case Hidden::GroundEffect: break;  // the plan flies near the ground
    case Hidden::MotorLag:
      if (micro) {
        governor_tau *= mag;
        governor_filter *= mag;
      } else {
        // The motor's own mechanical lag at hover stays; the command filter grows so that the
        // whole lag is mag times the nominal one.
        const double tau_nom = 0.5 * (ds.tau_up_s + ds.tau_down_s);
        v.esc_tau_s = d.esc_tau_s + (mag - 1.0) * tau_nom;
      }
      break;
    case Hidden::BackEmf:
      for (auto& m : v.motors) m.ke_V_s_per_rad *= mag;
      break;
    case Hidden::BatterySag:
      v.battery.internal_resistance_ohm *= mag;
      v.battery.soc0 = micro ? rng_s.uniform(0.55, 0.7) : rng_s.uniform(0.2, 0.35);
      break;
    case Hidden::RotorInertia:
      for (auto& r : v.body.rotors) r.inertia_kg_m2 *= mag;
      break;
    case Hidden::Latency:
      v.gyro.latency_s += mag;
      v.accel.latency_s += mag;
      break;
    case Hidden::SensorLowpass: v.gyro.cutoff_Hz = mag; break;
    case Hidden::Payload: {
      v.body.payload.enabled = true;
      v.body.payload.mass_kg = mag * d.mass_kg;
      v.body.payload.length_m = rng_s.uniform(d.payload_len_min, d.payload_len_max);
      v.notes.push_back({"payload_mass_kg", fmt(v.body.payload.mass_kg)});
      v.notes.push_back({"payload_length_m", fmt(v.body.payload.length_m)});
      break;
    }
    case Hidden::Gust: {
      v.wind = true;
      const double speed = rng_s.uniform(d.wind_min, d.wind_max);
      const double dir = rng_s.uniform(0.0, 2.0 * kPi);
      v.mean_wind_W_m_s = Vector3d(speed * std::cos(dir), speed * std::sin(dir), 0.0);
      v.turbulence_sigma_u_m_s = mag;
      v.notes.push_back({"mean_wind_W_m_s", vecText(v.mean_wind_W_m_s)});
      break;
    }
    case Hidden::LooseArm: {
      const int j = rng_s.integer(0, kRotors - 1);
      const double zeta = rng_s.uniform(0.02, 0.1);
      LooseArmParams& a = v.body.arm;
      a.enabled = true;
      a.rotor = j;
      const Vector3d hub_geo(hubs[j].x(), hubs[j].y(), 0.0);
      const Vector3d root = 0.25 * hub_geo;
      a.axis_B = Vector3d::UnitZ().cross(hub_geo.normalized());
      const double L = (hub_geo - root).norm();
      a.tip_inertia_kg_m2 = d.arm_tip_mass_kg * L * L;
      const double wn = 2.0 * kPi * mag;
      a.stiffness_N_m_per_rad = a.tip_inertia_kg_m2 * wn * wn;
      a.damping_N_m_s_per_rad = 2.0 * zeta * std::sqrt(a.stiffness_N_m_per_rad * a.tip_inertia_kg_m2);
      a.hinge_B_m = root - v.cog_offset_B_m;  // corrected below with the final CoG
      v.notes.push_back({"loose_arm_rotor", std::to_string(j + 1)});
      v.notes.push_back({"loose_arm_damping_ratio", fmt(zeta)});
      break;
    }
  }
  v.body.inertia_B_kg_m2 = J;
  // Positions relative to the true CoG.
  for (int i = 0; i < kRotors; ++i) v.body.rotors[i].position_B_m = hubs[i] - v.cog_offset_B_m;
  if (v.body.arm.enabled) {
    const Vector3d hub_geo(hubs[v.body.arm.rotor].x(), hubs[v.body.arm.rotor].y(), 0.0);
    v.body.arm.hinge_B_m = 0.25 * hub_geo + Vector3d(0.0, 0.0, hubs[v.body.arm.rotor].z()) - v.cog_offset_B_m;
  }
  if (v.body.payload.enabled) v.body.payload.attach_B_m = Vector3d(0.0, 0.0, d.payload_attach_z) - v.cog_offset_B_m;
  v.neighbour_distance_m = {(hubs[0] - hubs[1]).norm(), (hubs[0] - hubs[3]).norm(), (hubs[0] - hubs[2]).norm()};

  // ESC governors are designed once for the nominal motor and hover (firmware constants).
  const BemtRotor nominal(d.blade);
  const double v_supply = terminalAtSpeed(d, nominal, d.cells * 4.2, d.r_int_ohm, wh);
  v.governor = designGovernor(d.motor, d.rotor_inertia, 2.0 * ds.kQ_N_m_per_rad2_s2 * wh, v_supply, governor_tau,
                              governor_filter);
  v.notes.push_back({"cog_offset_B_m", vecText(v.cog_offset_B_m)});
  v.notes.push_back({"start_soc", fmt(v.battery.soc0)});
  return v;
}

// ---------------------------------------------------------------------------------------------
// Wind: mean wind, Dryden turbulence frozen in the mean flow, discrete 1-cosine gusts.

namespace {

class WindField {
 public:
  void build(const Vector3d& mean, double sigma_u, double altitude_m, double t0, double t1, Rng& rng,
             std::vector<std::pair<std::string, std::string>>* notes);
  Vector3d at(const Vector3d& p_W, double t) const;
  bool enabled() const { return enabled_; }
 private:
  bool enabled_ = false;
  Vector3d mean_ = Vector3d::Zero(), along_ = Vector3d::UnitX(), cross_ = Vector3d::UnitY();
  double V_ = 1.0, xi0_ = 0.0, dxi_ = 1.0;
  std::vector<Vector3d> turb_;  ///< (u, v, w) on the xi grid
  struct Gust {
    double xi0, length;
    Vector3d amplitude_W;
  };
  std::vector<Gust> gusts_;
};

void WindField::build(const Vector3d& mean, double sigma_u, double alt, double t0, double t1, Rng& rng,
                      std::vector<std::pair<std::string, std::string>>* notes) {
  enabled_ = true;
  mean_ = mean;
  V_ = std::max(mean.norm(), 0.5);
  along_ = mean.norm() > 1e-6 ? Vector3d(mean / mean.norm()) : Vector3d::UnitX();
  cross_ = Vector3d::UnitZ().cross(along_);
  // MIL-F-8785C low-altitude Dryden scales (h in ft, 10 ft <= h <= 1000 ft):
  //   L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2, sigma_u / sigma_w = 1/(0.177 + 0.000823 h)^0.4.
  const double hft = std::clamp(alt / 0.3048, 10.0, 1000.0);
  const double den = 0.177 + 0.000823 * hft;
  const double Lw = hft * 0.3048, Lu = hft / std::pow(den, 1.2) * 0.3048;
  const double sigma_w = sigma_u * std::pow(den, 0.4);
  // Grid: 5 ms of advection per point, 200 m of margin either side for the vehicle's travel.
  const double dt = 0.005;
  dxi_ = V_ * dt;
  xi0_ = V_ * t0 - 200.0;
  const double xi1 = V_ * t1 + 200.0;
  const long n = static_cast<long>((xi1 - xi0_) / dxi_) + 2;
  turb_.assign(n, Vector3d::Zero());
  // u: H_u(s) = sigma_u sqrt(2 T_u) / (1 + T_u s) (T = L / V): an exact first-order Gauss-Markov
  // recursion. v, w: H(s) = sigma sqrt(T) (1 + sqrt3 T s) / (1 + T s)^2 driven by unit white
  // noise (variance sigma^2), as the canonical state-space form with a semi-implicit step.
  const double Tu = Lu / V_, Tw = Lw / V_;
  const double au = std::exp(-dt / Tu);
  double u = rng.normal(sigma_u);
  Vector3d xv = Vector3d::Zero(), xw = Vector3d::Zero();  // (x1, x2) states in .x(), .y()
  const auto dryden2 = [&](Vector3d* x, double T, double sigma) {
    const double n_k = rng.normal() / std::sqrt(dt);
    const double x2 = (x->y() + dt * (-x->x() + n_k) / (T * T)) / (1.0 + 2.0 * dt / T);
    x->x() += dt * x2;
    x->y() = x2;
    return sigma * std::sqrt(T) * (x->x() + std::sqrt(3.0) * T * x->y());
  };
  // Spin up the filters before the grid starts.
  for (int k = 0; k < static_cast<int>(10.0 * std::max(Tu, Tw) / dt); ++k) {
    u = au * u + sigma_u * std::sqrt(1.0 - au * au) * rng.normal();
    dryden2(&xv, Tu, sigma_u);
    dryden2(&xw, Tw, sigma_w);
  }
  for (long k = 0; k < n; ++k) {
    u = au * u + sigma_u * std::sqrt(1.0 - au * au) * rng.normal();
    turb_[k] = Vector3d(u, dryden2(&xv, Tu, sigma_u), dryden2(&xw, Tw, sigma_w));
  }
  // Discrete gusts, MIL-F-8785C 1-cosine shape v = (V_m / 2)(1 - cos(2 pi x / L)) over one length.
  const int ng = rng.integer(2, 3);
  for (int k = 0; k < ng; ++k) {
    Gust g;
    g.xi0 = V_ * (t0 + (t1 - t0) * rng.uniform(0.1, 0.85));
    g.length = V_ * rng.uniform(1.0, 3.0);  // one to three seconds of passage
    const double amp = sigma_u * rng.uniform(1.5, 2.5);
    const double dir = rng.uniform(0.0, 2.0 * kPi);
    g.amplitude_W = amp * Vector3d(std::cos(dir), std::sin(dir), rng.uniform(-0.3, 0.3));
    gusts_.push_back(g);
    if (notes) notes->push_back({"gust_" + std::to_string(k + 1), "t " + fmt(g.xi0 / V_, 4) + " s, " +
                                                                      fmt(g.length / V_, 3) + " s, " +
                                                                      vecText(g.amplitude_W, 3) + " m/s"});
  }
  if (notes) {
    notes->push_back({"dryden_L_u_m", fmt(Lu)});
    notes->push_back({"dryden_L_w_m", fmt(Lw)});
    notes->push_back({"dryden_sigma_w_m_s", fmt(sigma_w)});
  }
}

Vector3d WindField::at(const Vector3d& p, double t) const {
  if (!enabled_) return Vector3d::Zero();
  // Taylor's frozen turbulence: the field moves with the mean wind.
  const double xi = V_ * t - p.dot(along_);
  const double f = (xi - xi0_) / dxi_;
  const long i = std::clamp(static_cast<long>(std::floor(f)), 0L, static_cast<long>(turb_.size()) - 2);
  const double a = std::clamp(f - i, 0.0, 1.0);
  const Vector3d tb = (1.0 - a) * turb_[i] + a * turb_[i + 1];
  Vector3d w = mean_ + tb.x() * along_ + tb.y() * cross_ + Vector3d(0.0, 0.0, tb.z());
  for (const Gust& g : gusts_) {
    const double x = g.xi0 + g.length - xi;  // the gust front reaches the upwind side first
    if (x > 0.0 && x < g.length) w += 0.5 * (1.0 - std::cos(2.0 * kPi * x / g.length)) * g.amplitude_W;
  }
  return w;
}

// ---------------------------------------------------------------------------------------------
// The loads on the vehicle: rotors (BEMT), motors, drag, damping.

struct MotorInputs {
  std::array<double, kRotors> V{};       ///< applied voltage over the step
  std::array<double, kRotors> excess{};  ///< current transient at the step start
};

class VehicleLoads : public LoadModel {
 public:
  VehicleLoads(const TruthVehicle& v, const WindField& wind, double h)
      : v_(v), wind_(wind), rotors_{{BemtRotor(v.blades[0]), BemtRotor(v.blades[1]), BemtRotor(v.blades[2]),
                                     BemtRotor(v.blades[3])}} {
    for (int i = 0; i < kRotors; ++i) ct_[i].setStep(v.motors[i], h);
  }
  MotorInputs in;
  void loads(const BodyState& s, double t, int stage, BodyLoads* out) override;
  const BemtRotor& rotor(int i) const { return rotors_[i]; }
  const CurrentTransient& transient(int i) const { return ct_[i]; }

 private:
  const TruthVehicle& v_;
  const WindField& wind_;
  std::array<BemtRotor, kRotors> rotors_;
  std::array<CurrentTransient, kRotors> ct_;
  struct Held {
    double thrust = 0.0, torque = 0.0;  ///< per w^2
    Vector3d inplane = Vector3d::Zero(), hub = Vector3d::Zero();
  };
  std::array<Held, kRotors> held_{};
  std::array<RotorWarmStart, kRotors> warm_{};
};

void VehicleLoads::loads(const BodyState& s, double t, int stage, BodyLoads* out) {
  const Matrix3d& R = s.R_WB;
  const Vector3d& w = s.omega_B_rad_s;
  const Matrix3d Rt = R.transpose();
  Vector3d F = Vector3d::Zero(), M = Vector3d::Zero();
  out->arm_hinge_moment_N_m = 0.0;
  for (int i = 0; i < kRotors; ++i) {
    const Vector3d& r = v_.body.rotors[i].position_B_m;
    const Vector3d axis = thrustAxis_B(v_.body, s, i);
    const double wi = std::max(s.w_rad_s[i], 0.0);
    if (stage == 0) {
      // The BEMT solution at the step start. Over the step (0.25 ms) the rotor's nondimensional
      // state (inflow and advance ratios, hence C_T, C_Q, C_H) is held: the inflow itself
      // settles over R / v_i (2-40 ms here) and the hub velocity barely moves in a step, while
      // the loads follow the stage's rotor speed as w^2 at those coefficients.
      const Vector3d hub_W = s.p_W_m + R * r;
      RotorInput ri;
      ri.omega_rad_s = wi;
      ri.axis = axis;
      // The hub's velocity through the air includes the body rotation w x r: roll and pitch
      // rates change each rotor's inflow, which is the rotors' physical rate damping.
      ri.v_hub_m_s = Rt * (s.v_W_m_s - wind_.at(hub_W, t)) + w.cross(r);
      ri.height_m = std::max(-hub_W.z(), 1e-3);
      ri.neighbours = 3;
      ri.neighbour_distance_m = v_.neighbour_distance_m;
      const RotorLoads L = rotors_[i].evaluate(ri, nullptr, &warm_[i]);
      const double inv = wi > 1e-3 ? 1.0 / (wi * wi) : 0.0;
      held_[i].thrust = L.thrust_N * inv;
      held_[i].torque = L.torque_N_m * inv;
      held_[i].inplane = L.inplane_force_N * inv;
      held_[i].hub = L.hub_moment_N_m * inv;
    }
    const double w2 = wi * wi;
    const Vector3d Fi = (held_[i].thrust * w2) * axis + w2 * held_[i].inplane;
    const Vector3d hub_moment = w2 * held_[i].hub;
    F += Fi;
    M += r.cross(Fi) + hub_moment;
    out->aero_torque_N_m[i] = held_[i].torque * w2;
    const DcMotorParams& m = v_.motors[i];
    const double cur = quasiSteadyCurrent_A(m, in.V[i], s.w_rad_s[i]) + in.excess[i] * ct_[i].decay(stage);
    out->motor_torque_N_m[i] = m.ke_V_s_per_rad * cur;
    out->friction_torque_N_m[i] = frictionTorque_N_m(m, s.w_rad_s[i]);
    if (v_.body.arm.enabled && v_.body.arm.rotor == i) {
      const Vector3d& e = v_.body.arm.axis_B;
      out->arm_hinge_moment_N_m = e.dot((r - v_.body.arm.hinge_B_m).cross(Fi) + hub_moment);
    }
  }
  // Fuselage drag, quadratic in the airspeed, at the geometric centre.
  const Vector3d va = Rt * (s.v_W_m_s - wind_.at(s.p_W_m, t));
  const double speed = va.norm();
  const Vector3d Fd = -0.5 * kAirDensity_kg_m3 * speed * v_.body_cda_m2.cwiseProduct(va);
  F += Fd;
  M += (-v_.cog_offset_B_m).cross(Fd);
  M -= v_.rate_damping_N_m_s.cwiseProduct(w);
  out->force_B_N = F;
  out->torque_B_N_m = M;
  if (v_.body.payload.enabled) {
    const Vector3d ra = v_.body.payload.attach_B_m;
    const Vector3d v_att = s.v_W_m_s + R * w.cross(ra);
    const Vector3d v_pay = v_att + v_.body.payload.length_m * s.payload_rate_W_rad_s.cross(s.payload_dir_W);
    const Vector3d p_pay = s.p_W_m + R * ra + v_.body.payload.length_m * s.payload_dir_W;
    const Vector3d vr = v_pay - wind_.at(p_pay, t);
    out->payload_force_W_N = -0.5 * kAirDensity_kg_m3 * v_.payload_cda_m2 * vr.norm() * vr;
  }
}

// ---------------------------------------------------------------------------------------------
// Flight plans and their setpoints.

const Envelope& envelope(const TruthVehicle& v) { return design(v.cls).env; }
double rotorDiameter(const TruthVehicle& v) { return 2.0 * v.blades[0].radius_m; }
double rotorZ(const TruthVehicle& v) { return design(v.cls).rotor_z_m; }

// Trapezoidal move of length d (>= 0) at speed V with acceleration a: position, speed and
// acceleration at t.
void trapezoid(double d, double V, double a, double t, double* x, double* xd, double* xdd = nullptr) {
  double dummy;
  if (!xdd) xdd = &dummy;
  *xdd = 0.0;
  if (d <= 0.0) {
    *x = 0.0;
    *xd = 0.0;
    return;
  }
  double ta = V / a;
  double Vp = V;
  if (a * ta * ta > d) {  // triangular
    ta = std::sqrt(d / a);
    Vp = a * ta;
  }
  const double dc = d - a * ta * ta;
  const double tc = dc / Vp;
  if (t <= 0.0) {
    *x = 0.0;
    *xd = 0.0;
  } else if (t < ta) {
    *x = 0.5 * a * t * t;
    *xd = a * t;
    *xdd = a;
  } else if (t < ta + tc) {
    *x = 0.5 * a * ta * ta + Vp * (t - ta);
    *xd = Vp;
  } else if (t < 2 * ta + tc) {
    const double tr = 2 * ta + tc - t;
    *x = d - 0.5 * a * tr * tr;
    *xd = a * tr;
    *xdd = -a;
  } else {
    *x = d;
    *xd = 0.0;
  }
}
double trapezoidTime(double d, double V, double a) {
  if (d <= 0.0) return 0.0;
  const double ta = V / a;
  if (a * ta * ta > d) return 2.0 * std::sqrt(d / a);
  return 2.0 * ta + (d - a * ta * ta) / V;
}

struct SegmentState {
  Vector3d p0 = Vector3d::Zero();
  double yaw0 = 0.0;
};

// Setpoint of one segment at time tr after its start (p0, yaw0: the setpoint it starts from).
// `amplitude` of vertical moves: m/s up; of ground segments: the target rotor height in
// diameters; translation and vertical distances are stored in width_s.
Setpoint segmentSetpoint(const TruthVehicle& v, const Segment& s, const SegmentState& st, double tr) {
  const Envelope& e = envelope(v);
  Setpoint sp;
  sp.position_W_m = st.p0;
  sp.yaw_rad = st.yaw0;
  switch (s.kind) {
    case SegmentKind::Hover: break;
    case SegmentKind::RollDoublet:
    case SegmentKind::PitchDoublet:
      if (tr < 2.0 * s.width_s) {
        sp.attitude_mode = true;
        const double a = tr < s.width_s ? s.amplitude : -s.amplitude;
        (s.kind == SegmentKind::RollDoublet ? sp.roll_rad : sp.pitch_rad) = a;
      }
      break;
    case SegmentKind::YawDoublet: {
      const double w = s.width_s, A = s.amplitude;
      if (tr < w) {
        sp.yaw_rate_rad_s = A;
        sp.yaw_rad = st.yaw0 + A * tr;
      } else if (tr < 2 * w) {
        sp.yaw_rate_rad_s = -A;
        sp.yaw_rad = st.yaw0 + A * w - A * (tr - w);
      }
      break;
    }
    case SegmentKind::Translate: {
      const double d = s.width_s;  // distance
      double x, xd, xdd;
      trapezoid(d, s.amplitude, e.accel_limit, tr, &x, &xd, &xdd);
      const Vector3d dir(std::cos(s.heading_rad), std::sin(s.heading_rad), 0.0);
      sp.position_W_m = st.p0 + x * dir;
      sp.velocity_W_m_s = xd * dir;
      sp.accel_W_m_s2 = xdd * dir;
      break;
    }
    case SegmentKind::Vertical: {
      const double d = s.width_s;
      double x, xd, xdd;
      trapezoid(d, std::fabs(s.amplitude), e.vertical_accel, tr, &x, &xd, &xdd);
      const double sgn = s.amplitude > 0.0 ? -1.0 : 1.0;  // up is -z
      sp.position_W_m.z() = st.p0.z() + sgn * x;
      sp.velocity_W_m_s.z() = sgn * xd;
      sp.accel_W_m_s2.z() = sgn * xdd;
      break;
    }
    case SegmentKind::GroundHover:
    case SegmentKind::TouchAndGo: {
      const double D = rotorDiameter(v);
      const double z_target = -(s.amplitude * D) - rotorZ(v);  // CoG z for that hub height
      const double d = z_target - st.p0.z();                   // > 0: descend
      double x, xd;
      trapezoid(std::fabs(d), e.ground_speed, 0.5 * e.vertical_accel, tr, &x, &xd);
      const double t_move = trapezoidTime(std::fabs(d), e.ground_speed, 0.5 * e.vertical_accel);
      const double sgn = d > 0.0 ? 1.0 : -1.0;
      if (s.kind == SegmentKind::GroundHover || tr <= t_move) {
        sp.position_W_m.z() = st.p0.z() + sgn * x;
        sp.velocity_W_m_s.z() = sgn * xd;
      } else {
        // Touch and go: straight back up to where the segment began.
        double x2, xd2;
        trapezoid(std::fabs(d), e.ground_speed, 0.5 * e.vertical_accel, tr - t_move, &x2, &xd2);
        sp.position_W_m.z() = z_target - sgn * x2;
        sp.velocity_W_m_s.z() = -sgn * xd2;
      }
      break;
    }
  }
  return sp;
}

// Where the setpoint ends (the next segment's start).
SegmentState segmentEnd(const TruthVehicle& v, const Segment& s, const SegmentState& st) {
  SegmentState e = st;
  const Setpoint sp = segmentSetpoint(v, s, st, 1e9);
  e.p0 = sp.position_W_m;
  e.yaw0 = sp.yaw_rad;
  return e;
}

struct MixWeights {
  double hover, att, yaw, translate, vertical, ground_hover, touch;
};

// Segment kinds every flight of a case contains (the excitation its hidden effect needs).
std::vector<SegmentKind> primarySegments(Hidden h) {
  using K = SegmentKind;
  switch (h) {
    case Hidden::None: return {K::RollDoublet, K::PitchDoublet, K::YawDoublet, K::Vertical};
    case Hidden::InertiaZ:
    case Hidden::RotorInertia:
    case Hidden::TorqueCoeff: return {K::YawDoublet, K::YawDoublet, K::Vertical};
    case Hidden::Mass:
    case Hidden::ThrustCoeff:
    case Hidden::BatterySag: return {K::Vertical, K::Vertical, K::Hover};
    case Hidden::BodyDrag:
    case Hidden::RotorDrag:
    case Hidden::Gust: return {K::Translate, K::Translate};
    case Hidden::Payload: return {K::Translate, K::RollDoublet, K::PitchDoublet};
    case Hidden::GroundEffect: return {K::GroundHover, K::TouchAndGo};
    default: return {K::RollDoublet, K::PitchDoublet, K::YawDoublet};
  }
}

MixWeights mixFor(Hidden h) {
  switch (h) {
    case Hidden::None: return {0.2, 0.35, 0.15, 0.1, 0.2, 0, 0};
    case Hidden::InertiaZ:
    case Hidden::RotorInertia: return {0.15, 0.3, 0.4, 0, 0.15, 0, 0};
    case Hidden::TorqueCoeff: return {0.1, 0.2, 0.4, 0, 0.3, 0, 0};
    case Hidden::Mass:
    case Hidden::ThrustCoeff:
    case Hidden::BatterySag: return {0.3, 0.2, 0.1, 0, 0.4, 0, 0};
    case Hidden::BodyDrag:
    case Hidden::RotorDrag: return {0.15, 0.2, 0.05, 0.5, 0.1, 0, 0};
    case Hidden::Gust: return {0.35, 0.15, 0.05, 0.4, 0.05, 0, 0};
    case Hidden::Payload: return {0.2, 0.3, 0.05, 0.3, 0.15, 0, 0};
    case Hidden::GroundEffect: return {0, 0.1, 0.05, 0, 0, 0.5, 0.35};
    default: return {0.15, 0.5, 0.2, 0, 0.15, 0, 0};  // inertia, latency, filters, motors, geometry
  }
}

}  // namespace

std::string Segment::text() const {
  std::ostringstream s;
  s.precision(3);
  s << std::fixed << t0_s << "-" << (t0_s + duration_s) << " ";
  s.unsetf(std::ios::fixed);
  s.precision(4);
  switch (kind) {
    case SegmentKind::Hover: s << "hover"; break;
    case SegmentKind::RollDoublet: s << "roll_doublet " << amplitude / kDeg << " deg " << width_s << " s"; break;
    case SegmentKind::PitchDoublet: s << "pitch_doublet " << amplitude / kDeg << " deg " << width_s << " s"; break;
    case SegmentKind::YawDoublet: s << "yaw_rate_doublet " << amplitude << " rad/s " << width_s << " s"; break;
    case SegmentKind::Translate: s << "translate " << amplitude << " m/s " << width_s << " m heading " << heading_rad / kDeg << " deg"; break;
    case SegmentKind::Vertical: s << (amplitude > 0 ? "climb " : "descent ") << std::fabs(amplitude) << " m/s " << width_s << " m"; break;
    case SegmentKind::GroundHover: s << "ground_hover rotor height " << amplitude << " D"; break;
    case SegmentKind::TouchAndGo: s << "touch_and_go rotor height " << amplitude << " D"; break;
  }
  return s.str();
}

FlightPlan makePlan(const TruthVehicle& v, Hidden hidden, double magnitude, double duration_s, std::uint64_t seed) {
  Rng rng(seed);
  const Envelope& e = envelope(v);
  const double D = rotorDiameter(v);
  FlightPlan plan;
  plan.duration_s = duration_s;
  const bool ground = hidden == Hidden::GroundEffect;
  const double start_alt = ground ? 3.5 * D + rotorZ(v) : e.start_alt_m;  // CoG height
  plan.start_W_m = Vector3d(0.0, 0.0, -start_alt);
  const MixWeights w = mixFor(hidden);
  const double wsum = w.hover + w.att + w.yaw + w.translate + w.vertical + w.ground_hover + w.touch;
  SegmentState st;
  st.p0 = plan.start_W_m;
  double t = 0.0;
  {
    Segment s;
    s.kind = SegmentKind::Hover;
    s.duration_s = rng.uniform(1.0, 2.0);
    plan.segments.push_back(s);
    t = s.duration_s;
  }
  const double h_min = ground ? std::max(magnitude, 0.3) : 3.0;  // rotor heights in diameters
  // The segments that excite the hidden effect come first (in random order), then random ones.
  std::vector<SegmentKind> forced = primarySegments(hidden);
  for (std::size_t i = forced.size(); i > 1; --i) std::swap(forced[i - 1], forced[rng.integer(0, static_cast<int>(i) - 1)]);
  std::size_t next_forced = 0;
  while (t < duration_s) {
    Segment s;
    s.t0_s = t;
    const double u = rng.uniform() * wsum;
    double acc = 0.0;
    SegmentKind k = SegmentKind::Hover;
    const std::pair<double, SegmentKind> table[] = {
        {w.hover, SegmentKind::Hover},         {w.att, SegmentKind::RollDoublet},
        {w.yaw, SegmentKind::YawDoublet},      {w.translate, SegmentKind::Translate},
        {w.vertical, SegmentKind::Vertical},   {w.ground_hover, SegmentKind::GroundHover},
        {w.touch, SegmentKind::TouchAndGo}};
    for (const auto& [wt, kind] : table) {
      acc += wt;
      if (u < acc) {
        k = kind;
        break;
      }
    }
    bool was_forced = false;
    if (next_forced < forced.size()) {
      k = forced[next_forced++];
      was_forced = true;
    }
    s.kind = k;
    const double alt = -st.p0.z();
    switch (k) {
      case SegmentKind::Hover:
        s.duration_s = (hidden == Hidden::Mass || hidden == Hidden::ThrustCoeff || hidden == Hidden::BatterySag)
                           ? rng.uniform(2.0, 4.0)
                           : rng.uniform(1.0, 2.5);
        break;
      case SegmentKind::PitchDoublet:
      case SegmentKind::RollDoublet:
        if (!was_forced && rng.uniform() < 0.5) s.kind = SegmentKind::PitchDoublet;
        s.amplitude = (rng.uniform() < 0.5 ? -1.0 : 1.0) * rng.uniform(e.doublet_min_rad, e.doublet_max_rad);
        s.width_s = rng.uniform(e.doublet_width_min_s, e.doublet_width_max_s);
        s.duration_s = 2.0 * s.width_s + rng.uniform(1.5, 2.5);
        break;
      case SegmentKind::YawDoublet:
        s.amplitude = (rng.uniform() < 0.5 ? -1.0 : 1.0) * rng.uniform(e.yaw_rate_min, e.yaw_rate_max);
        s.width_s = rng.uniform(e.yaw_width_min_s, e.yaw_width_max_s);
        s.duration_s = 2.0 * s.width_s + rng.uniform(1.0, 2.0);
        break;
      case SegmentKind::Translate: {
        const double vmax = hidden == Hidden::None ? e.translate_min + 0.2 * (e.translate_max - e.translate_min)
                                                   : e.translate_max;
        s.amplitude = rng.uniform(e.translate_min, vmax);
        const double cruise = rng.uniform(1.5, 3.0);
        s.width_s = s.amplitude * (cruise + s.amplitude / e.accel_limit);  // distance
        s.heading_rad = rng.uniform(0.0, 2.0 * kPi);
        s.duration_s = trapezoidTime(s.width_s, s.amplitude, e.accel_limit) + rng.uniform(1.0, 1.5);
        break;
      }
      case SegmentKind::Vertical: {
        const double speed = rng.uniform(e.vertical_min, e.vertical_max);
        const double want = speed * rng.uniform(1.0, 2.0) + speed * speed / e.vertical_accel;
        const double room_up = e.max_alt_m - alt, room_down = alt - e.min_alt_m;
        bool up = rng.uniform() < 0.5;
        if (room_up < want && room_down >= want) up = false;
        if (room_down < want && room_up >= want) up = true;
        const double room = up ? room_up : room_down;
        const double dist = std::clamp(want, 0.0, std::max(room, 0.0));
        s.amplitude = up ? speed : -speed;
        s.width_s = dist;
        s.duration_s = trapezoidTime(dist, speed, e.vertical_accel) + rng.uniform(1.0, 1.5);
        break;
      }
      case SegmentKind::GroundHover:
      case SegmentKind::TouchAndGo: {
        // Touch and go: down to the lowest height and straight back; ground hover: anywhere
        // between the lowest height and 3 diameters.
        s.amplitude = k == SegmentKind::TouchAndGo ? h_min : rng.uniform(h_min, 3.0);
        const double d = std::fabs((-(s.amplitude * D) - rotorZ(v)) - st.p0.z());
        const double tm = trapezoidTime(d, e.ground_speed, 0.5 * e.vertical_accel);
        s.duration_s = (k == SegmentKind::TouchAndGo ? 2.0 * tm : tm) + rng.uniform(1.0, 2.0);
        break;
      }
    }
    plan.segments.push_back(s);
    st = segmentEnd(v, s, st);
    t += s.duration_s;
  }
  return plan;
}

// ---------------------------------------------------------------------------------------------
// The simulation.

namespace {

struct ImuRecord {
  double t;
  Vector3d gyro, accel;
  std::array<double, kRotors> w;
  Eigen::Vector4d q;  ///< attitude estimate w, x, y, z
  Vector3d v_est;
  double z_est, vbat;
  // Truth (for TruthTrace).
  Vector3d p, v, omega, euler, rate_sp;
};

// Initial hover trim: rotor thrusts that carry the weight with no moment about the true CoG
// (the true geometry, static rotors), the speeds that give them, the currents, duties and
// commands that hold those speeds, and what the controller then believes it commands (its
// integrators start there). The flexible arm starts at its static deflection.
struct Trim {
  BodyState s;
  std::array<double, kRotors> current{}, duty{}, command{};
  double battery_current = 0.0;
  Eigen::Vector4d believed = Eigen::Vector4d::Zero();  ///< collective and torques
};

Trim trimHover(const TruthVehicle& v, const VehicleLoads& loads, const Battery& battery, const Vector3d& start) {
  const BodyParams& body = v.body;
  const double W = (body.mass_kg + (body.payload.enabled ? body.payload.mass_kg : 0.0)) * kGravity_m_s2;
  Trim tr;
  BodyState& s = tr.s;
  s.p_W_m = start;
  s.payload_dir_W = Vector3d::UnitZ();
  Eigen::Matrix4d A;
  for (int i = 0; i < kRotors; ++i) {
    const Vector3d& r = body.rotors[i].position_B_m;
    const StaticPoint sp = staticPoint(loads.rotor(i), 1.0);  // per w^2
    A(0, i) = 1.0;
    A(1, i) = -r.y();
    A(2, i) = r.x();
    A(3, i) = body.rotors[i].spin * sp.torque_N_m / sp.thrust_N;
  }
  const Eigen::Vector4d T = A.fullPivLu().solve(Eigen::Vector4d(W, 0.0, 0.0, 0.0));
  for (int i = 0; i < kRotors; ++i) {
    s.w_rad_s[i] = staticThrustSpeed(loads.rotor(i), std::max(T[i], 0.05 * W));
    const double V = holdingVoltage(v.motors[i], loads.rotor(i), s.w_rad_s[i]);
    tr.current[i] = quasiSteadyCurrent_A(v.motors[i], V, s.w_rad_s[i]);
  }
  double i_batt = v.avionics_current_A;
  for (int it = 0; it < 20; ++it) {
    const double vt = battery.terminal_V(i_batt);
    i_batt = v.avionics_current_A;
    for (int i = 0; i < kRotors; ++i) {
      tr.duty[i] = std::min(1.0, holdingVoltage(v.motors[i], loads.rotor(i), s.w_rad_s[i]) / vt);
      i_batt += tr.duty[i] * tr.current[i];
    }
  }
  tr.battery_current = i_batt;
  const Controller ctrl(v.ctrl_model, v.ctrl_gains);
  const Eigen::Matrix4d A_ds = allocationMatrix(v.ctrl_model);
  for (int i = 0; i < kRotors; ++i) {
    tr.command[i] = v.ctrl_model.speed_commands ? s.w_rad_s[i] : tr.duty[i] * v.esc_vref_V;
    tr.believed += A_ds.col(i) * ctrl.thrustForCommand_N(tr.command[i]);
  }
  if (body.arm.enabled) {
    const int j = body.arm.rotor;
    const Vector3d F(0.0, 0.0, -staticPoint(loads.rotor(j), s.w_rad_s[j]).thrust_N);
    const double M = body.arm.axis_B.dot((body.rotors[j].position_B_m - body.arm.hinge_B_m).cross(F));
    s.arm_defl_rad = M / body.arm.stiffness_N_m_per_rad;
  }
  return tr;
}

struct CmdRecord {
  double t;
  std::array<double, kRotors> c;
};

Vector3d euler321Of(const Matrix3d& R) {
  const double pitch = std::asin(std::clamp(-R(2, 0), -1.0, 1.0));
  const double roll = std::atan2(R(2, 1), R(2, 2));
  const double yaw = std::atan2(R(1, 0), R(0, 0));
  return Vector3d(roll, pitch, yaw);
}

// The log: rows at the log rate, each stream sampled from the 1 kHz history with its clock
// offset, NaN where a stream has no sample.
Log assembleLog(const TruthVehicle& v, const SimOptions& o, double logged_s, const std::vector<ImuRecord>& hist,
                const std::vector<CmdRecord>& cmds, Rng& rng_log, TruthTrace* truth) {
  LogLayoutConfig lc;
  lc.rate_Hz = o.log_rate_Hz;
  if (!o.log_artifacts) {
    lc.jitter_s = 0.0;
    lc.dropout_runs = 0;
    lc.telemetry_dropout_runs = 0;
  }
  const LogLayout L = makeLogLayout(lc, logged_s, rng_log);
  const std::size_t rows = L.row_index.size();
  const bool micro = v.cls == VehicleClass::Micro;
  Log log;
  log.columns = {"t", "p", "q", "r", "ax", "ay", "az", "qw", "qx", "qy", "qz", "vx", "vy", "vz", "z"};
  for (int i = 1; i <= kRotors; ++i) log.columns.push_back("w" + std::to_string(i));
  for (int i = 1; i <= kRotors; ++i) log.columns.push_back((micro ? "wcmd" : "u") + std::to_string(i));
  log.columns.push_back("vbat");
  std::vector<std::vector<double>*> col;
  for (const std::string& c : log.columns) {
    std::vector<double>& vec = log.data[c];
    vec.assign(rows, kNaN);
    col.push_back(&vec);
  }
  const double t_hist0 = hist.empty() ? 0.0 : hist.front().t;
  const auto at = [&](double ts) -> const ImuRecord& {
    // The latest 1 kHz sample at or before ts.
    long k = static_cast<long>(std::floor((ts - t_hist0) * v.imu_rate_Hz + 1e-6));
    k = std::clamp(k, 0L, static_cast<long>(hist.size()) - 1);
    return hist[k];
  };
  // A stream whose clock is offset from the rows' by a fraction of the 1 kHz period reads
  // between two samples: linear interpolation of the filtered, smooth outputs.
  const auto between = [&](double ts, double* frac) -> std::size_t {
    const double f = (ts - t_hist0) * v.imu_rate_Hz;
    const long k = std::clamp(static_cast<long>(std::floor(f + 1e-9)), 0L, static_cast<long>(hist.size()) - 2);
    *frac = std::clamp(f - k, 0.0, 1.0);
    return static_cast<std::size_t>(k);
  };
  const double acc_off = o.log_artifacts ? v.accel_offset_s : 0.0;
  const double tel_delay = o.log_artifacts ? v.telemetry_delay_s : 0.0;
  const double est_delay = o.log_artifacts ? v.estimate_delay_s : 0.0;
  const double tel_noise = o.sensor_errors ? v.telemetry_noise : 0.0;
  const double tel_q = o.sensor_errors ? v.telemetry_quantum_rad_s : 0.0;
  std::size_t ci = 0;
  if (truth) *truth = TruthTrace{};
  for (std::size_t r = 0; r < rows; ++r) {
    const double tn = L.row_index[r] / o.log_rate_Hz;
    int c = 0;
    (*col[c++])[r] = L.t_logged_s[r];
    const ImuRecord& g = at(tn);
    for (int k = 0; k < 3; ++k) (*col[c++])[r] = g.gyro[k];
    if (L.has_accel[r]) {
      double f;
      const std::size_t k0 = between(tn + acc_off, &f);
      const Vector3d a = (1.0 - f) * hist[k0].accel + f * hist[k0 + 1].accel;
      for (int k = 0; k < 3; ++k) (*col[c + k])[r] = a[k];
    }
    c += 3;
    if (L.has_estimate[r]) {
      double f;
      const std::size_t k0 = between(tn - est_delay, &f);
      const ImuRecord &e0 = hist[k0], &e1 = hist[k0 + 1];
      const Eigen::Vector4d q = ((1.0 - f) * e0.q + f * e1.q).normalized();
      for (int k = 0; k < 4; ++k) (*col[c + k])[r] = q[k];
      for (int k = 0; k < 3; ++k) (*col[c + 4 + k])[r] = (1.0 - f) * e0.v_est[k] + f * e1.v_est[k];
      (*col[c + 7])[r] = (1.0 - f) * e0.z_est + f * e1.z_est;
    }
    c += 8;
    if (L.has_telemetry[r]) {
      const ImuRecord& e = at(tn - tel_delay);
      for (int k = 0; k < kRotors; ++k)
        (*col[c + k])[r] = quantise(e.w[k] * (1.0 + rng_log.normal(tel_noise)), tel_q);
    }
    c += kRotors;
    while (ci + 1 < cmds.size() && cmds[ci + 1].t <= tn + 1e-9) ++ci;
    for (int k = 0; k < kRotors; ++k) (*col[c + k])[r] = cmds.empty() ? kNaN : cmds[ci].c[k];
    c += kRotors;
    if (L.has_vbat[r]) {
      const ImuRecord& e = at(tn - 0.01);
      const double vn = o.sensor_errors ? rng_log.normal(v.vbat_noise_V) : 0.0;
      (*col[c])[r] = quantise(e.vbat + vn, o.sensor_errors ? v.vbat_quantum_V : 0.0);
    }
    if (truth) {
      truth->t_s.push_back(tn);
      truth->p_W_m.push_back(g.p);
      truth->v_W_m_s.push_back(g.v);
      truth->omega_B_rad_s.push_back(g.omega);
      truth->euler_rad.push_back(g.euler);
      truth->w_rad_s.push_back(g.w);
      truth->rate_sp_B_rad_s.push_back(g.rate_sp);
    }
  }
  return log;
}

}  // namespace

Log simulate(const TruthVehicle& v, const FlightPlan& plan, const SimOptions& o, std::uint64_t noise_seed,
             TruthTrace* truth) {
  const double h = o.step_s;
  Rng rng_sensor(noise_seed * 0x2545F4914F6CDD1DULL + 1);
  Rng rng_est(noise_seed * 0x2545F4914F6CDD1DULL + 2);
  Rng rng_log(noise_seed * 0x2545F4914F6CDD1DULL + 3);
  Rng rng_wind(noise_seed * 0x2545F4914F6CDD1DULL + 4);
  std::vector<std::pair<std::string, std::string>> notes;

  WindField wind;
  if (v.wind) wind.build(v.mean_wind_W_m_s, v.turbulence_sigma_u_m_s, -plan.start_W_m.z(), -o.preroll_s,
                         plan.duration_s, rng_wind, &notes);
  VehicleLoads loads(v, wind, h);

  // Sensors.
  ImuChannelConfig gc = v.gyro, ac = v.accel;
  if (!o.sensor_errors) {
    for (ImuChannelConfig* c : {&gc, &ac}) {
      c->scale_misalign.setIdentity();
      c->bias.setZero();
      c->noise_density = 0.0;
      c->quantum = 0.0;
      c->vib_per_w2 = {};
    }
  }
  ImuChannel gyro, accel;
  gyro.configure(gc, v.imu_rate_Hz);
  accel.configure(ac, v.imu_rate_Hz);
  EstimatorErrorConfig ec = v.estimator;
  if (!o.estimator_errors) ec = EstimatorErrorConfig{};
  EstimatorError est;
  est.configure(ec, rng_est);

  Battery battery(v.battery);
  const Trim trim = trimHover(v, loads, battery, plan.start_W_m);
  BodyState s = trim.s;
  std::array<double, kRotors> cur = trim.current, duty = trim.duty, cmd = trim.command;
  double i_batt = trim.battery_current;
  std::array<SpeedGovernor, kRotors> gov;
  std::array<VoltageEsc, kRotors> esc;
  for (int i = 0; i < kRotors; ++i) {
    gov[i] = SpeedGovernor(v.governor);
    gov[i].reset(s.w_rad_s[i], duty[i]);
    esc[i] = VoltageEsc(v.esc_vref_V, v.esc_tau_s);
    esc[i].reset(duty[i] * v.esc_vref_V);
  }
  Controller ctrl(v.ctrl_model, v.ctrl_gains);
  gyro.reset(Vector3d::Zero());
  accel.reset(Vector3d(0.0, 0.0, -kGravity_m_s2));
  Sensed sensed;
  sensed.p_W_m = s.p_W_m;
  ctrl.reset(sensed, trim.believed[0], trim.believed.tail<3>());
  const BodyParams& body = v.body;

  const long n_pre = std::lround(o.preroll_s / h);
  const long n_total = n_pre + std::lround(plan.duration_s / h);
  const long ctrl_every = std::max(1L, std::lround(1.0 / (v.ctrl_gains.rate_Hz * h)));
  const long imu_every = std::max(1L, std::lround(1.0 / (v.imu_rate_Hz * h)));
  const double hist_margin = 0.1;  // history kept before t = 0 for the streams' delays
  std::vector<ImuRecord> hist;
  hist.reserve(static_cast<std::size_t>((plan.duration_s + hist_margin) * v.imu_rate_Hz) + 8);
  std::vector<CmdRecord> cmds;
  cmds.reserve(static_cast<std::size_t>((plan.duration_s + hist_margin) * v.ctrl_gains.rate_Hz) + 8);

  // Plan follower.
  std::size_t seg = 0;
  SegmentState seg_state;
  seg_state.p0 = plan.start_W_m;
  Vector3d hold_offset = Vector3d::Zero();
  bool prev_attitude = false;
  std::array<double, kRotors> psi{};
  Vector3d rate_sp = Vector3d::Zero();
  const double cos80 = std::cos(80.0 * kDeg);
  std::string failure;
  const auto fail = [&](const std::string& why, double t) {
    std::ostringstream m;
    m << o.case_name << ": " << why << " at t = " << t << " s";
    if (o.throw_on_failure) throw std::runtime_error(m.str());
    failure = m.str();
  };

  BodyRates first;
  double vbat_filt = battery.terminal_V(i_batt);  // the FC's battery voltage, 50 ms filter
  for (long n = 0; n < n_total; ++n) {
    const double t = (n - n_pre) * h;
    if (n % ctrl_every == 0) {
      sensed.omega_B_rad_s = gyro.output();
      sensed.R_WB = est.attitude(s.R_WB);
      sensed.v_W_m_s = est.velocity(s.v_W_m_s);
      sensed.p_W_m = est.position(s.p_W_m);
      vbat_filt += (1.0 - std::exp(-1.0 / (v.ctrl_gains.rate_Hz * 0.05))) * (battery.terminal_V(i_batt) - vbat_filt);
      sensed.vbat_V = vbat_filt;
      Setpoint sp;
      if (t < 0.0) {
        sp.position_W_m = plan.start_W_m;
      } else {
        while (seg + 1 < plan.segments.size() && t >= plan.segments[seg + 1].t0_s) {
          seg_state = segmentEnd(v, plan.segments[seg], seg_state);
          ++seg;
        }
        sp = segmentSetpoint(v, plan.segments[seg], seg_state, t - plan.segments[seg].t0_s);
      }
      // Leaving attitude mode: hold where the vehicle is rather than fly back.
      if (prev_attitude && !sp.attitude_mode) {
        const Vector3d planned = sp.position_W_m + hold_offset;
        hold_offset.x() += sensed.p_W_m.x() - planned.x();
        hold_offset.y() += sensed.p_W_m.y() - planned.y();
      }
      prev_attitude = sp.attitude_mode;
      sp.position_W_m += hold_offset;
      const ControllerOutput out = ctrl.update(sensed, sp);
      cmd = out.command;
      rate_sp = out.rate_sp_B_rad_s;
      if (t >= -hist_margin) cmds.push_back({t, cmd});
    }
    // ESCs and battery.
    const double vt = battery.terminal_V(i_batt);
    for (int i = 0; i < kRotors; ++i) {
      duty[i] = v.ctrl_model.speed_commands ? gov[i].update(cmd[i], s.w_rad_s[i], h) : esc[i].update(cmd[i], h);
      loads.in.V[i] = duty[i] * vt;
      loads.in.excess[i] = cur[i] - quasiSteadyCurrent_A(v.motors[i], loads.in.V[i], s.w_rad_s[i]);
    }
    const BodyState s_t = s;
    stepRkmk3(body, &s, t, h, loads, &first);
    i_batt = v.avionics_current_A;
    for (int i = 0; i < kRotors; ++i) {
      cur[i] = quasiSteadyCurrent_A(v.motors[i], loads.in.V[i], s.w_rad_s[i]) +
               loads.in.excess[i] * loads.transient(i).decay(2);
      i_batt += duty[i] * cur[i];
    }
    battery.drain(i_batt, h);
    for (int i = 0; i < kRotors; ++i) {
      psi[i] = std::fmod(psi[i] + body.rotors[i].spin * s_t.w_rad_s[i] * h, 2.0 * kPi);
    }
    if (n % imu_every == 0) {
      // The IMU at the geometric centre: lever arm from the CoG.
      const Vector3d r_imu = -v.cog_offset_B_m;
      const Vector3d& w = s_t.omega_B_rad_s;
      const Vector3d f_imu = first.specific_force_B + first.omega_dot_B.cross(r_imu) + w.cross(w.cross(r_imu));
      gyro.sample(w, s_t.w_rad_s, psi, rng_sensor);
      accel.sample(f_imu, s_t.w_rad_s, psi, rng_sensor);
      est.step(1.0 / v.imu_rate_Hz, rng_est);
      // Divergence checks.
      bool finite = s_t.R_WB.allFinite() && s_t.p_W_m.allFinite() && s_t.v_W_m_s.allFinite() &&
                    s_t.omega_B_rad_s.allFinite();
      for (double wi : s_t.w_rad_s) finite = finite && std::isfinite(wi);
      if (!finite) fail("state not finite", t);
      if (s_t.R_WB(2, 2) < cos80) fail("tilt exceeded 80 deg", t);
      for (int i = 0; i < kRotors; ++i) {
        const Vector3d hub = s_t.p_W_m + s_t.R_WB * body.rotors[i].position_B_m;
        if (-hub.z() < 0.05 * rotorDiameter(v)) fail("rotor " + std::to_string(i + 1) + " struck the ground", t);
      }
      if (!failure.empty()) break;
      if (t >= -hist_margin) {
        ImuRecord r;
        r.t = t;
        r.gyro = gyro.output();
        r.accel = accel.output();
        r.w = s_t.w_rad_s;
        const Eigen::Quaterniond q(est.attitude(s_t.R_WB));
        r.q = q.w() >= 0.0 ? Eigen::Vector4d(q.w(), q.x(), q.y(), q.z()) : Eigen::Vector4d(-q.w(), -q.x(), -q.y(), -q.z());
        r.v_est = est.velocity(s_t.v_W_m_s);
        r.z_est = est.position(s_t.p_W_m).z();
        r.vbat = vt;
        r.p = s_t.p_W_m;
        r.v = s_t.v_W_m_s;
        r.omega = s_t.omega_B_rad_s;
        r.euler = euler321Of(s_t.R_WB);
        r.rate_sp = rate_sp;
        hist.push_back(r);
      }
    }
  }

  const double logged_s =
      failure.empty() ? plan.duration_s : (hist.empty() ? 0.0 : std::max(0.0, hist.back().t - 0.02));
  Log log = assembleLog(v, o, logged_s, hist, cmds, rng_log, truth);
  log.meta = notes;
  if (!failure.empty()) log.meta.push_back({"failure", failure});
  return log;
}

PreparedFlight prepareFlight(const CaseSpec& spec, int flight_index) {
  if (flight_index < 0) throw std::runtime_error("fly: flight_index must be 0 or more");
  if (!(spec.duration_s > 0.0) || !(spec.log_rate_Hz > 0.0)) throw std::runtime_error("fly: bad duration or log rate");
  PreparedFlight p;
  p.vehicle = makeVehicle(spec, &p.magnitude);
  TruthVehicle& v = p.vehicle;
  const Design& d = design(spec.vehicle);
  // Per power-up: sensor biases and estimator offsets of this flight.
  const std::uint64_t fseed = spec.seed * 0x9E3779B97F4A7C15ULL + static_cast<std::uint64_t>(spec.hidden) * 131 +
                              static_cast<std::uint64_t>(flight_index) * 0x632BE59BD9B4E019ULL +
                              (spec.vehicle == VehicleClass::Micro ? 1 : 2);
  Rng rb(fseed);
  v.gyro.bias = Vector3d(rb.normal(d.gyro_bias_sigma), rb.normal(d.gyro_bias_sigma), rb.normal(d.gyro_bias_sigma));
  v.accel.bias = Vector3d(rb.normal(d.accel_bias_sigma), rb.normal(d.accel_bias_sigma), rb.normal(d.accel_bias_sigma));
  v.estimator.attitude_offset_rad = Vector3d(rb.normal(0.2 * kDeg), rb.normal(0.2 * kDeg), rb.normal(1.0 * kDeg));
  v.accel_offset_s = rb.uniform(1e-4, 6e-4);  // the accelerometer's clock against the gyro's
  p.plan = makePlan(v, spec.hidden, p.magnitude, spec.duration_s, fseed ^ 0xA5A5A5A5ULL);
  p.options.log_rate_Hz = spec.log_rate_Hz;
  std::ostringstream name;
  name << "truth " << toString(spec.vehicle) << " " << toString(spec.hidden) << " x" << p.magnitude << " seed "
       << spec.seed << " flight " << flight_index;
  p.options.case_name = name.str();
  p.noise_seed = fseed;
  return p;
}

Log fly(const CaseSpec& spec, int flight_index) {
  const PreparedFlight p = prepareFlight(spec, flight_index);
  Log log = simulate(p.vehicle, p.plan, p.options, p.noise_seed, nullptr);
  log.magnitude = p.magnitude;
  std::vector<std::pair<std::string, std::string>> meta = {
      {"vehicle", toString(spec.vehicle)},
      {"hidden", toString(spec.hidden)},
      {"magnitude", fmt(p.magnitude, 6)},
      {"seed", std::to_string(spec.seed)},
      {"flight", std::to_string(flight_index)},
      {"duration_s", fmt(spec.duration_s)},
      {"log_rate_Hz", fmt(spec.log_rate_Hz)},
      {"z_reference", "CoG, NED, ground at z = 0"},
  };
  std::string segs;
  for (const Segment& s : p.plan.segments) segs += (segs.empty() ? "" : "; ") + s.text();
  meta.push_back({"segments", segs});
  for (const auto& n : p.vehicle.notes) meta.push_back(n);
  for (const auto& n : log.meta) meta.push_back(n);
  log.meta = meta;
  return log;
}

}  // namespace rb::truth
