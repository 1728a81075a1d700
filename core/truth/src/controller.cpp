// Cascaded flight controller of the truth vehicle. Structure and sources in controller.hpp.
#include "rotorbench/truth/controller.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace rb::truth {

using Eigen::Matrix3d;
using Eigen::Matrix4d;
using Eigen::Vector3d;
using Eigen::Vector4d;

namespace {
constexpr double kPi = 3.14159265358979323846;

Vector3d vee(const Matrix3d& S) { return Vector3d(S(2, 1), S(0, 2), S(1, 0)); }

Matrix3d euler321(double yaw, double pitch, double roll) {
  const double cy = std::cos(yaw), sy = std::sin(yaw), cp = std::cos(pitch), sp = std::sin(pitch),
               cr = std::cos(roll), sr = std::sin(roll);
  Matrix3d Rz, Ry, Rx;
  Rz << cy, -sy, 0, sy, cy, 0, 0, 0, 1;
  Ry << cp, 0, sp, 0, 1, 0, -sp, 0, cp;
  Rx << 1, 0, 0, 0, cr, -sr, 0, sr, cr;
  return Rz * Ry * Rx;
}

Vector3d clampNormXY(Vector3d v, double limit) {
  const double n = std::hypot(v.x(), v.y());
  if (n > limit) {
    v.x() *= limit / n;
    v.y() *= limit / n;
  }
  return v;
}
}  // namespace

Matrix4d allocationMatrix(const ControllerModel& m) {
  Matrix4d A;
  const double kappa = m.kQ / m.kT;
  for (int i = 0; i < kRotors; ++i) {
    const Vector3d& r = m.rotor_position_B_m[i];
    A(0, i) = 1.0;
    A(1, i) = -r.y();
    A(2, i) = r.x();
    A(3, i) = m.spin[i] * kappa;
  }
  return A;
}

Matrix4d mixerMatrix(const Matrix4d& A) {
  const Matrix4d AAt = A * A.transpose();
  return A.transpose() * AAt.fullPivLu().inverse();
}

double steadyVoltage_V(const ControllerModel& m, double w) {
  return m.resistance_ohm * m.kQ * w * w / m.ke_V_s_per_rad + m.ke_V_s_per_rad * w;
}

double speedForVoltage_rad_s(const ControllerModel& m, double V) {
  const double a = m.resistance_ohm * m.kQ / m.ke_V_s_per_rad, b = m.ke_V_s_per_rad;
  if (V <= 0.0) return 0.0;
  return 2.0 * V / (b + std::sqrt(b * b + 4.0 * a * V));  // the positive root, cancellation-free
}

Controller::Controller(const ControllerModel& model, const ControllerGains& gains)
    : m_(model), g_(gains), mixer_(mixerMatrix(allocationMatrix(model))), dt_(1.0 / gains.rate_Hz) {
  thrust_max_ = m_.kT * m_.max_speed_rad_s * m_.max_speed_rad_s;
  thrust_min_ = g_.min_thrust_fraction * thrust_max_;
}

void Controller::reset(const Sensed& s, double collective_N, const Vector3d& trim_torque) {
  vel_i_ = Vector3d(0.0, 0.0, kGravity_m_s2 - collective_N / m_.mass_kg);
  rate_i_ = trim_torque.cwiseQuotient(m_.inertia_diag_kg_m2);
  w_filt_ = w_filt_prev_ = s.omega_B_rad_s;
  last_saturated_ = false;
}

double Controller::thrustForCommand_N(double c) const {
  const double w = m_.speed_commands ? c : speedForVoltage_rad_s(m_, c);
  return m_.kT * w * w;
}

