// The truth generator's two vehicle classes and hidden effects: the design data, the hover and
// motor relations computed from it, the hidden effects' names and magnitude ranges, and the
// datasheet a careful user would enter. Method and parameter sources in ../README.md.
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <sstream>

#include "flight_internal.hpp"

namespace rb::truth {

using Eigen::Vector3d;
using detail::Design;
using detail::design;
using detail::hoverSpeed;
using detail::holdingVoltage;
using detail::hubPositions;
using detail::kDeg;
using detail::kPi;
using detail::kSpin;
using detail::terminalAtSpeed;

namespace {

// ---------------------------------------------------------------------------------------------
// Design data of the two classes (values and their sources: README.md).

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

}  // namespace

namespace detail {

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

}  // namespace detail

// ---------------------------------------------------------------------------------------------
// Names and ranges.

namespace {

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

}  // namespace

namespace detail {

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

std::string fmt(double x, int prec) {
  std::ostringstream s;
  s.precision(prec);
  s << x;
  return s.str();
}

std::string vecText(const Vector3d& v, int prec) {
  return fmt(v.x(), prec) + " " + fmt(v.y(), prec) + " " + fmt(v.z(), prec);
}

}  // namespace detail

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

}  // namespace rb::truth
