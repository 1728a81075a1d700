#include "rotorbench/diagnose/replay.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <utility>

#include <Eigen/LU>

#include "rotorbench/batch/batch_sim.hpp"
#include "rotorbench/io/input_error.hpp"
#include "rotorbench/physics/integrators.hpp"
#include "rotorbench/physics/motor.hpp"

namespace rb::diag {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kDefaultHeight_m = 100.0;  // no z logged: far above any ground effect (h >> R)
constexpr double kSpeedTau_s = 1.0;         // time constant of the speed-following stand-in motor
constexpr double kTimeEps_s = 1e-9;         // tolerance on log times (they are printed to 1 us or finer)

const char* const kRate[3] = {"p", "q", "r"};
const char* const kSf[3] = {"ax", "ay", "az"};
const char* const kEuler[3] = {"phi", "theta", "psi"};
const char* const kQuat[4] = {"qw", "qx", "qy", "qz"};
const char* const kVel[3] = {"vx", "vy", "vz"};

std::string rotorColumn(const char* prefix, int i) { return prefix + std::to_string(i + 1); }

const std::vector<double>* column(const LogData& d, const std::string& name) {
  const auto it = d.data.find(name);
  return it == d.data.end() ? nullptr : &it->second;
}

// The columns a replay reads, nullptr where not logged.
struct Columns {
  const std::vector<double>* t = nullptr;
  const std::vector<double>* rate[3] = {};
  const std::vector<double>* w[kMaxRotors] = {};
  const std::vector<double>* quat[4] = {};
  const std::vector<double>* euler[3] = {};
  const std::vector<double>* vel[3] = {};
  const std::vector<double>* z = nullptr;
  const std::vector<double>* sf[3] = {};
  const std::vector<double>* vbat = nullptr;
  bool has_quat = false, has_euler = false, has_vel = false, has_sf = false;
};

// Checks what every replay needs: >= 3 rows, strictly increasing finite time, p, q, r, w1..wN.
Columns readColumns(const LogData& d, int n) {
  if (n < 1 || n > kMaxRotors)
    throw InputError(d.file, 0, "", "the vehicle has " + std::to_string(n) + " rotors (1.." +
                                        std::to_string(kMaxRotors) + " supported)");
  Columns c;
  c.t = column(d, "t");
  if (!c.t) throw InputError(d.file, 0, "t", "missing time column 't'");
  if (c.t->size() < 3)
    throw InputError(d.file, 0, "t", "a replay needs at least 3 rows, the log has " + std::to_string(c.t->size()));
  for (std::size_t k = 0; k < c.t->size(); ++k) {
    const double tk = (*c.t)[k];
    if (!std::isfinite(tk) || (k > 0 && !(tk > (*c.t)[k - 1])))
      throw InputError(d.file, 0, "t", "time is not finite and strictly increasing at row " + std::to_string(k + 1));
  }
  for (int a = 0; a < 3; ++a) {
    c.rate[a] = column(d, kRate[a]);
    if (!c.rate[a]) throw InputError(d.file, 0, kRate[a], "a replay needs the body rates p, q, r");
  }
  for (int i = 0; i < n; ++i) {
    c.w[i] = column(d, rotorColumn("w", i));
    if (!c.w[i])
      throw InputError(d.file, 0, rotorColumn("w", i),
                       "a replay needs the rotor speeds w1..w" + std::to_string(n) + " (the state it anchors to)");
  }
  c.has_quat = true;
  for (int j = 0; j < 4; ++j) c.has_quat = (c.quat[j] = column(d, kQuat[j])) && c.has_quat;
  for (int a = 0; a < 3; ++a) c.euler[a] = column(d, kEuler[a]);
  c.has_euler = c.euler[0] && c.euler[1];  // psi may be missing (then 0)
  c.has_vel = c.has_sf = true;
  for (int a = 0; a < 3; ++a) {
    c.has_vel = (c.vel[a] = column(d, kVel[a])) && c.has_vel;
    c.has_sf = (c.sf[a] = column(d, kSf[a])) && c.has_sf;
  }
  c.z = column(d, "z");
  c.vbat = column(d, "vbat");
  return c;
}

// The logged state of row k (rotor speeds as logged at that row; NaN cells stay NaN).
State rowState(const Columns& c, std::size_t k, int n) {
  State s;
  if (c.has_quat) {
    const Quat4 q((*c.quat[0])[k], (*c.quat[1])[k], (*c.quat[2])[k], (*c.quat[3])[k]);
    s.q_WB() = q / q.norm();
  } else if (c.has_euler) {
    s.q_WB() = euler321ToQuat(Eigen::Vector3d((*c.euler[0])[k], (*c.euler[1])[k], c.euler[2] ? (*c.euler[2])[k] : 0.0));
  } else {
    s.q_WB() = Quat4(1, 0, 0, 0);
  }
  for (int a = 0; a < 3; ++a) s.omega_B()[a] = (*c.rate[a])[k];
  if (c.has_vel)
    for (int a = 0; a < 3; ++a) s.v_W()[a] = (*c.vel[a])[k];
  s.p_W()[2] = c.z ? (*c.z)[k] : -kDefaultHeight_m;
  for (int i = 0; i < n; ++i) s.w()[i] = (*c.w[i])[k];
  return s;
}

// Linear interpolation on the log's clock: the bracketing row and the fraction; false outside
// the log (beyond kTimeEps_s).
bool locate(const std::vector<double>& t, double tq, std::size_t* j, double* frac) {
  if (tq < t.front() - kTimeEps_s || tq > t.back() + kTimeEps_s) return false;
  const std::size_t hi = static_cast<std::size_t>(std::upper_bound(t.begin(), t.end(), tq) - t.begin());
  *j = std::min(hi == 0 ? 0 : hi - 1, t.size() - 2);
  *frac = std::clamp((tq - t[*j]) / (t[*j + 1] - t[*j]), 0.0, 1.0);
  return true;
}

double lerp(const std::vector<double>& y, std::size_t j, double f) { return y[j] + f * (y[j + 1] - y[j]); }

// y with every run of non-finite samples replaced by the straight line between its finite
// neighbours in time, and the runs before the first and after the last finite sample by those
// samples (all NaN if y has none).
std::vector<double> bridgeGaps(const std::vector<double>& t, const std::vector<double>& y) {
  std::vector<double> out = y;
  const std::size_t N = y.size();
  std::size_t prev = N;  // last finite index seen
  for (std::size_t k = 0; k < N; ++k) {
    if (!std::isfinite(y[k])) continue;
    if (prev == N) {
      for (std::size_t m = 0; m < k; ++m) out[m] = y[k];
    } else {
      for (std::size_t m = prev + 1; m < k; ++m)
        out[m] = y[prev] + (y[k] - y[prev]) * (t[m] - t[prev]) / (t[k] - t[prev]);
    }
    prev = k;
  }
  if (prev != N)
    for (std::size_t m = prev + 1; m < N; ++m) out[m] = y[prev];
  return out;
}

// The last row at or before tq (zero-order hold of a logged command), or false before the log.
bool holdRow(const std::vector<double>& t, double tq, std::size_t* j) {
  const std::size_t hi =
      static_cast<std::size_t>(std::upper_bound(t.begin(), t.end(), tq + kTimeEps_s) - t.begin());
  if (hi == 0) return false;
  *j = hi - 1;
  return true;
}

// The vehicle with its motors replaced by a first-order speed follower (kSpeedTau_s both ways):
// fed u = w + tau w_dot it reproduces any imposed speed and acceleration, so the measured rotor
// speeds reach every rotor term (thrust, drag torque, gyroscopic) and the measured rotor
// accelerations the rotor-acceleration reaction torque, while the real motor model and the
// battery play no part.
Vehicle speedDriven(const Vehicle& v) {
  Vehicle s = v;
  s.motor.model = MotorModel::FirstOrder;
  s.motor.input = InputKind::Speed;
  s.motor.tau_up_s = s.motor.tau_down_s = kSpeedTau_s;
  s.battery.enabled = false;
  return s;
}

Model initModel(const Vehicle& v, const std::string& log_file) {
  Model m;
  std::string err = validate(v);
  if (err.empty()) err = m.init(v);
  if (!err.empty()) throw InputError(v.source_file.empty() ? log_file : v.source_file, 0, "", err);
  return m;
}

// The rate sensor of the vehicle (sim/simulation.cpp: the rates delayed by the latency, then a first-order
// low-pass), applied to a predicted sequence y on times t[0..n): the delay by interpolation
// (held at y[0] before the start), the low-pass exactly for y linear between rows:
// z_k = a z_{k-1} + (1 - a) y_{k-1} + (y_k - y_{k-1}) (1 - tau (1 - a) / h), a = exp(-h / tau).
// A NaN restarts the filter at the next finite value.
void applySensor(const EffectParams& e, const double* t, double* y, std::size_t n, std::vector<double>* work) {
  if (!e.on(Effect::Sensor) || n < 2) return;
  work->assign(y, y + n);
  const std::vector<double>& x = *work;
  if (e.sensor_latency_s > 0.0) {
    std::size_t j = 0;
    for (std::size_t k = 0; k < n; ++k) {
      const double tq = t[k] - e.sensor_latency_s;
      if (tq <= t[0]) {
        y[k] = x[0];
        continue;
      }
      while (t[j + 1] < tq) ++j;
      y[k] = x[j] + (tq - t[j]) / (t[j + 1] - t[j]) * (x[j + 1] - x[j]);
    }
  }
  if (e.sensor_cutoff_Hz > 0.0) {
    const double tau = 1.0 / (2.0 * kPi * e.sensor_cutoff_Hz);
    double z = y[0], prev = y[0];
    for (std::size_t k = 1; k < n; ++k) {
      const double in = y[k], h = t[k] - t[k - 1], a = std::exp(-h / tau);
      z = std::isfinite(z) && std::isfinite(prev) ? a * z + (1.0 - a) * prev + (in - prev) * (1.0 - tau * (1.0 - a) / h)
                                                  : in;
      prev = in;
      y[k] = z;
    }
  }
}

std::size_t countFinite(const std::vector<double>& y) {
  return static_cast<std::size_t>(std::count_if(y.begin(), y.end(), [](double v) { return std::isfinite(v); }));
}

void checkPositive(const LogData& log, const char* option, double v, double max = 1e300) {
  if (!(v > 0.0) || !(v <= max)) {
    std::ostringstream os;
    os << option << " = " << v << " must be > 0";
    if (max < 1e300) os << " and <= " << max;
    throw InputError(log.file, 0, option, os.str());
  }
}

}  // namespace

