// The truth generator's simulation: the wind field, the loads on the vehicle, the hover trim,
// the fixed-step loop of controller, ESCs, battery, rigid body and sensors, and the log
// assembled from the 1 kHz history. Method and parameter sources in ../README.md.
#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "flight_internal.hpp"

namespace rb::truth {

using Eigen::Matrix3d;
using Eigen::Vector3d;
using detail::fmt;
using detail::holdingVoltage;
using detail::kDeg;
using detail::kPi;
using detail::rotorDiameter;
using detail::SegmentState;
using detail::segmentEnd;
using detail::segmentSetpoint;
using detail::staticThrustSpeed;
using detail::vecText;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// ---------------------------------------------------------------------------------------------
// Wind: mean wind, Dryden turbulence frozen in the mean flow, discrete 1-cosine gusts.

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
// The simulation.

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

// One flight's fixed-step loop: controller, ESCs, battery, rigid body and sensors, and the
// 1 kHz history the log is assembled from.
class Simulation {
 public:
  Simulation(const TruthVehicle& v, const FlightPlan& plan, const SimOptions& o, std::uint64_t noise_seed);
  Log run(TruthTrace* truth);

 private:
  static constexpr double kHistMargin = 0.1;  // history kept before t = 0 for the streams' delays

  void configureSensors();
  void startTrimmed();
  Setpoint setpointAt(double t);
  void control(double t);
  double advance(double t, BodyState* s_t);
  bool sampleImu(double t, const BodyState& s_t, double vt);
  void fail(const std::string& why, double t);

