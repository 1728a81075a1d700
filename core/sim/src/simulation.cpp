#include "rotorbench/sim/simulation.hpp"

#include <cmath>
#include <limits>
#include <sstream>

namespace rb {

std::string Simulation::init(const Vehicle& v, const Maneuver& m, const RunOptions& o) {
  if (!(o.dt_s > 0.0) || !std::isfinite(o.dt_s)) return "dt must be > 0 s";
  if (o.dt_s > 0.05) return "dt must be <= 0.05 s";
  if (!(o.log_rate_Hz > 0.0)) return "log rate must be > 0 Hz";
  std::string err = validate(v);
  if (!err.empty()) return err;
  err = model_.init(v);
  if (!err.empty()) return err;
  err = checkCompatible(m, v);
  if (!err.empty()) return err;
  man_ = m;
  opt_ = o;
  trim_ = trim(model_, m.climb_rate_m_s, m.initial_altitude_m);
  if (!trim_.ok) return "cannot trim " + v.name + " for " + m.name + ": " + trim_.reason;
  x_ = trim_.state;
  u_.u = trim_.u;
  last_battery_V_ = trim_.battery_V;
  t_ = 0.0;
  t_end_ = o.duration_s > 0.0 ? o.duration_s : m.duration_s;
  steps_ = 0;
  saturated_steps_ = 0;
  finished_ = diverged_ = false;
  reason_.clear();
  dp_ = Dopri5Stats{};
  for (int a = 0; a < 4; ++a) axis_sign_[static_cast<std::size_t>(a)] = axisSigns(v, a);
  ctrl_.init(v);
  ctrl_every_ = std::max<long>(1, std::lround(1.0 / (v.controller.rate_hz * o.dt_s)));
  sp_ = Setpoint{};
  sp_.altitude_m = m.initial_altitude_m;
  // Sensor model: delay line of latency/dt samples, first-order low-pass.
  const EffectParams& e = v.effects;
  const std::size_t delay = e.on(Effect::Sensor) ? static_cast<std::size_t>(std::lround(e.sensor_latency_s / o.dt_s)) : 0;
  delay_line_.assign(delay + 1, Eigen::Vector3d::Zero());
  delay_head_ = 0;
  lpf_alpha_ = 1.0;
  if (e.on(Effect::Sensor) && e.sensor_cutoff_Hz > 0.0) {
    const double tau = 1.0 / (2.0 * kPi * e.sensor_cutoff_Hz);
    lpf_alpha_ = o.dt_s / (tau + o.dt_s);
  }
  gyro_meas_ = x_.omega_B();
  mode_ = InputMode::Maneuver;
  computeInput();
  return "";
}

void Simulation::setManualInputs(const RotorArray& u) {
  manual_u_ = u;
  mode_ = InputMode::Manual;
  u_.u = u;
}

std::string Simulation::setAssistedSetpoint(const Setpoint& sp) {
  if (!model_.vehicle().controller.configured)
    return model_.vehicle().name + " has no [controller] table: assisted mode needs its gains";
  if (mode_ != InputMode::Assisted) ctrl_.reset();
  assisted_sp_ = sp;
  mode_ = InputMode::Assisted;
  return "";
}

std::string Simulation::setState(const State& x) {
  if (!x.x.allFinite()) return "state is not finite";
  if (std::fabs(x.q_WB().norm() - 1.0) > 1e-6) return "q_WB is not a unit quaternion";
  x_ = x;
  x_prev_ = x;
  gyro_meas_ = x_.omega_B();
  for (Eigen::Vector3d& d : delay_line_) d = gyro_meas_;
  return "";
}

void Simulation::useManeuverInputs() {
  if (mode_ == InputMode::Assisted) ctrl_.reset();
  mode_ = InputMode::Maneuver;
  computeInput();
}

void Simulation::computeInput() {
  const Vehicle& v = model_.vehicle();
  const int n = v.n_rotors;
  if (mode_ == InputMode::Manual) {
    u_.u = manual_u_;
    return;
  }
  if (mode_ == InputMode::Assisted) {
    if (steps_ % ctrl_every_ == 0) runController(assisted_sp_);
    return;
  }
  if (man_.mode == ManeuverMode::OpenLoop) {
    const Channel axes[4] = {Channel::Collective, Channel::Roll, Channel::Pitch, Channel::Yaw};
    for (int i = 0; i < n; ++i) u_.u[i] = trim_.u[i];
    for (const Segment& g : man_.segments) {
      const double s = g.value(t_);
      if (s == 0.0) continue;
      for (int i = 0; i < n; ++i) {
        double k = 0.0;
        if (g.channel == Channel::Motor) k = (i == g.motor_index) ? 1.0 : 0.0;
        else
          for (int a = 0; a < 4; ++a)
            if (g.channel == axes[a]) k = axis_sign_[static_cast<std::size_t>(a)][i];
        const double scale = g.amp == Segment::Amp::PercentOfTrim ? trim_.u[i] / 100.0 : 1.0;
        u_.u[i] += k * s * scale;
      }
    }
    return;
  }
  if (steps_ % ctrl_every_ != 0) return;  // zero-order hold between controller updates
  const double tc = t_;
  sp_.euler_rad = Eigen::Vector3d(man_.offset(Channel::RollAngle, tc), man_.offset(Channel::PitchAngle, tc),
                                  man_.offset(Channel::YawAngle, tc));
  const Channel rate_ch[3] = {Channel::RollRate, Channel::PitchRate, Channel::YawRate};
  for (int a = 0; a < 3; ++a) {
    sp_.rate_mode[a] = man_.drives(rate_ch[a]) ? 1 : 0;
    sp_.rate_rad_s[a] = man_.offset(rate_ch[a], tc);
  }
  sp_.climb_rate_m_s = man_.climb_rate_m_s + man_.offset(Channel::ClimbRate, tc);
  sp_.hold_altitude = !man_.drives(Channel::ClimbRate) && man_.climb_rate_m_s == 0.0;
  sp_.altitude_m = man_.initial_altitude_m + man_.offset(Channel::Altitude, tc);
  runController(sp_);
}

void Simulation::runController(const Setpoint& sp) {
  const Vehicle& v = model_.vehicle();
  const int n = v.n_rotors;
  sp_ = sp;
  const Eigen::Vector3d euler = quatToEuler321(x_.q_WB());
  bool sat = false;
  const Eigen::Array<double, kMaxRotors, 1> T =
      ctrl_.update(sp, euler, gyro_meas_, -x_.v_W()[2], -x_.p_W()[2], ctrl_every_ * opt_.dt_s, &sat);
  // The controller knows its actuators: a command beyond an input's range is held at the limit
  // and reported as saturation (open-loop inputs outside the range stop the run instead).
  double lo, hi;
  model_.inputRange(&lo, &hi);
  for (int i = 0; i < n; ++i) {
    const double u = model_.inputForSpeed(std::sqrt(T[i] / v.prop.kT_N_s2), -x_.v_W()[2], last_battery_V_);
    u_.u[i] = std::fmin(hi, std::fmax(lo, u));
    sat = sat || u_.u[i] != u;
  }
  if (sat) saturated_steps_ += ctrl_every_;
}

void Simulation::updateSensor() {
  const std::size_t L = delay_line_.size();
  delay_line_[delay_head_] = x_.omega_B();
  delay_head_ = (delay_head_ + 1) % L;
  const Eigen::Vector3d& delayed = delay_line_[delay_head_];  // oldest sample
  gyro_meas_ += lpf_alpha_ * (delayed - gyro_meas_);
}

namespace {

// The message is formatted only when a check fails: an ostringstream on every step (its locale
// set-up) costs more than the step it checks.
template <class... Parts>
std::string formatted(const Parts&... parts) {
  std::ostringstream os;
  os.precision(4);
  (os << ... << parts);
  return os.str();
}

}  // namespace

bool stateWithinLimits(const Model& model, const State& x, double t_s, double max_body_rate_rad_s, std::string* why) {
  const Vehicle& v = model.vehicle();
  if (x.omega_B().norm() > max_body_rate_rad_s) {
    *why = formatted("body rate ", x.omega_B().norm(), " rad/s exceeds ", max_body_rate_rad_s, " rad/s at t = ", t_s,
                     " s (tumbling: check inputs, inertia and dt)");
    return false;
  }
  if (!v.effects.on(Effect::Gimbal) && x.p_W()[2] > 0.0) {
    *why = formatted("hit the ground at t = ", t_s, " s, vertical speed ", x.v_W()[2], " m/s");
    return false;
  }
  if (x.v_W().norm() > 300.0) {
    *why = formatted("speed ", x.v_W().norm(), " m/s exceeds 300 m/s at t = ", t_s, " s");
    return false;
  }
  for (int i = 0; i < v.n_rotors; ++i)
    if (std::fabs(x.w()[i]) > v.prop.max_speed_rad_s) {
      *why = formatted("rotor ", i + 1, " speed ", x.w()[i], " rad/s exceeds propeller.max_speed ", v.prop.max_speed_rad_s,
                       " rad/s at t = ", t_s, " s");
      return false;
    }
  return true;
}

bool inputsWithinRange(const Model& model, const RotorArray& u, double t_s, std::string* why) {
  const Vehicle& v = model.vehicle();
  double lo, hi;
  model.inputRange(&lo, &hi);
  for (int i = 0; i < v.n_rotors; ++i)
    if (!std::isfinite(u[i]) || u[i] < lo || u[i] > hi) {
      std::ostringstream os;
      os << "motor " << i + 1 << " input " << u[i] << " (" << toString(v.motor.input) << ") is outside its range [" << lo
         << ", " << hi << "] at t = " << t_s << " s";
      *why = os.str();
      return false;
    }
  return true;
}

bool Simulation::checkState() {
  const Vehicle& v = model_.vehicle();
  if (!x_.x.allFinite()) {
    Terms terms;
    State xd;
    model_.derivative(x_prev_, u_, &xd, &terms);
    const double t_bad = t_;
    // Keep the last finite state, so that what is logged and shown is never NaN.
    x_ = x_prev_;
    --steps_;
    t_ = steps_ * opt_.dt_s;
    diverged_ = true;
    reason_ = v.battery.enabled && !std::isfinite(terms.battery_V)
                  ? formatted("battery cannot deliver the demanded power at t = ", t_bad, " s (more than Voc^2 / 4 R_int)")
                  : formatted("state became NaN/Inf at t = ", t_bad, " s");
    return false;
  }
  if (stateWithinLimits(model_, x_, t_, opt_.max_body_rate_rad_s, &reason_)) return true;
  diverged_ = true;
  return false;
}

bool Simulation::step() {
  if (finished_ || diverged_) return false;
  // Input limits are checked, not clamped: an input outside the motor's range stops the run.
  if (!inputsWithinRange(model_, u_.u, t_, &reason_)) {
    diverged_ = true;
    return false;
  }
  x_prev_ = x_;
  integrate(opt_.integrator, model_, &x_, u_, opt_.dt_s, &dp_);
  if (dp_.failed) {
    diverged_ = true;
    reason_ = "adaptive integrator failed (step size underflow) at t = " + std::to_string(t_) + " s";
    return false;
  }
  ++steps_;
  t_ = steps_ * opt_.dt_s;
  if (!checkState()) return false;
  updateSensor();
  if (t_ >= t_end_ - 0.5 * opt_.dt_s) {
    finished_ = true;
    return false;
  }
  computeInput();
  return true;
}

LogRow Simulation::sample(Terms* terms_out) const {
  Terms terms;
  State xd;
  model_.derivative(x_, u_, &xd, &terms);
  LogRow r;
  r.t_s = t_;
  r.u = u_.u;
  r.w_rad_s = x_.w().array();
  r.thrust_N = terms.thrust_N;
  r.q_WB = x_.q_WB();
  r.euler_rad = quatToEuler321(x_.q_WB());
  r.omega_B_rad_s = gyro_meas_;
  r.p_W_m = x_.p_W();
  r.v_W_m_s = x_.v_W();
  r.specific_force_B = terms.specific_force_B;
  r.vbat_V = terms.battery_V;
  r.has_setpoint = mode_ == InputMode::Assisted || (mode_ == InputMode::Maneuver && man_.mode == ManeuverMode::ClosedLoop);
  r.euler_sp_rad = sp_.euler_rad;
  r.rate_sp_rad_s = ctrl_.lastRateSetpoint();
  if (terms_out) *terms_out = terms;
  return r;
}

std::vector<ChannelMetrics> maneuverMetrics(const Maneuver& man, const std::vector<double>& ts,
                                            const std::array<std::vector<double>, 6>& ys) {
  std::vector<ChannelMetrics> out;
  const Channel chans[6] = {Channel::RollAngle, Channel::PitchAngle, Channel::YawAngle,
                            Channel::RollRate,  Channel::PitchRate,  Channel::YawRate};
  for (const Segment& g : man.segments) {
    for (int c = 0; c < 6; ++c) {
      if (g.channel != chans[c] || g.shape == Shape::Chirp) continue;
      const double t1 = g.shape == Shape::Doublet ? 0.5 * (g.t_start_s + g.t_end_s) : g.t_end_s;
      std::vector<double> tt, yy;
      for (std::size_t k = 0; k < ts.size(); ++k)
        if (ts[k] >= g.t_start_s && ts[k] < t1) {
          tt.push_back(ts[k]);
          yy.push_back(ys[static_cast<std::size_t>(c)][k]);
        }
      ChannelMetrics cm;
      cm.channel = toString(g.channel);
      cm.start_s = g.t_start_s;
      cm.target = man.offset(g.channel, g.t_start_s + 1e-9);
      cm.metrics = stepMetrics(tt, yy, cm.target);
      out.push_back(cm);
    }
  }
  return out;
}

RunSummary runSimulation(Simulation* sim, LogCsvWriter* log, const std::function<void()>& before_step) {
  LogSink sink;
  if (log) sink = [log](const LogRow& r) { log->write(r); };
  const RunSummary s = runSimulationRows(sim, sink, before_step);
  if (log) log->flush();
  return s;
}

RunSummary runSimulationRows(Simulation* sim, const LogSink& sink, const std::function<void()>& before_step) {
  RunSummary s;
  const Vehicle& v = sim->model().vehicle();
  const long every = std::max<long>(1, std::lround(1.0 / (sim->options().log_rate_Hz * sim->options().dt_s)));
  const Maneuver& man = sim->maneuver();
  std::vector<double> ts;
  std::array<std::vector<double>, 6> ys;
  const long expect = static_cast<long>(man.duration_s * sim->options().log_rate_Hz) + 2;
  ts.reserve(static_cast<std::size_t>(expect));
  for (std::vector<double>& y : ys) y.reserve(static_cast<std::size_t>(expect));
  s.w_min_rad_s = 1e300;
  s.w_max_rad_s = -1e300;
  const auto record = [&](const LogRow& r) {
    if (sink) sink(r);
    ++s.rows;
    for (int a = 0; a < 3; ++a) {
      s.peak_euler_rad[a] = std::fmax(s.peak_euler_rad[a], std::fabs(r.euler_rad[a]));
      s.peak_rate_rad_s[a] = std::fmax(s.peak_rate_rad_s[a], std::fabs(r.omega_B_rad_s[a]));
    }
    for (int i = 0; i < v.n_rotors; ++i) {
      s.w_min_rad_s = std::fmin(s.w_min_rad_s, r.w_rad_s[i]);
      s.w_max_rad_s = std::fmax(s.w_max_rad_s, r.w_rad_s[i]);
    }
    ts.push_back(r.t_s);
    for (int a = 0; a < 3; ++a) {
      ys[a].push_back(r.euler_rad[a]);
      ys[3 + a].push_back(r.omega_B_rad_s[a]);
    }
  };
  record(sim->sample());
  while (true) {
    if (before_step) before_step();
    if (!sim->step()) break;
    if (sim->steps() % every == 0) record(sim->sample());
  }
  record(sim->sample());  // the final state (end of run or last good state) is always logged
  s.diverged = sim->diverged();
  s.reason = sim->reason();
  s.t_end_s = sim->time();
  s.steps = sim->steps();
  s.saturation_steps = sim->saturationSteps();
  s.climb_rate_end_m_s = -sim->state().v_W()[2];
  s.metrics = maneuverMetrics(man, ts, ys);
  return s;
}


LogData inputSpan(const LogData& log, InputKind k, int n_rotors, std::size_t* dropped) {
  const std::string fam = std::string(inputColumnPrefix(k));
  const auto complete = [&](std::size_t r) {
    for (int i = 1; i <= n_rotors; ++i) {
      const std::string c = fam + std::to_string(i);
      if (!log.has(c) || std::isnan(log.col(c)[r])) return false;
    }
    return true;
  };
  std::size_t a = 0, b = log.rows;
  while (a < b && !complete(a)) ++a;
  while (b > a && !complete(b - 1)) --b;
  if (dropped) *dropped = log.rows - (b - a);
  if (a == 0 && b == log.rows) return log;
  LogData out;
  out.file = log.file;
  out.meta = log.meta;
  out.columns = log.columns;
  out.ignored_columns = log.ignored_columns;
  out.rows = b - a;
  for (const auto& [name, v] : log.data) out.data[name].assign(v.begin() + static_cast<long>(a), v.begin() + static_cast<long>(b));
  return out;
}

std::string startReplay(Simulation* sim, const Vehicle& v, const LogData& log, const RunOptions& o) {
  const std::string fam = std::string(inputColumnPrefix(v.motor.input));
  if (log.rows < 2) return log.file + ": fewer than 2 rows: nothing to replay";
  for (int i = 1; i <= v.n_rotors; ++i) {
    const std::string c = fam + std::to_string(i);
    if (!log.has(c))
      return log.file + ": " + c + ": missing: replaying on " + v.name + " (" + toString(v.motor.input) + " input) needs " +
             fam + "1.." + fam + std::to_string(v.n_rotors);
    const std::vector<double>& x = log.col(c);
    for (std::size_t k = 0; k < log.rows; ++k)
      if (std::isnan(x[k])) return log.file + ": row " + std::to_string(k + 1) + ": " + c + ": empty input cell: cannot replay";
  }
  const std::vector<double>& t = log.col("t");
  Maneuver m;
  m.name = "replay";
  m.description = "open-loop replay of " + log.file;
  m.duration_s = t.back() - t.front();
  m.initial_altitude_m = 10.0;
  std::string err = sim->init(v, m, o);
  if (!err.empty()) return err;
  State x = sim->state();
  const auto at0 = [&](const char* c) { return log.has(c) ? log.col(c)[0] : std::numeric_limits<double>::quiet_NaN(); };
  const Quat4 q(at0("qw"), at0("qx"), at0("qy"), at0("qz"));
  const Eigen::Vector3d eul(at0("phi"), at0("theta"), at0("psi"));
  if (q.allFinite()) x.q_WB() = q.normalized();
  else if (eul.allFinite()) x.q_WB() = euler321ToQuat(eul);
  const Eigen::Vector3d w(at0("p"), at0("q"), at0("r"));
  if (w.allFinite()) x.omega_B() = w;
  const Eigen::Vector3d vel(at0("vx"), at0("vy"), at0("vz"));
  if (vel.allFinite()) x.v_W() = vel;
  for (int i = 0; i < v.n_rotors; ++i) {
    const double wi = at0(("w" + std::to_string(i + 1)).c_str());
    if (std::isfinite(wi)) x.w()[i] = wi;
  }
  err = sim->setState(x);
  if (!err.empty()) return log.file + ": first row: " + err;
  return "";
}

RunSummary runReplay(Simulation* sim, const LogData& log, LogCsvWriter* out) {
  LogSink sink;
  if (out) sink = [out](const LogRow& r) { out->write(r); };
  const RunSummary s = runReplayRows(sim, log, sink);
  if (out) out->flush();
  return s;
}

RunSummary runReplayRows(Simulation* sim, const LogData& log, const LogSink& sink) {
  const std::string fam = std::string(inputColumnPrefix(sim->model().vehicle().motor.input));
  const int n = sim->model().nRotors();
  std::array<const std::vector<double>*, kMaxRotors> cols{};
  for (int i = 0; i < n; ++i) cols[static_cast<std::size_t>(i)] = &log.col(fam + std::to_string(i + 1));
  const std::vector<double>& t = log.col("t");
  std::size_t k = 0;
  bool first = true;
  RotorArray u = RotorArray::Zero();
  return runSimulationRows(sim, sink, [&] {
    // Zero-order hold: the row whose time has been reached (log time relative to its first row).
    const double tl = t.front() + sim->time();
    bool moved = first;
    while (k + 1 < t.size() && t[k + 1] <= tl + 1e-12) ++k, moved = true;
    if (!moved) return;
    first = false;
    for (int i = 0; i < n; ++i) u[i] = (*cols[static_cast<std::size_t>(i)])[k];
    sim->setManualInputs(u);
  });
}

}  // namespace rb