const char* toString(Drive d) { return d == Drive::MeasuredSpeeds ? "measured speeds" : "inputs"; }

std::string ReplayReport::summary() const {
  std::ostringstream os;
  os << method << ": " << samples_predicted << " of " << rows << " rows predicted";
  if (windows_run > 0 || windows_skipped > 0) {
    os << ", " << windows_run << " windows run, " << windows_diverged << " diverged";
    if (windows_skipped > 0) os << ", " << windows_skipped << " skipped (anchor row not finite)";
  }
  return os.str();
}

// --- local quadratic (Savitzky-Golay) weights ---------------------------------------------

namespace detail {

void LocalQuadratic::build(const std::vector<double>& t, double width_s, const std::string& file,
                           const char* option) {
  const std::size_t N = t.size();
  const double h = 0.5 * width_s;
  first.assign(N, 0);
  start.assign(N, 0);
  count.assign(N, 0);
  value_w.clear();
  slope_w.clear();
  const double per_row = width_s * double(N - 1) / (t.back() - t.front()) + 3.0;
  value_w.reserve(static_cast<std::size_t>(per_row * double(N)));
  slope_w.reserve(value_w.capacity());
  std::size_t lo = 0, hi = 0;  // window rows [lo, hi)
  for (std::size_t k = 0; k < N; ++k) {
    while (t[lo] < t[k] - h - kTimeEps_s) ++lo;
    while (hi < N && t[hi] <= t[k] + h + kTimeEps_s) ++hi;
    // Only whole windows: one cut by the log's ends would turn the centred fit one-sided.
    if (t[k] - h < t.front() - kTimeEps_s || t[k] + h > t.back() + kTimeEps_s) continue;
    // Normal equations of y = c0 + c1 s + c2 s^2 in the scaled time s = (t_j - t_k) / h in [-1, 1]:
    // the value at t_k is c0 = e0' M^-1 sum(phi_j y_j), the slope c1 / h.
    Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
    for (std::size_t j = lo; j < hi; ++j) {
      const double s = (t[j] - t[k]) / h;
      const Eigen::Vector3d phi(1.0, s, s * s);
      M += phi * phi.transpose();
    }
    const Eigen::FullPivLU<Eigen::Matrix3d> lu(M);
    if (lu.rank() < 3) {
      std::ostringstream os;
      os << option << " = " << width_s << " s holds " << hi - lo << " samples at t = " << t[k]
         << " s; a local quadratic needs 3 or more (use a longer window)";
      throw InputError(file, 0, option, os.str());
    }
    const Eigen::Vector3d cv = lu.solve(Eigen::Vector3d::UnitX());
    const Eigen::Vector3d cs = lu.solve(Eigen::Vector3d::UnitY()) / h;
    first[k] = lo;
    count[k] = static_cast<int>(hi - lo);
    start[k] = value_w.size();
    for (std::size_t j = lo; j < hi; ++j) {
      const double s = (t[j] - t[k]) / h;
      const Eigen::Vector3d phi(1.0, s, s * s);
      value_w.push_back(cv.dot(phi));
      slope_w.push_back(cs.dot(phi));
    }
  }
}

double LocalQuadratic::value(std::size_t k, const std::vector<double>& y) const {
  if (count[k] == 0) return kNaN;
  const double* w = value_w.data() + start[k];
  const double* v = y.data() + first[k];
  double s = 0.0;
  for (int j = 0; j < count[k]; ++j) s += w[j] * v[j];
  return s;
}

double LocalQuadratic::slope(std::size_t k, const std::vector<double>& y) const {
  if (count[k] == 0) return kNaN;
  const double* w = slope_w.data() + start[k];
  const double* v = y.data() + first[k];
  double s = 0.0;
  for (int j = 0; j < count[k]; ++j) s += w[j] * v[j];
  return s;
}

void LocalQuadratic::apply3(std::size_t k, bool slope, const std::vector<double>* const y[3], double out[3]) const {
  if (count[k] == 0) {
    out[0] = out[1] = out[2] = kNaN;
    return;
  }
  const double* w = (slope ? slope_w.data() : value_w.data()) + start[k];
  const double *a = y[0]->data() + first[k], *b = y[1]->data() + first[k], *c = y[2]->data() + first[k];
  double sa = 0.0, sb = 0.0, sc = 0.0;
  for (int j = 0; j < count[k]; ++j) sa += w[j] * a[j], sb += w[j] * b[j], sc += w[j] * c[j];
  out[0] = sa;
  out[1] = sb;
  out[2] = sc;
}

}  // namespace detail

