// Internal to the truth generator's top level (flight_*.cpp, flight.cpp): the two vehicle
// classes' design data, the hover and motor relations computed from it, value formatting for
// the log's meta, and the flight plan's setpoints, which the simulation follows.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>

#include "rotorbench/truth/flight.hpp"

namespace rb::truth::detail {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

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
  Eigen::Vector3d inertia_diag;
  Eigen::Vector3d inertia_products;  ///< xy, xz, yz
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
  Eigen::Vector3d cda;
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
  Eigen::Vector3d est_att_sigma, est_vel_sigma, est_pos_sigma;
};

const Design& design(VehicleClass c);

// Geometric hub positions (relative to the geometric centre, FRD), rotor order and spins:
// 1 front right ccw, 2 back right cw, 3 back left ccw, 4 front left cw.
std::array<Eigen::Vector3d, kRotors> hubPositions(const Design& d);
constexpr std::array<int, kRotors> kSpin{{1, -1, 1, -1}};

// Rotor speed whose static thrust is `thrust` (bisection on the BEMT).
double staticThrustSpeed(const BemtRotor& r, double thrust);
double hoverSpeed(const Design& d);
// Voltage that holds speed w against the propeller's static torque and the friction.
double holdingVoltage(const DcMotorParams& m, const BemtRotor& r, double w);
// Battery terminal voltage with all motors holding speed w (fixed point on the sag).
double terminalAtSpeed(const Design& d, const BemtRotor& r, double ocv, double r_int, double w);

// ---------------------------------------------------------------------------------------------
// Names and ranges.

// The hidden effect's magnitude drawn from magnitudeRange (two-sided factors avoid the middle).
double drawMagnitude(VehicleClass c, Hidden h, Rng& rng);
std::string fmt(double x, int prec = 4);
std::string vecText(const Eigen::Vector3d& v, int prec = 4);

// ---------------------------------------------------------------------------------------------
// Flight plans and their setpoints.

double rotorDiameter(const TruthVehicle& v);

struct SegmentState {
  Eigen::Vector3d p0 = Eigen::Vector3d::Zero();
  double yaw0 = 0.0;
};

// Setpoint of one segment at time tr after its start (p0, yaw0: the setpoint it starts from).
// `amplitude` of vertical moves: m/s up; of ground segments: the target rotor height in
// diameters; translation and vertical distances are stored in width_s.
Setpoint segmentSetpoint(const TruthVehicle& v, const Segment& s, const SegmentState& st, double tr);
// Where the setpoint ends (the next segment's start).
SegmentState segmentEnd(const TruthVehicle& v, const Segment& s, const SegmentState& st);

}  // namespace rb::truth::detail