// Position and velocity loops (NED; z down): the acceleration command, and the velocity
// integrators' update.
Vector3d Controller::accelerationCommand(const Sensed& s, const Setpoint& sp) {
  const double g = kGravity_m_s2;
  const Vector3d ep = sp.position_W_m - s.p_W_m;
  Vector3d vsp;
  vsp.x() = g_.pos_kp_xy * ep.x() + sp.velocity_W_m_s.x();
  vsp.y() = g_.pos_kp_xy * ep.y() + sp.velocity_W_m_s.y();
  vsp.z() = std::clamp(g_.pos_kp_z * ep.z() + sp.velocity_W_m_s.z(), -g_.max_speed_z, g_.max_speed_z);
  vsp = clampNormXY(vsp, g_.max_speed_xy);
  const Vector3d ev = vsp - s.v_W_m_s;
  Vector3d a;
  a.x() = g_.vel_kp_xy * ev.x() + vel_i_.x() + sp.accel_W_m_s2.x();
  a.y() = g_.vel_kp_xy * ev.y() + vel_i_.y() + sp.accel_W_m_s2.y();
  a.z() = g_.vel_kp_z * ev.z() + vel_i_.z() + sp.accel_W_m_s2.z();
  // Vertical acceleration stays within what the rotors can give and gravity can take.
  a.z() = std::clamp(a.z(), -0.8 * g, 0.7 * g);
  const bool freeze = last_saturated_;
  if (!freeze || ev.z() * vel_i_.z() < 0.0) vel_i_.z() = std::clamp(vel_i_.z() + g_.vel_ki_z * ev.z() * dt_, -0.5 * g, 0.5 * g);
  if (!sp.attitude_mode && !freeze) {  // the horizontal integrators hold in attitude mode
    vel_i_.x() = std::clamp(vel_i_.x() + g_.vel_ki_xy * ev.x() * dt_, -2.0, 2.0);
    vel_i_.y() = std::clamp(vel_i_.y() + g_.vel_ki_xy * ev.y() * dt_, -2.0, 2.0);
  }
  return a;
}

// The desired attitude and the collective thrust for the acceleration command a (or, in
// attitude mode, for the given roll and pitch with the vertical loop closed).
Matrix3d Controller::attitudeCommand(const Sensed& s, const Setpoint& sp, Vector3d a, double* collective_N) const {
  const double g = kGravity_m_s2;
  const double m = m_.mass_kg;
  const Vector3d b3 = s.R_WB.col(2);
  const Vector3d ez(0.0, 0.0, 1.0);
  Matrix3d Rd;
  double T;
  if (!sp.attitude_mode) {
    const double amax = std::tan(g_.max_tilt_rad) * (g - a.z());
    a = clampNormXY(a, amax);
    const Vector3d f = m * (a - g * ez);
    const Vector3d b3d = -f.normalized();
    const Vector3d xc(std::cos(sp.yaw_rad), std::sin(sp.yaw_rad), 0.0);
    const Vector3d b2d = b3d.cross(xc).normalized();
    const Vector3d b1d = b2d.cross(b3d);
    Rd.col(0) = b1d;
    Rd.col(1) = b2d;
    Rd.col(2) = b3d;
    T = std::max(-f.dot(b3), 0.0);
  } else {
    Rd = euler321(sp.yaw_rad, sp.pitch_rad, sp.roll_rad);
    T = m * (g - a.z()) / std::max(b3.z(), 0.5);
  }
  *collective_N = T;
  return Rd;
}

// Attitude: geometric error on SO(3) (Lee et al. 2010).
Vector3d Controller::rateCommand(const Sensed& s, const Setpoint& sp, const Matrix3d& Rd) const {
  const Matrix3d& R = s.R_WB;
  const Vector3d eR = 0.5 * vee(Rd.transpose() * R - R.transpose() * Rd);
  Vector3d wsp = -g_.att_kp.cwiseProduct(eR);
  wsp.z() += sp.yaw_rate_rad_s;
  for (int k = 0; k < 3; ++k) wsp[k] = std::clamp(wsp[k], -g_.rate_limit[k], g_.rate_limit[k]);
  return wsp;
}

// Rate PID, derivative on the measurement through a first-order filter.
Vector3d Controller::torqueCommand(const Sensed& s, const Vector3d& wsp) {
  const Vector3d& w = s.omega_B_rad_s;
  const double af = 1.0 - std::exp(-2.0 * kPi * g_.dterm_cutoff_Hz * dt_);
  w_filt_prev_ = w_filt_;
  w_filt_ += af * (w - w_filt_);
  const Vector3d dw = (w_filt_ - w_filt_prev_) / dt_;
  const Vector3d ew = wsp - w;
  for (int k = 0; k < 3; ++k) {
    if (!last_saturated_ || ew[k] * rate_i_[k] < 0.0)
      rate_i_[k] = std::clamp(rate_i_[k] + g_.rate_ki[k] * ew[k] * dt_, -g_.rate_i_limit[k], g_.rate_i_limit[k]);
  }
  const Vector3d alpha = g_.rate_kp.cwiseProduct(ew) + rate_i_ - g_.rate_kd.cwiseProduct(dw);
  const Vector3d Jw = m_.inertia_diag_kg_m2.cwiseProduct(w);
  return m_.inertia_diag_kg_m2.cwiseProduct(alpha) + w.cross(Jw);
}