// --- equation error ------------------------------------------------------------------------

EquationErrorReplay::EquationErrorReplay(const LogData& log, int n_rotors, const EquationErrorOptions& o)
    : n_(n_rotors), smoothing_s_(o.smoothing_s) {
  const Columns c = readColumns(log, n_rotors);
  checkPositive(log, "smoothing_s", o.smoothing_s);
  t_ = *c.t;
  const std::size_t N = t_.size();
  sg_.build(t_, o.smoothing_s, log.file, "smoothing_s");

  base_.log = log.file;
  base_.t_s = t_;
  base_.window.assign(N, -1);
  has_sf_ = c.has_sf;
  for (int a = 0; a < 3; ++a) {
    std::vector<double>& m = base_.measured[Channel::rateDot(a)];
    m.resize(N);
    for (std::size_t k = 0; k < N; ++k) m[k] = sg_.slope(k, *c.rate[a]);
    base_.predicted[Channel::rateDot(a)].assign(N, kNaN);
    if (has_sf_) {
      std::vector<double>& f = base_.measured[Channel::specificForce(a)];
      f.resize(N);
      for (std::size_t k = 0; k < N; ++k) f[k] = sg_.value(k, *c.sf[a]);
      base_.predicted[Channel::specificForce(a)].assign(N, kNaN);
    }
  }

  x_.resize(N);
  for (std::size_t k = 0; k < N; ++k) x_[k] = rowState(c, k, n_);
  for (int i = 0; i < n_; ++i) {
    w_log_[i] = *c.w[i];
    w_bridged_[i] = bridgeGaps(t_, w_log_[i]);
  }
  setTimeOffset(o.time_offset_s);
  for (std::vector<double>& w : work_) w.resize(N);
}

