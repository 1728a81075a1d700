// simulate (a maneuver preset, or per-rotor inputs held zero-order) and trim, with the log kept in
// memory as the columns `rotorbench run --out` writes.
#include <pybind11/stl.h>

#include "bindings.hpp"

#include <cmath>
#include <stdexcept>

#include "rotorbench/io/input_error.hpp"
#include "rotorbench/sim/simulation.hpp"

namespace rbpy {

namespace {

/// Log CSV v1 columns in memory: the names and order of LogCsvWriter (rb::logCsvColumns), every
/// value a double.
class ColumnLog {
 public:
  void open(int n, rb::InputKind input, bool closed_loop, long expected_rows) {
    n_ = n;
    with_u_ = input != rb::InputKind::Thrust;  // thrust commands are the T columns themselves
    closed_loop_ = closed_loop;
    names_ = rb::logCsvColumns(n, input, closed_loop);
    cols_.assign(names_.size(), {});
    for (std::vector<double>& c : cols_) c.reserve(static_cast<std::size_t>(std::max(0L, expected_rows)));
  }

  void add(const rb::LogRow& r) {
    std::size_t k = 0;
    const auto put = [&](double x) { cols_[k++].push_back(x); };
    put(r.t_s);
    if (with_u_)
      for (int i = 0; i < n_; ++i) put(r.u[i]);
    for (int i = 0; i < n_; ++i) put(r.w_rad_s[i]);
    for (int i = 0; i < n_; ++i) put(r.thrust_N[i]);
    for (int i = 0; i < 4; ++i) put(r.q_WB[i]);
    for (const Eigen::Vector3d* v : {&r.euler_rad, &r.omega_B_rad_s, &r.p_W_m, &r.v_W_m_s, &r.specific_force_B})
      for (int i = 0; i < 3; ++i) put((*v)[i]);
    put(r.vbat_V);
    if (closed_loop_) {
      for (int i = 0; i < 3; ++i) put(r.euler_sp_rad[i]);
      for (int i = 0; i < 3; ++i) put(r.rate_sp_rad_s[i]);
    }
  }

  py::dict toDict() const {
    py::dict d;
    for (std::size_t c = 0; c < names_.size(); ++c) d[py::str(names_[c])] = toArray(cols_[c]);
    return d;
  }