  const TruthVehicle& v_;
  const FlightPlan& plan_;
  const SimOptions& o_;
  const double h_;
  Rng rng_sensor_, rng_est_, rng_log_, rng_wind_;
  std::vector<std::pair<std::string, std::string>> notes_;
  WindField wind_;
  VehicleLoads loads_;
  ImuChannel gyro_, accel_;
  EstimatorError est_;
  Battery battery_;
  BodyState s_;
  std::array<double, kRotors> cur_{}, duty_{}, cmd_{};
  double i_batt_ = 0.0;
  std::array<SpeedGovernor, kRotors> gov_;
  std::array<VoltageEsc, kRotors> esc_;
  Controller ctrl_;
  Sensed sensed_;
  long n_pre_ = 0, n_total_ = 0, ctrl_every_ = 1, imu_every_ = 1;
  std::vector<ImuRecord> hist_;
  std::vector<CmdRecord> cmds_;
  // Plan follower.
  std::size_t seg_ = 0;
  SegmentState seg_state_;
  Vector3d hold_offset_ = Vector3d::Zero();
  bool prev_attitude_ = false;
  std::array<double, kRotors> psi_{};
  Vector3d rate_sp_ = Vector3d::Zero();
  std::string failure_;
  BodyRates first_;
  double vbat_filt_ = 0.0;  // the FC's battery voltage, 50 ms filter
};

Simulation::Simulation(const TruthVehicle& v, const FlightPlan& plan, const SimOptions& o, std::uint64_t noise_seed)
    : v_(v),
      plan_(plan),
      o_(o),
      h_(o.step_s),
      rng_sensor_(noise_seed * 0x2545F4914F6CDD1DULL + 1),
      rng_est_(noise_seed * 0x2545F4914F6CDD1DULL + 2),
      rng_log_(noise_seed * 0x2545F4914F6CDD1DULL + 3),
      rng_wind_(noise_seed * 0x2545F4914F6CDD1DULL + 4),
      loads_(v, wind_, o.step_s),
      battery_(v.battery),
      ctrl_(v.ctrl_model, v.ctrl_gains) {
  if (v.wind) wind_.build(v.mean_wind_W_m_s, v.turbulence_sigma_u_m_s, -plan.start_W_m.z(), -o.preroll_s,
                          plan.duration_s, rng_wind_, &notes_);
  configureSensors();
  startTrimmed();
  n_pre_ = std::lround(o.preroll_s / h_);
  n_total_ = n_pre_ + std::lround(plan.duration_s / h_);
  ctrl_every_ = std::max(1L, std::lround(1.0 / (v.ctrl_gains.rate_Hz * h_)));
  imu_every_ = std::max(1L, std::lround(1.0 / (v.imu_rate_Hz * h_)));
  hist_.reserve(static_cast<std::size_t>((plan.duration_s + kHistMargin) * v.imu_rate_Hz) + 8);
  cmds_.reserve(static_cast<std::size_t>((plan.duration_s + kHistMargin) * v.ctrl_gains.rate_Hz) + 8);
  seg_state_.p0 = plan.start_W_m;
  vbat_filt_ = battery_.terminal_V(i_batt_);
}

// Sensors.
void Simulation::configureSensors() {
  ImuChannelConfig gc = v_.gyro, ac = v_.accel;
  if (!o_.sensor_errors) {
    for (ImuChannelConfig* c : {&gc, &ac}) {
      c->scale_misalign.setIdentity();
      c->bias.setZero();
      c->noise_density = 0.0;
      c->quantum = 0.0;
      c->vib_per_w2 = {};
    }
  }
  gyro_.configure(gc, v_.imu_rate_Hz);
  accel_.configure(ac, v_.imu_rate_Hz);
  EstimatorErrorConfig ec = v_.estimator;
  if (!o_.estimator_errors) ec = EstimatorErrorConfig{};
  est_.configure(ec, rng_est_);
}

// The hover trim, and every part started there.
void Simulation::startTrimmed() {
  const Trim trim = trimHover(v_, loads_, battery_, plan_.start_W_m);
  s_ = trim.s;
  cur_ = trim.current;
  duty_ = trim.duty;
  cmd_ = trim.command;
  i_batt_ = trim.battery_current;
  for (int i = 0; i < kRotors; ++i) {
    gov_[i] = SpeedGovernor(v_.governor);
    gov_[i].reset(s_.w_rad_s[i], duty_[i]);
    esc_[i] = VoltageEsc(v_.esc_vref_V, v_.esc_tau_s);
    esc_[i].reset(duty_[i] * v_.esc_vref_V);
  }
  gyro_.reset(Vector3d::Zero());
  accel_.reset(Vector3d(0.0, 0.0, -kGravity_m_s2));
  sensed_.p_W_m = s_.p_W_m;
  ctrl_.reset(sensed_, trim.believed[0], trim.believed.tail<3>());
}

// The plan's setpoint at t (the start position during the pre-roll).
Setpoint Simulation::setpointAt(double t) {
  Setpoint sp;
  if (t < 0.0) {
    sp.position_W_m = plan_.start_W_m;
  } else {
    while (seg_ + 1 < plan_.segments.size() && t >= plan_.segments[seg_ + 1].t0_s) {
      seg_state_ = segmentEnd(v_, plan_.segments[seg_], seg_state_);
      ++seg_;
    }
    sp = segmentSetpoint(v_, plan_.segments[seg_], seg_state_, t - plan_.segments[seg_].t0_s);
  }
  // Leaving attitude mode: hold where the vehicle is rather than fly back.
  if (prev_attitude_ && !sp.attitude_mode) {
    const Vector3d planned = sp.position_W_m + hold_offset_;
    hold_offset_.x() += sensed_.p_W_m.x() - planned.x();
    hold_offset_.y() += sensed_.p_W_m.y() - planned.y();
  }
  prev_attitude_ = sp.attitude_mode;
  sp.position_W_m += hold_offset_;
  return sp;
}

// One controller update on the sensed signals.
void Simulation::control(double t) {
  sensed_.omega_B_rad_s = gyro_.output();
  sensed_.R_WB = est_.attitude(s_.R_WB);
  sensed_.v_W_m_s = est_.velocity(s_.v_W_m_s);
  sensed_.p_W_m = est_.position(s_.p_W_m);
  vbat_filt_ += (1.0 - std::exp(-1.0 / (v_.ctrl_gains.rate_Hz * 0.05))) * (battery_.terminal_V(i_batt_) - vbat_filt_);
  sensed_.vbat_V = vbat_filt_;
  const Setpoint sp = setpointAt(t);
  const ControllerOutput out = ctrl_.update(sensed_, sp);
  cmd_ = out.command;
  rate_sp_ = out.rate_sp_B_rad_s;
  if (t >= -kHistMargin) cmds_.push_back({t, cmd_});
}

// ESCs, battery and one rigid-body step; s_t: the state at the step start. Returns the
// battery's terminal voltage over the step.
double Simulation::advance(double t, BodyState* s_t) {
  const double vt = battery_.terminal_V(i_batt_);
  for (int i = 0; i < kRotors; ++i) {
    duty_[i] = v_.ctrl_model.speed_commands ? gov_[i].update(cmd_[i], s_.w_rad_s[i], h_) : esc_[i].update(cmd_[i], h_);
    loads_.in.V[i] = duty_[i] * vt;
    loads_.in.excess[i] = cur_[i] - quasiSteadyCurrent_A(v_.motors[i], loads_.in.V[i], s_.w_rad_s[i]);
  }
  *s_t = s_;
  stepRkmk3(v_.body, &s_, t, h_, loads_, &first_);
  i_batt_ = v_.avionics_current_A;
  for (int i = 0; i < kRotors; ++i) {
    cur_[i] = quasiSteadyCurrent_A(v_.motors[i], loads_.in.V[i], s_.w_rad_s[i]) +
              loads_.in.excess[i] * loads_.transient(i).decay(2);
    i_batt_ += duty_[i] * cur_[i];
  }
  battery_.drain(i_batt_, h_);
  for (int i = 0; i < kRotors; ++i) {
    psi_[i] = std::fmod(psi_[i] + v_.body.rotors[i].spin * s_t->w_rad_s[i] * h_, 2.0 * kPi);
  }
  return vt;
}

// The IMU and estimator sample at the step-start state s_t, the divergence checks and the
// history record. false: the flight failed.
bool Simulation::sampleImu(double t, const BodyState& s_t, double vt) {
  const BodyParams& body = v_.body;
  // The IMU at the geometric centre: lever arm from the CoG.
  const Vector3d r_imu = -v_.cog_offset_B_m;
  const Vector3d& w = s_t.omega_B_rad_s;
  const Vector3d f_imu = first_.specific_force_B + first_.omega_dot_B.cross(r_imu) + w.cross(w.cross(r_imu));
  gyro_.sample(w, s_t.w_rad_s, psi_, rng_sensor_);
  accel_.sample(f_imu, s_t.w_rad_s, psi_, rng_sensor_);
  est_.step(1.0 / v_.imu_rate_Hz, rng_est_);
  // Divergence checks.
  bool finite = s_t.R_WB.allFinite() && s_t.p_W_m.allFinite() && s_t.v_W_m_s.allFinite() &&
                s_t.omega_B_rad_s.allFinite();
  for (double wi : s_t.w_rad_s) finite = finite && std::isfinite(wi);
  if (!finite) fail("state not finite", t);
  if (s_t.R_WB(2, 2) < std::cos(80.0 * kDeg)) fail("tilt exceeded 80 deg", t);
  for (int i = 0; i < kRotors; ++i) {
    const Vector3d hub = s_t.p_W_m + s_t.R_WB * body.rotors[i].position_B_m;
    if (-hub.z() < 0.05 * rotorDiameter(v_)) fail("rotor " + std::to_string(i + 1) + " struck the ground", t);
  }
  if (!failure_.empty()) return false;
  if (t >= -kHistMargin) {
    ImuRecord r;
    r.t = t;
    r.gyro = gyro_.output();
    r.accel = accel_.output();
    r.w = s_t.w_rad_s;
    const Eigen::Quaterniond q(est_.attitude(s_t.R_WB));
    r.q = q.w() >= 0.0 ? Eigen::Vector4d(q.w(), q.x(), q.y(), q.z()) : Eigen::Vector4d(-q.w(), -q.x(), -q.y(), -q.z());
    r.v_est = est_.velocity(s_t.v_W_m_s);
    r.z_est = est_.position(s_t.p_W_m).z();
    r.vbat = vt;
    r.p = s_t.p_W_m;
    r.v = s_t.v_W_m_s;
    r.omega = s_t.omega_B_rad_s;
    r.euler = euler321Of(s_t.R_WB);
    r.rate_sp = rate_sp_;
    hist_.push_back(r);
  }
  return true;
}

void Simulation::fail(const std::string& why, double t) {
  std::ostringstream m;
  m << o_.case_name << ": " << why << " at t = " << t << " s";
  if (o_.throw_on_failure) throw std::runtime_error(m.str());
  failure_ = m.str();
}

Log Simulation::run(TruthTrace* truth) {
  BodyState s_t;
  for (long n = 0; n < n_total_; ++n) {
    const double t = (n - n_pre_) * h_;
    if (n % ctrl_every_ == 0) control(t);
    const double vt = advance(t, &s_t);
    if (n % imu_every_ == 0 && !sampleImu(t, s_t, vt)) break;
  }
  const double logged_s =
      failure_.empty() ? plan_.duration_s : (hist_.empty() ? 0.0 : std::max(0.0, hist_.back().t - 0.02));
  Log log = assembleLog(v_, o_, logged_s, hist_, cmds_, rng_log_, truth);
  log.meta = notes_;
  if (!failure_.empty()) log.meta.push_back({"failure", failure_});
  return log;
}

}  // namespace

Log simulate(const TruthVehicle& v, const FlightPlan& plan, const SimOptions& o, std::uint64_t noise_seed,
             TruthTrace* truth) {
  Simulation sim(v, plan, o, noise_seed);
  return sim.run(truth);
}

}  // namespace rb::truth