void EquationErrorReplay::setTimeOffset(double time_offset_s) {
  if (!std::isfinite(time_offset_s)) throw InputError(base_.log, 0, "time_offset_s", "time_offset_s must be finite");
  // The residuals must be smooth in the offset, or a latency fit's first difference reads a jump
  // as a slope: the rows without a logged speed stay the same whatever the offset, and a
  // shifted time that lands in a gap or past an end reads the bridged, end-held speeds.
  const double t_first = t_.front(), t_last = t_.back();
  for (std::size_t k = 0; k < t_.size(); ++k) {
    std::size_t j = 0;
    double f = 0.0;
    locate(t_, std::clamp(t_[k] - time_offset_s, t_first, t_last), &j, &f);
    for (int i = 0; i < n_; ++i)
      x_[k].w()[i] = std::isfinite(w_log_[i][k]) ? lerp(w_bridged_[i], j, f) : kNaN;
  }
}

void EquationErrorReplay::evaluate(const Model& m, Prediction* out, ReplayReport* report) {
  if (m.nRotors() != n_)
    throw InputError(base_.log, 0, "", "the model has " + std::to_string(m.nRotors()) +
                                           " rotors, the replay was prepared for " + std::to_string(n_));
  Model sm;
  const std::string err = sm.init(speedDriven(m.vehicle()));
  if (!err.empty()) throw InputError(base_.log, 0, "", err);
  const std::size_t N = t_.size();
  if (out->t_s.size() != N || out->log != base_.log || out->predicted.size() != base_.predicted.size()) *out = base_;

  // The rotor-acceleration torque sum_i spin_i J_r w_dot_i about z_B integrates to
  // sum_i spin_i J_r w_i: it is added to the running integral below, exactly, instead of
  // differentiating the logged speeds; the derivative itself runs with w_dot = 0 (u = w).
  const Vehicle& v = m.vehicle();
  const Eigen::Vector3d accel_gain = v.effects.on(Effect::RotorAccel)
                                         ? Eigen::Vector3d(m.inertia().inverse().col(2) * v.prop.rotor_inertia_kg_m2)
                                         : Eigen::Vector3d::Zero();
  State xd;
  Terms terms;
  Input u;
  std::vector<double>& spin_sum = work_[6];
  for (std::size_t k = 0; k < N; ++k) {
    spin_sum[k] = 0.0;
    for (int i = 0; i < n_; ++i) spin_sum[k] += v.rotors[static_cast<std::size_t>(i)].spin * x_[k].w()[i];
    if (!x_[k].x.allFinite()) {
      for (int a = 0; a < 6; ++a) work_[a][k] = kNaN;
      continue;
    }
    u.u = x_[k].w().array();
    sm.derivative(x_[k], u, &xd, has_sf_ ? &terms : nullptr);
    for (int a = 0; a < 3; ++a) {
      work_[a][k] = xd.omega_B()[a];
      work_[3 + a][k] = has_sf_ ? terms.specific_force_B[a] : kNaN;
    }
  }
  // Same bandwidth on both sides, by construction: the measured side is the local-quadratic
  // slope D[p] of the logged rate; the predicted side is the same operator D applied to the
  // running (trapezoid) integral of the model's angular acceleration, i.e. to the predicted rate
  // up to a constant, which D ignores. For a perfect model the two agree up to the trapezoid
  // error h^2/12 pdot''. A NaN row restarts the integral; windows holding it give NaN.
  for (int a = 0; a < 3; ++a) {
    std::vector<double>& f = work_[a];  // becomes its integral, in place
    double prev = f[0];
    f[0] = std::isfinite(prev) ? 0.0 : kNaN;
    for (std::size_t k = 1; k < N; ++k) {
      const double fk = f[k];
      if (!std::isfinite(fk)) f[k] = kNaN;
      else if (!std::isfinite(prev)) f[k] = 0.0;
      else
        f[k] = f[k - 1] + 0.5 * (prev + fk) * (t_[k] - t_[k - 1]) + accel_gain[a] * (spin_sum[k] - spin_sum[k - 1]);
      prev = fk;
    }
    // The logged rates went through the vehicle's rate sensor (when that effect is on).
    applySensor(v.effects, t_.data(), f.data(), N, &sensor_work_);
  }
  // One pass over the weights for the three axes (the weights are the memory traffic here).
  const std::vector<double>* integral[3] = {&work_[0], &work_[1], &work_[2]};
  const std::vector<double>* force[3] = {&work_[3], &work_[4], &work_[5]};
  std::vector<double>* pred[3];
  std::vector<double>* pred_sf[3] = {};
  for (int a = 0; a < 3; ++a) {
    pred[a] = &out->predicted.at(Channel::rateDot(a));
    if (has_sf_) pred_sf[a] = &out->predicted.at(Channel::specificForce(a));
  }
  double r[3];
  for (std::size_t k = 0; k < N; ++k) {
    sg_.apply3(k, true, integral, r);
    for (int a = 0; a < 3; ++a) (*pred[a])[k] = r[a];
    if (has_sf_) {
      // Specific force is measured directly: both sides get the same local-quadratic value.
      sg_.apply3(k, false, force, r);
      for (int a = 0; a < 3; ++a) (*pred_sf[a])[k] = r[a];
    }
  }
  if (report) {
    std::ostringstream os;
    os << "equation error (" << smoothing_s_ << " s local quadratic)";
    report->method = os.str();
    report->rows = N;
    report->samples_predicted = countFinite(out->predicted.at(Channel::rateDot(0)));
    report->windows_run = report->windows_diverged = report->windows_skipped = 0;
    report->diverged_at_s.clear();
  }
}

