// The truth generator's top level: a case's vehicle (the design with its small imperfections
// and the hidden effect), and its flights (per-flight sensor biases, the plan, the simulation,
// the log's meta). Method and parameter sources in ../README.md.
#include "rotorbench/truth/flight.hpp"

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "flight_internal.hpp"

namespace rb::truth {

using Eigen::Matrix3d;
using Eigen::Vector3d;
using detail::Design;
using detail::design;
using detail::drawMagnitude;
using detail::fmt;
using detail::hoverSpeed;
using detail::hubPositions;
using detail::kDeg;
using detail::kPi;
using detail::kSpin;
using detail::terminalAtSpeed;
using detail::vecText;

namespace {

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

// The parts of the vehicle settled only after the hidden effect: the true inertia, the
// geometric hub positions and the governor's design time constants.
struct Pending {
  Matrix3d J;
  std::array<Vector3d, kRotors> hubs;
  double governor_tau_s, governor_filter_s;
};

// Always present: small products of inertia, a small CoG offset, motor spread; the airframe,
// battery and ESC design values.
void drawImperfections(const Design& d, Rng& rng_v, Rng& rng_s, TruthVehicle* vp, Pending* pending) {
  TruthVehicle& v = *vp;
  Matrix3d& J = pending->J;
  J = d.inertia_diag.asDiagonal();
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
}

// Sensors (the per-flight biases are drawn in fly()); wh: the hover speed.
void configureSensors(const Design& d, double wh, Rng& rng_v, TruthVehicle* vp) {
  TruthVehicle& v = *vp;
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
}

// Controller: the datasheet.
void configureController(const Design& d, const Datasheet& ds, TruthVehicle* v) {
  ControllerModel& cm = v->ctrl_model;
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
  v->ctrl_gains = d.gains;
}

// Hidden::ThrustCoeff, Hidden::TorqueCoeff: blades whose static kT or kQ is mag times the datasheet's.
void applyCoefficients(Hidden h, double mag, const Design& d, const Datasheet& ds, TruthVehicle* v) {
  const double kT = ds.kT_N_per_rad2_s2 * (h == Hidden::ThrustCoeff ? mag : 1.0);
  const double kQ = ds.kQ_N_m_per_rad2_s2 * (h == Hidden::TorqueCoeff ? mag : 1.0);
  const BladeGeometry g = scaleToCoefficients(d.blade, kT, kQ, d.fit_w_min, d.fit_w_max);
  for (auto& b : v->blades) b = g;
  v->notes.push_back({"blade_chord_scale", fmt(g.chord_75_m / d.blade.chord_75_m)});
  v->notes.push_back({"blade_drag_scale", fmt(g.cd0 / d.blade.cd0)});
}

// Hidden::MotorLag.
void applyMotorLag(double mag, bool micro, const Design& d, const Datasheet& ds, TruthVehicle* v, Pending* pending) {
  if (micro) {
    pending->governor_tau_s *= mag;
    pending->governor_filter_s *= mag;
  } else {
    // The motor's own mechanical lag at hover stays; the command filter grows so that the
    // whole lag is mag times the nominal one.
    const double tau_nom = 0.5 * (ds.tau_up_s + ds.tau_down_s);
    v->esc_tau_s = d.esc_tau_s + (mag - 1.0) * tau_nom;
  }
}

// Hidden::Payload.
void applyPayload(double mag, const Design& d, Rng& rng_s, TruthVehicle* v) {
  v->body.payload.enabled = true;
  v->body.payload.mass_kg = mag * d.mass_kg;
  v->body.payload.length_m = rng_s.uniform(d.payload_len_min, d.payload_len_max);
  v->notes.push_back({"payload_mass_kg", fmt(v->body.payload.mass_kg)});
  v->notes.push_back({"payload_length_m", fmt(v->body.payload.length_m)});
}

// Hidden::Gust.
void applyGust(double mag, const Design& d, Rng& rng_s, TruthVehicle* v) {
  v->wind = true;
  const double speed = rng_s.uniform(d.wind_min, d.wind_max);
  const double dir = rng_s.uniform(0.0, 2.0 * kPi);
  v->mean_wind_W_m_s = Vector3d(speed * std::cos(dir), speed * std::sin(dir), 0.0);
  v->turbulence_sigma_u_m_s = mag;
  v->notes.push_back({"mean_wind_W_m_s", vecText(v->mean_wind_W_m_s)});
}

// Hidden::LooseArm.
void applyLooseArm(double mag, const Design& d, const std::array<Vector3d, kRotors>& hubs, Rng& rng_s,
                   TruthVehicle* v) {
  const int j = rng_s.integer(0, kRotors - 1);
  const double zeta = rng_s.uniform(0.02, 0.1);
  LooseArmParams& a = v->body.arm;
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
  a.hinge_B_m = root - v->cog_offset_B_m;  // corrected in placeAboutCog() with the final CoG
  v->notes.push_back({"loose_arm_rotor", std::to_string(j + 1)});
  v->notes.push_back({"loose_arm_damping_ratio", fmt(zeta)});
}

// The hidden effect.
void applyHidden(Hidden h, double mag, bool micro, const Design& d, const Datasheet& ds, Rng& rng_s, TruthVehicle* vp,
                 Pending* pending) {
  TruthVehicle& v = *vp;
  Matrix3d& J = pending->J;
  switch (h) {
    case Hidden::None: break;
    case Hidden::InertiaX: J(0, 0) *= mag; break;
    case Hidden::InertiaY: J(1, 1) *= mag; break;
    case Hidden::InertiaZ: J(2, 2) *= mag; break;
    case Hidden::Mass: v.body.mass_kg *= mag; break;
    case Hidden::ThrustCoeff:
    case Hidden::TorqueCoeff: applyCoefficients(h, mag, d, ds, &v); break;
    case Hidden::ArmLength:
      for (Vector3d& r : pending->hubs) {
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
    case Hidden::MotorLag: applyMotorLag(mag, micro, d, ds, &v, pending); break;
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
    case Hidden::Payload: applyPayload(mag, d, rng_s, &v); break;
    case Hidden::Gust: applyGust(mag, d, rng_s, &v); break;
    case Hidden::LooseArm: applyLooseArm(mag, d, pending->hubs, rng_s, &v); break;
  }
}

// The final inertia, and what depends on the final CoG.
void placeAboutCog(const Design& d, const Pending& pending, TruthVehicle* vp) {
  TruthVehicle& v = *vp;
  const std::array<Vector3d, kRotors>& hubs = pending.hubs;
  v.body.inertia_B_kg_m2 = pending.J;
  // Positions relative to the true CoG.
  for (int i = 0; i < kRotors; ++i) v.body.rotors[i].position_B_m = hubs[i] - v.cog_offset_B_m;
  if (v.body.arm.enabled) {
    const Vector3d hub_geo(hubs[v.body.arm.rotor].x(), hubs[v.body.arm.rotor].y(), 0.0);
    v.body.arm.hinge_B_m = 0.25 * hub_geo + Vector3d(0.0, 0.0, hubs[v.body.arm.rotor].z()) - v.cog_offset_B_m;
  }
  if (v.body.payload.enabled) v.body.payload.attach_B_m = Vector3d(0.0, 0.0, d.payload_attach_z) - v.cog_offset_B_m;
  v.neighbour_distance_m = {(hubs[0] - hubs[1]).norm(), (hubs[0] - hubs[3]).norm(), (hubs[0] - hubs[2]).norm()};
}

}  // namespace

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
  Pending pending;
  pending.hubs = hubPositions(d);
  drawImperfections(d, rng_v, rng_s, &v, &pending);
  const double wh = hoverSpeed(d);
  configureSensors(d, wh, rng_v, &v);
  configureController(d, ds, &v);
  pending.governor_tau_s = d.governor_tau_s;
  pending.governor_filter_s = d.governor_filter_s;
  applyHidden(h, mag, micro, d, ds, rng_s, &v, &pending);
  placeAboutCog(d, pending, &v);

  // ESC governors are designed once for the nominal motor and hover (firmware constants).
  const BemtRotor nominal(d.blade);
  const double v_supply = terminalAtSpeed(d, nominal, d.cells * 4.2, d.r_int_ohm, wh);
  v.governor = designGovernor(d.motor, d.rotor_inertia, 2.0 * ds.kQ_N_m_per_rad2_s2 * wh, v_supply,
                              pending.governor_tau_s, pending.governor_filter_s);
  v.notes.push_back({"cog_offset_B_m", vecText(v.cog_offset_B_m)});
  v.notes.push_back({"start_soc", fmt(v.battery.soc0)});
  return v;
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