// Mixer with desaturation: yaw first, then the collective, then roll and pitch scaled. Sets
// the rotor thrusts, the commands and the saturation flag of out.
void Controller::mix(double T, const Vector3d& tau, double vbat_V, ControllerOutput* out) {
  const Vector4d ut = mixer_ * Vector4d(T, 0.0, 0.0, 0.0);
  const Vector4d urp = mixer_ * Vector4d(0.0, tau.x(), tau.y(), 0.0);
  const Vector4d uy = mixer_ * Vector4d(0.0, 0.0, 0.0, tau.z());
  double hi = thrust_max_;
  if (vbat_V > 0.0) {
    // A 5 % margin below what the measured voltage can drive (the datasheet relation).
    const double w_now = std::min(m_.max_speed_rad_s, 0.95 * speedForVoltage_rad_s(m_, vbat_V));
    hi = std::min(hi, m_.kT * w_now * w_now);
  }
  const double lo = std::min(thrust_min_, 0.5 * hi);
  const auto inside = [&](const Vector4d& u) { return u.minCoeff() >= lo && u.maxCoeff() <= hi; };
  Vector4d u = ut + urp + uy;
  bool sat = false;
  if (!inside(u)) {
    sat = true;
    Vector4d base = ut + urp;
    if (!inside(base)) {
      // Shift the collective along the mixer's thrust direction to fit roll and pitch.
      const Vector4d v1 = mixer_ * Vector4d(1.0, 0.0, 0.0, 0.0);
      double cmin = -1e300, cmax = 1e300;
      for (int i = 0; i < kRotors; ++i) {
        cmin = std::max(cmin, (lo - urp[i]) / v1[i]);
        cmax = std::min(cmax, (hi - urp[i]) / v1[i]);
      }
      Vector4d rp = urp;
      if (cmin > cmax) {
        // Roll and pitch alone exceed the range: scale them to fit around mid-range.
        const double span = urp.maxCoeff() - urp.minCoeff();
        rp = urp * ((hi - lo) / span) * 0.999;
        cmin = -1e300;
        cmax = 1e300;
        for (int i = 0; i < kRotors; ++i) {
          cmin = std::max(cmin, (lo - rp[i]) / v1[i]);
          cmax = std::min(cmax, (hi - rp[i]) / v1[i]);
        }
      }
      const double c = std::clamp(T, cmin, std::max(cmin, cmax));
      base = c * v1 + rp;
      u = base;
    } else {
      // Largest share of the yaw torque that keeps every rotor in range.
      double sy = 1.0;
      for (int i = 0; i < kRotors; ++i) {
        if (uy[i] > 0.0) sy = std::min(sy, (hi - base[i]) / uy[i]);
        if (uy[i] < 0.0) sy = std::min(sy, (lo - base[i]) / uy[i]);
      }
      u = base + std::max(sy, 0.0) * uy;
    }
  }
  last_saturated_ = sat;
  out->saturated = sat;
  for (int i = 0; i < kRotors; ++i) {
    const double Ti = std::clamp(u[i], lo, hi);
    out->thrust_N[i] = Ti;
    const double wi = std::sqrt(Ti / m_.kT);
    out->command[i] = m_.speed_commands ? wi : std::clamp(steadyVoltage_V(m_, wi), 0.0, m_.max_voltage_V);
  }
}

ControllerOutput Controller::update(const Sensed& s, const Setpoint& sp) {
  ControllerOutput out;
  const Vector3d a = accelerationCommand(s, sp);
  double T;
  const Matrix3d Rd = attitudeCommand(s, sp, a, &T);
  const Vector3d wsp = rateCommand(s, sp, Rd);
  out.rate_sp_B_rad_s = wsp;
  const Vector3d tau = torqueCommand(s, wsp);
  out.torque_B_N_m = tau;
  out.collective_N = T;
  mix(T, tau, s.vbat_V, &out);
  return out;
}

}  // namespace rb::truth