Prediction equationError(const Model& m, const LogData& log, const EquationErrorOptions& o, ReplayReport* report) {
  EquationErrorReplay r(log, m.nRotors(), o);
  Prediction p;
  r.evaluate(m, &p, report);
  return p;
}

// --- output error by multiple shooting -----------------------------------------------------

namespace {

// What drives the windows: the model, the anchors and the logged speeds or inputs.
class Shooter {
 public:
  Shooter(const Vehicle& v, const LogData& log, const Columns& c, const OutputErrorOptions& o)
      : v_(v), c_(c), o_(o), t_(*c.t), n_(v.n_rotors) {
    model_ = initModel(o.drive == Drive::Inputs ? v : speedDriven(v), log.file);
    if (o.drive == Drive::Inputs) {
      const char* pre = inputColumnPrefix(v.motor.input);
      for (int i = 0; i < n_; ++i) {
        u_[i] = column(log, rotorColumn(pre, i));
        if (!u_[i])
          throw InputError(log.file, 0, rotorColumn(pre, i),
                           std::string("drive 'inputs' needs the logged inputs ") + pre + "1.." + pre +
                               std::to_string(n_) + " (the vehicle's motor.input is " + toString(v.motor.input) + ")");
      }
    }
  }

  /// The logged state at row k, with the drive's rotor speeds (and PMSM currents, battery charge).
  State anchor(std::size_t k) const {
    State x = rowState(c_, k, n_);
    Input u;
    if (!driveAt(t_[k], &x, &u)) x.x.setConstant(kNaN);
    if (o_.drive == Drive::Inputs) {
      if (v_.battery.enabled && c_.vbat) {
        // Charge drawn from the logged pack voltage, taken as open-circuit (its I R_int sag
        // under load is not undone), inverting batteryOpenCircuit_V.
        const BatteryParams& b = v_.battery;
        const double soc = ((*c_.vbat)[k] / b.cells - b.cell_empty_V) / (b.cell_full_V - b.cell_empty_V);
        x.charge_C() = (b.initial_soc - soc) * b.capacity_C;
      }
      if (v_.motor.model == MotorModel::Pmsm && v_.motor.inductance_H > 0.0) {
        const double bus = v_.battery.enabled ? batteryOpenCircuit_V(v_.battery, x.charge_C()) : 0.0;
        for (int i = 0; i < n_; ++i) {
          const double V = v_.motor.input == InputKind::Duty ? u.u[i] * bus : u.u[i];
          x.i_q()[i] = pmsmCurrent_A(v_.motor, V, x.w()[i]);  // steady current
        }
      }
    }
    return x;
  }