 private:
  int n_ = 0;
  bool with_u_ = true, closed_loop_ = false;
  std::vector<std::string> names_;
  std::vector<std::vector<double>> cols_;
};

/// The checks and messages of `rotorbench run`'s --dt, --integrator, --duration, --log-rate.
rb::RunOptions runOptions(double dt, const std::string& integrator, double duration, double log_rate) {
  rb::RunOptions r;
  if (!(dt > 0.0) || !std::isfinite(dt)) throw rb::InputError("--dt", 0, "", "must be > 0 s");
  r.dt_s = dt;
  if (!rb::integratorFromString(integrator, &r.integrator))
    throw rb::InputError("--integrator", 0, integrator, "unknown (rk4, euler, dopri5)");
  if (duration < 0.0) throw rb::InputError("--duration", 0, "", "must be >= 0 s");
  r.duration_s = duration;
  if (!(log_rate > 0.0)) throw rb::InputError("--log-rate", 0, "", "must be > 0 Hz");
  r.log_rate_Hz = log_rate;
  return r;
}

/// The sink that keeps a run's rows in `log`.
rb::LogSink keepIn(ColumnLog* log) {
  return [log](const rb::LogRow& row) { log->add(row); };
}

struct RunOut {
  ColumnLog log;
  rb::RunSummary s;
  rb::TrimResult trim;
  std::string maneuver, mode;
  rb::RunOptions o;
  int n = 0;
};

py::array_t<double> rotorValues(const rb::RotorArray& a, int n) {
  return toArray(std::vector<double>(a.data(), a.data() + n));
}

py::dict trimDict(const rb::TrimResult& t, int n) {
  py::dict d;
  d["w_rad_s"] = rotorValues(t.w_rad_s, n);
  d["u"] = rotorValues(t.u, n);
  d["thrust_N"] = rotorValues(t.thrust_N, n);
  d["battery_V"] = t.battery_V;
  d["residual"] = t.residual;
  d["iterations"] = t.iterations;
  d["note"] = t.note;
  return d;
}

py::dict result(const RunOut& r, const PyVehicle& pv) {
  const rb::RunSummary& s = r.s;
  py::dict sum;
  sum["vehicle"] = pv.v.name;
  sum["maneuver"] = r.maneuver;
  sum["mode"] = r.mode;
  sum["dt_s"] = r.o.dt_s;
  sum["integrator"] = std::string(rb::toString(r.o.integrator));
  sum["diverged"] = s.diverged;
  sum["reason"] = s.reason;
  sum["steps"] = s.steps;
  sum["rows"] = s.rows;
  sum["t_end_s"] = s.t_end_s;
  sum["peak_euler_rad"] = vector3ToArray(s.peak_euler_rad);
  sum["peak_rate_rad_s"] = vector3ToArray(s.peak_rate_rad_s);
  sum["w_min_rad_s"] = s.w_min_rad_s;
  sum["w_max_rad_s"] = s.w_max_rad_s;
  sum["climb_rate_end_m_s"] = s.climb_rate_end_m_s;
  sum["saturation_s"] = static_cast<double>(s.saturation_steps) * r.o.dt_s;
  py::list metrics;
  for (const rb::ChannelMetrics& c : s.metrics) {
    py::dict m;
    m["channel"] = c.channel;
    m["start_s"] = c.start_s;
    m["target"] = c.target;
    m["rise_time_s"] = c.metrics.rise_time_s;
    m["overshoot_pct"] = c.metrics.overshoot_pct;
    m["settling_time_s"] = c.metrics.settling_time_s;
    m["ise"] = c.metrics.ise;
    m["iae"] = c.metrics.iae;
    m["itae"] = c.metrics.itae;
    m["itse"] = c.metrics.itse;
    metrics.append(m);
  }
  sum["metrics"] = metrics;
  sum["trim"] = trimDict(r.trim, r.n);
  py::dict out;
  out["columns"] = r.log.toDict();
  out["summary"] = sum;
  return out;
}

py::dict simulateManeuver(const PyVehicle& pv, const std::string& maneuver, double dt, const std::string& integrator,
                          double duration, double log_rate) {
  RunOut r;
  {
    py::gil_scoped_release nogil;
    r.o = runOptions(dt, integrator, duration, log_rate);
    const rb::Maneuver m = rb::loadManeuver(maneuver);
    rb::Simulation sim;
    const std::string err = sim.init(pv.v, m, r.o);
    if (!err.empty()) throw std::invalid_argument(err);
    const bool closed = m.mode == rb::ManeuverMode::ClosedLoop;
    const double span = r.o.duration_s > 0.0 ? r.o.duration_s : m.duration_s;
    r.log.open(pv.v.n_rotors, pv.v.motor.input, closed, static_cast<long>(span * log_rate) + 2);
    r.s = rb::runSimulationRows(&sim, keepIn(&r.log));
    r.trim = sim.trimResult();
    r.maneuver = m.name;
    r.mode = closed ? "closed_loop" : "open_loop";
    r.n = pv.v.n_rotors;
  }
  return result(r, pv);
}

/// inputs (rows, n_rotors) in the vehicle's input unit, t (rows) increasing [s]: row k is held
/// from t[k] to t[k+1], the run starts at hover trim and ends at t[rows - 1].
py::dict simulateInputs(const PyVehicle& pv, py::array_t<double, py::array::c_style | py::array::forcecast> inputs,
                        py::array_t<double, py::array::c_style | py::array::forcecast> t, double dt,
                        const std::string& integrator, double log_rate) {
  const int n = pv.v.n_rotors;
  if (inputs.ndim() != 2 || inputs.shape(1) != n)
    throw std::invalid_argument("inputs: expected an array of shape (rows, " + std::to_string(n) + "), one column per rotor of " +
                                pv.v.name);
  if (t.ndim() != 1 || t.shape(0) != inputs.shape(0))
    throw std::invalid_argument("t: expected one time per input row (" + std::to_string(inputs.shape(0)) + ")");
  const std::size_t rows = static_cast<std::size_t>(inputs.shape(0));
  rb::LogData log;
  log.file = "inputs";
  log.rows = rows;
  log.columns = {"t"};
  log.data["t"].assign(t.data(), t.data() + rows);
  const std::string fam = rb::inputColumnPrefix(pv.v.motor.input);
  auto in = inputs.unchecked<2>();
  for (int i = 0; i < n; ++i) {
    const std::string c = fam + std::to_string(i + 1);
    log.columns.push_back(c);
    std::vector<double>& col = log.data[c];
    col.resize(rows);
    for (std::size_t k = 0; k < rows; ++k) col[k] = in(static_cast<py::ssize_t>(k), i);
  }
  RunOut r;
  {
    py::gil_scoped_release nogil;
    const std::vector<double>& tv = log.col("t");
    for (std::size_t k = 0; k < rows; ++k)
      if (!std::isfinite(tv[k]) || (k > 0 && !(tv[k] > tv[k - 1])))
        throw std::invalid_argument("t: row " + std::to_string(k + 1) + ": times must be finite and increasing");
    r.o = runOptions(dt, integrator, 0.0, log_rate);
    rb::Simulation sim;
    const std::string err = rb::startReplay(&sim, pv.v, log, r.o);
    if (!err.empty()) throw std::invalid_argument(err);
    r.log.open(n, pv.v.motor.input, false, static_cast<long>((tv.back() - tv.front()) * log_rate) + 2);
    r.s = rb::runReplayRows(&sim, log, keepIn(&r.log));
    r.trim = sim.trimResult();
    r.maneuver = "inputs";
    r.mode = "inputs";
    r.n = n;
  }
  return result(r, pv);
}

py::dict trimVehicle(const PyVehicle& pv, double climb_rate_m_s, double altitude_m) {
  rb::TrimResult t;
  {
    py::gil_scoped_release nogil;
    rb::Model model;
    std::string err = rb::validate(pv.v);
    if (err.empty()) err = model.init(pv.v);
    if (!err.empty()) throw std::invalid_argument(err);
    t = rb::trim(model, climb_rate_m_s, altitude_m);
    if (!t.ok) throw std::runtime_error(t.reason);
  }
  return trimDict(t, pv.v.n_rotors);
}

}  // namespace

void bindSim(py::module_& m) {
  m.def("_simulate_maneuver", &simulateManeuver, py::arg("vehicle"), py::arg("maneuver"), py::arg("dt"),
        py::arg("integrator"), py::arg("duration"), py::arg("log_rate"));
  m.def("_simulate_inputs", &simulateInputs, py::arg("vehicle"), py::arg("inputs"), py::arg("t"), py::arg("dt"),
        py::arg("integrator"), py::arg("log_rate"));
  m.def("trim", &trimVehicle, py::arg("vehicle"), py::arg("climb_rate_m_s") = 0.0, py::arg("altitude_m") = 10.0,
        "Steady hover (climb_rate_m_s = 0), climb (> 0, up) or descent at altitude_m above ground, as "
        "`rotorbench trim`: dict of w_rad_s, u (vehicle input unit), thrust_N per rotor, battery_V, residual, "
        "iterations, note.");
}

}  // namespace rbpy