  /// The measured-speed line of the log row interval holding log time t - offset (the first or
  /// last interval outside the log): a substep takes the line at its midpoint for all four RK4
  /// stages (rk4StepImposedSpeeds).
  SpeedLine lineAt(double t) const {
    std::size_t j = 0;
    double fr = 0.0;
    locate(t_, t - o_.time_offset_s, &j, &fr);
    SpeedLine l;
    for (int i = 0; i < n_; ++i) {
      l.w_a[i] = (*c_.w[i])[j];
      l.w_b[i] = (*c_.w[i])[j + 1];
    }
    l.t_a_s = t_[j];
    l.span_s = t_[j + 1] - t_[j];
    l.offset_s = o_.time_offset_s;
    l.tau_s = kSpeedTau_s;
    return l;
  }

  /// The logged inputs held at log time t (from the last row at or before t - offset; zero
  /// before the first row).
  Input heldInputs(double t) const {
    Input u;
    State unused;
    driveAt(t, &unused, &u);
    return u;
  }

  /// Specific force at x and log time t (for the ax, ay, az channels).
  Eigen::Vector3d specificForce(const State& x, double t) const {
    State s = x, xd;
    Input u;
    Terms terms;
    driveAt(t, &s, &u);
    model_.derivative(s, u, &xd, &terms);
    return terms.specific_force_B;
  }

  const Model& model() const { return model_; }

  bool diverged(const State& x) const {
    if (!x.x.allFinite() || x.omega_B().norm() > o_.max_body_rate_rad_s) return true;
    for (int i = 0; o_.drive == Drive::Inputs && i < n_; ++i)
      if (std::fabs(x.w()[i]) > v_.prop.max_speed_rad_s) return true;
    return false;
  }

 private:
  /// The drive at log time t (shifted by the offset): measured speeds are written into x and
  /// their stand-in command into u; logged inputs are held from the last row at or before.
  bool driveAt(double t, State* x, Input* u) const {
    const double tq = t - o_.time_offset_s;
    std::size_t j = 0;
    if (o_.drive == Drive::Inputs) {
      if (!holdRow(t_, tq, &j)) return false;
      for (int i = 0; i < n_; ++i) u->u[i] = (*u_[i])[j];
      return true;
    }
    double fr = 0.0;
    if (!locate(t_, tq, &j, &fr)) return false;
    imposeSpeeds(lineAt(t), n_, t, x, u);
    return true;
  }

  const Vehicle& v_;
  const Columns& c_;
  const OutputErrorOptions& o_;
  const std::vector<double>& t_;
  int n_;
  Model model_;
  const std::vector<double>* u_[kMaxRotors] = {};
};

// Stage 1: the options a replay needs in range (the message names the option).
void checkOutputErrorOptions(const LogData& log, const OutputErrorOptions& o) {
  checkPositive(log, "window_s", o.window_s);
  checkPositive(log, "dt_s", o.dt_s, 0.05);
  checkPositive(log, "max_body_rate_rad_s", o.max_body_rate_rad_s);
  if (!std::isfinite(o.time_offset_s))
    throw InputError(log.file, 0, "time_offset_s", "time_offset_s must be finite");
}

// Stage 2: the prediction's measured columns (rates, attitude, driven speeds, vz, specific
// force) copied from the log, and a NaN predicted column beside each.
Prediction measuredColumns(const LogData& log, const Columns& c, const OutputErrorOptions& o, int n) {
  const std::vector<double>& t = *c.t;
  const std::size_t N = t.size();
  Prediction P;
  P.log = log.file;
  P.t_s = t;
  P.window.assign(N, -1);
  const bool attitude = c.has_quat || c.has_euler;
  const bool vz = c.vel[2] != nullptr;
  for (int a = 0; a < 3; ++a) P.measured[Channel::rate(a)] = *c.rate[a];
  if (attitude)
    for (int a = 0; a < 3; ++a) {
      std::vector<double>& m = P.measured[Channel::angle(a)];
      if (c.euler[a]) m = *c.euler[a];
      else if (c.has_quat) {
        m.resize(N);
        for (std::size_t k = 0; k < N; ++k) m[k] = quatToEuler321(rowState(c, k, n).q_WB())[a];
      } else m.assign(N, kNaN);  // psi not logged beside phi, theta
    }
  if (o.drive == Drive::Inputs)
    for (int i = 0; i < n; ++i) P.measured[Channel::rotorSpeed(i)] = *c.w[i];
  if (vz) P.measured[Channel::downVelocity()] = *c.vel[2];
  if (c.has_sf)
    for (int a = 0; a < 3; ++a) P.measured[Channel::specificForce(a)] = *c.sf[a];
  for (const auto& [name, m] : P.measured) P.predicted[name].assign(N, kNaN);
  return P;
}

// Stage 3: the predicted columns, resolved once (no lookup per row), and the writer of one
// predicted row from a state.
struct Recorder {
  Recorder(Prediction& P, const Columns& c_, const Shooter& sh_, const OutputErrorOptions& o, int n_)
      : c(c_), sh(sh_), t(*c_.t), n(n_), attitude(c_.has_quat || c_.has_euler) {
    const bool vz = c.vel[2] != nullptr;
    pvz = vz ? &P.predicted.at(Channel::downVelocity()) : nullptr;
    for (int a = 0; a < 3; ++a) {
      pr[a] = &P.predicted.at(Channel::rate(a));
      if (attitude) pe[a] = &P.predicted.at(Channel::angle(a));
      if (c.has_sf) psf[a] = &P.predicted.at(Channel::specificForce(a));
    }
    for (int i = 0; i < n && o.drive == Drive::Inputs; ++i) pw[i] = &P.predicted.at(Channel::rotorSpeed(i));
    psi_measured = attitude ? &P.measured.at(Channel::angle(2)) : nullptr;
  }

  void operator()(std::size_t k, const State& x) const {
    for (int a = 0; a < 3; ++a) (*pr[a])[k] = x.omega_B()[a];
    if (attitude) {
      const Eigen::Vector3d e = quatToEuler321(x.q_WB());
      for (int a = 0; a < 3; ++a) (*pe[a])[k] = e[a];
      // psi wraps at +-pi: take the turn nearest the measured heading.
      const double psi_m = (*psi_measured)[k];
      if (std::isfinite(psi_m)) (*pe[2])[k] = e[2] + 2.0 * kPi * std::round((psi_m - e[2]) / (2.0 * kPi));
    }
    for (int i = 0; pw[0] && i < n; ++i) (*pw[i])[k] = x.w()[i];
    if (pvz) (*pvz)[k] = x.v_W()[2];
    if (c.has_sf) {
      const Eigen::Vector3d f = sh.specificForce(x, t[k]);
      for (int a = 0; a < 3; ++a) (*psf[a])[k] = f[a];
    }
  }

  const Columns& c;
  const Shooter& sh;
  const std::vector<double>& t;
  int n;
  bool attitude;
  std::vector<double>* pr[3] = {};
  std::vector<double>* pe[3] = {};
  std::vector<double>* pw[kMaxRotors] = {};
  std::vector<double>* psf[3] = {};
  std::vector<double>* pvz = nullptr;
  const std::vector<double>* psi_measured = nullptr;
};

// What one window needs besides its rows: the shooter, the row writer, the sensor effects.
struct WindowContext {
  const Vehicle& v;
  const OutputErrorOptions& o;
  const Shooter& sh;
  const Recorder& record;
  const std::vector<double>& t;
};

// Stage 4: every window at once, each window one vehicle of a batch (core/batch): the windows
// are independent short simulations. Window i anchors on the logged state at its first row k0
// and advances row by row in RK4 substeps of at most dt_s that land on every row (substep s of
// row interval j from t_j + s h); row r of all windows is stepped together, each window with its
// own substep size and drive, until its rows end or it diverges (cut off at that row). Then the
// sensor model on each window's predicted rates.
void runWindows(const WindowContext& w, const std::vector<std::pair<std::size_t, std::size_t>>& rows, Prediction& P,
                ReplayReport& rep) {
  const std::vector<double>& t = w.t;
  struct Window {
    std::size_t k0, k, last;  // rows k0 .. k-1; last row predicted
    bool live;
  };
  std::vector<Window> wins;
  std::vector<State> anchors;
  for (const auto& [k0, k] : rows) {
    const State x = w.sh.anchor(k0);
    if (!x.x.allFinite()) {
      ++rep.windows_skipped;
      continue;
    }
    std::fill(P.window.begin() + static_cast<long>(k0), P.window.begin() + static_cast<long>(k), rep.windows_run++);
    w.record(k0, x);
    wins.push_back({k0, k, k0, true});
    anchors.push_back(x);
  }
  if (wins.empty()) return;
  const int W = static_cast<int>(wins.size());
  batch::BatchSim sim;
  batch::BatchOptions bo;
  bo.dt_s = w.o.dt_s;
  bo.threads = 1;  // per-substep calls: too short to hand to a second thread
  bo.trim = false;
  bo.vectorise = w.o.vectorise;
  bo.max_body_rate_rad_s = w.o.max_body_rate_rad_s;
  const std::string err = sim.init(w.sh.model().vehicle(), W, bo);
  if (!err.empty()) throw std::runtime_error("output error replay: " + err);
  for (int i = 0; i < W; ++i) sim.setStateOf(i, anchors[static_cast<std::size_t>(i)]);
  rep.windows_vectorised = sim.vectorisedCount();

  const bool speeds = w.o.drive == Drive::MeasuredSpeeds;
  std::vector<double> t_s(static_cast<std::size_t>(W)), h_s(t_s.size()), h_row(t_s.size());
  std::vector<int> sub(t_s.size());
  std::vector<double> u(speeds ? 0 : t_s.size() * kMaxRotors);
  std::vector<SpeedLine> lines(speeds ? t_s.size() : 0);
  batch::EachStep e;
  e.t_s = t_s.data();
  e.h_s = h_s.data();
  if (speeds) e.lines = lines.data();
  else e.u = u.data(), e.row_stride = kMaxRotors;
  for (std::size_t r = 0;; ++r) {
    int max_sub = 0;
    for (std::size_t i = 0; i < wins.size(); ++i) {
      Window& win = wins[i];
      if (win.live && win.k0 + r + 1 >= win.k) win.live = false;  // its rows are done
      sub[i] = 0;
      if (!win.live) continue;
      const std::size_t j = win.k0 + r;
      const double span = t[j + 1] - t[j];
      sub[i] = std::max(1, static_cast<int>(std::ceil(span / w.o.dt_s - 1e-9)));
      h_row[i] = span / sub[i];
      max_sub = std::max(max_sub, sub[i]);
    }
    if (max_sub == 0) break;
    for (int s = 0; s < max_sub; ++s) {
      for (std::size_t i = 0; i < wins.size(); ++i) {
        h_s[i] = s < sub[i] ? h_row[i] : 0.0;
        if (!(h_s[i] > 0.0)) continue;
        t_s[i] = t[wins[i].k0 + r] + s * h_row[i];
        if (speeds) lines[i] = w.sh.lineAt(t_s[i] + 0.5 * h_s[i]);
        else {
          const Input ui = w.sh.heldInputs(t_s[i]);
          for (int q = 0; q < kMaxRotors; ++q) u[i * kMaxRotors + static_cast<std::size_t>(q)] = ui.u[q];
        }
      }
      sim.stepEach(e);
    }
    for (std::size_t i = 0; i < wins.size(); ++i) {
      Window& win = wins[i];
      if (!win.live) continue;
      const std::size_t j = win.k0 + r;
      const State x = sim.stateOf(static_cast<int>(i));
      if (sim.diverged(static_cast<int>(i)) || w.sh.diverged(x)) {
        ++rep.windows_diverged;
        rep.diverged_at_s.push_back(t[j + 1]);
        win.live = false;
        continue;
      }
      w.record(j + 1, x);
      win.last = j + 1;
    }
  }
  std::sort(rep.diverged_at_s.begin(), rep.diverged_at_s.end());  // log order (the windows do not overlap)
  std::vector<double> sensor_work;
  for (const Window& win : wins)
    for (int a = 0; a < 3; ++a)
      applySensor(w.v.effects, t.data() + win.k0, w.record.pr[a]->data() + win.k0, win.last + 1 - win.k0, &sensor_work);
}

// Stage 5: the rows whose drive (at t - offset) lies inside the log, cut into windows of window_s.
std::vector<std::pair<std::size_t, std::size_t>> windowRows(const std::vector<double>& t, const OutputErrorOptions& o) {
  const std::size_t N = t.size();
  std::size_t k = 0, k_end = N;
  while (k < N && t[k] - o.time_offset_s < t.front() - kTimeEps_s) ++k;
  while (k_end > k && t[k_end - 1] - o.time_offset_s > t.back() + kTimeEps_s) --k_end;
  std::vector<std::pair<std::size_t, std::size_t>> rows;
  while (k < k_end) {
    const std::size_t k0 = k;
    while (k < k_end && t[k] < t[k0] + o.window_s - kTimeEps_s) ++k;
    rows.emplace_back(k0, k);
  }
  return rows;
}

}  // namespace

Prediction outputError(const Vehicle& v, const LogData& log, const OutputErrorOptions& o, ReplayReport* report) {
  const Columns c = readColumns(log, v.n_rotors);
  checkOutputErrorOptions(log, o);
  const Shooter sh(v, log, c, o);
  const std::vector<double>& t = *c.t;
  const std::size_t N = t.size();
  const int n = v.n_rotors;

  Prediction P = measuredColumns(log, c, o, n);
  const Recorder record(P, c, sh, o, n);

  ReplayReport rep;
  std::ostringstream method;
  method << "output error, " << toString(o.drive) << ", " << o.window_s << " s windows, RK4 dt " << o.dt_s << " s";
  rep.method = method.str();
  rep.rows = N;
  runWindows(WindowContext{v, o, sh, record, t}, windowRows(t, o), P, rep);
  rep.samples_predicted = countFinite(*record.pr[0]);
  if (report) *report = rep;
  return P;
}

}  // namespace rb::diag
