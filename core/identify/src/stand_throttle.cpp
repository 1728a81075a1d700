// Thrust-stand fits, identifyThrottle (identify/stand.hpp): the throttle-to-speed map (seed 001
// §3.4) with its linearity check, then thrust against command and against command times
// battery voltage.
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "rotorbench/io/input_error.hpp"
#include "stand_internal.hpp"

namespace rb::ident {

// The stand files and fits both tools share (stand_internal.hpp).
using namespace detail;

namespace {

// identifyThrottle in stages: the speed map (seed 001 §3.4), then thrust against command and voltage.

// Seed 001 §3.4: rotor speed against throttle, one point per rotor reading with a command.
struct SpeedPoints {
  std::vector<double> c, w;  // throttle [0..1], rotor speed [rad/s]
};

SpeedPoints speedPoints(const std::vector<StandFile>& files, const StandOptions& o, Findings& notes) {
  SpeedPoints pts;
  std::vector<double>& c = pts.c;
  std::vector<double>& w = pts.w;
  for (const StandFile& f : files) {
    long zero_command = 0, stopped = 0;
    for (std::size_t k = 0; k < f.lines.size(); ++k) {
      if (f.throttle[k] <= 0.0) {
        ++zero_command;
        continue;
      }
      for (const std::vector<double>& speed : f.speed_rad_s) {
        if (speed[k] > o.min_speed_rad_s) {
          c.push_back(f.throttle[k]);
          w.push_back(speed[k]);
        } else {
          ++stopped;
        }
      }
    }
    const std::string base = baseName(f.path);
    if (!f.voltage_V.empty()) {
      const auto [v_lo, v_hi] = std::minmax_element(f.voltage_V.begin(), f.voltage_V.end());
      if (*v_lo < 0.9 * *v_hi)
        notes.add("voltage falls by more than 10 % during the sweep (supply current limit or battery sag): the speed "
                  "map bends with it", base + " " + formatNumber(*v_hi, 3) + " -> " + formatNumber(*v_lo, 3) + " V");
    }
    if (zero_command > 0)
      notes.add("rows at zero command left out of the speed map (motor off or spinning down)",
                base + " " + std::to_string(zero_command), zero_command);
    if (stopped > 0)
      notes.add("rotor readings dropped: stopped or at or below the minimum speed " + formatNumber(o.min_speed_rad_s) +
                    " rad/s",
                base + " " + std::to_string(stopped), stopped);
  }
  return pts;
}

// The linear speed map w = G c + w0 (seed 001 §3.4) on the design matrix [c, 1, c^2] (the last
// column for the linearity check).
struct SpeedMap {
  Eigen::VectorXd cv, wv;
  Eigen::MatrixXd A;
  Fit lin;
  double G = 0.0, w0 = 0.0;
};

// Fits the map and reports G, w0 and seed 001's CR, b (rpm per throttle percent and rpm).
SpeedMap fitSpeedMap(const SpeedPoints& pts, const StandOptions& o, const std::string& pool,
                     const std::string& command, Result& r) {
  const std::size_t n = pts.c.size();
  if (n < kMinRows)
    throw InputError(pool, 0, command,
                     "only " + std::to_string(n) + " rotor readings with a command and speed above " +
                         formatNumber(o.min_speed_rad_s) + " rad/s; need at least " + std::to_string(kMinRows));
  SpeedMap m;
  m.cv = vec(pts.c);
  m.wv = vec(pts.w);
  m.A.resize(static_cast<Eigen::Index>(n), 3);
  m.A.col(0) = m.cv;
  m.A.col(1).setOnes();
  m.A.col(2) = m.cv.array().square().matrix();
  m.lin = leastSquares(m.A.leftCols(2), m.wv);
  const Fit& lin = m.lin;
  if (!lin.full_rank) throw InputError(pool, 0, command, "the command takes one value only: no slope to fit");
  if (!(lin.p(0) > 0.0))
    throw InputError(pool, 0, command,
                     "rotor speed does not rise with the command (slope " + formatNumber(lin.p(0)) + " rad/s)");
  m.G = lin.p(0);
  m.w0 = lin.p(1);
  const double G = m.G, w0 = m.w0;
  const std::string how =
      "LSQ w = G c + w0 (seed 001 §3.4), " + std::to_string(n) + " rotor readings, R^2 " + formatNumber(lin.r2);
  r.estimates.push_back({"motor.throttle_gain", "throttle gain", {G}, {lin.sigma(0)}, "rad/s", how});
  r.estimates.push_back({"motor.throttle_offset", "throttle offset", {w0}, {lin.sigma(1)}, "rad/s", how});
  // Seed 001's units: rpm per throttle percent and rpm.
  r.estimates.push_back(reported("CR", G / kRadPerRpm / 100.0, "rpm/%", "the same fit (seed 001: 107.65)",
                                 lin.sigma(0) / kRadPerRpm / 100.0));
  r.estimates.push_back(
      reported("b", w0 / kRadPerRpm, "rpm", "the same fit (seed 001: 1302.7)", lin.sigma(1) / kRadPerRpm));
  r.estimates.push_back(reported("R^2 (speed map)", lin.r2, "1", "1 - RSS / sum (w - mean w)^2"));
  r.estimates.push_back(reported("residual sigma (speed map)", lin.residual_sigma, "rad/s", "sqrt(RSS / (n - 2))"));
  return m;
}

// Residual notes and the linearity check of the speed map, then its plots: a quadratic term
// significant against its sigma whose departure from the line matters (over 2 % of the top
// speed: 4 % in thrust).
void checkSpeedMap(const SpeedMap& m, const SpeedPoints& pts, Result& r, Findings& notes) {
  const Fit& lin = m.lin;
  const double G = m.G, w0 = m.w0;
  residualNotes("speed map", lin.residual, notes);
  const double c_lo = m.cv.minCoeff(), c_hi = m.cv.maxCoeff();
  const Fit quad = leastSquares(m.A, m.wv);
  std::vector<double> cs, w_quad;
  if (quad.full_rank) {
    r.estimates.push_back(reported("quadratic term (speed map)", quad.p(2), "rad/s",
                                   "LSQ w = q0 + q1 c + q2 c^2: q2", quad.sigma(2)));
    // The quadratic's largest departure from the line over the data, at the ends or the middle.
    double bow = 0.0;
    for (int i = 0; i <= 40; ++i) {
      const double ci = c_lo + (c_hi - c_lo) * i / 40.0;
      cs.push_back(ci);
      w_quad.push_back(quad.p(0) * ci + quad.p(1) + quad.p(2) * ci * ci);
      bow = std::max(bow, std::abs(w_quad.back() - (G * ci + w0)));
    }
    const double w_top = G * c_hi + w0;
    if (std::abs(quad.p(2)) > 3.0 * quad.sigma(2) && bow > 0.02 * w_top)
      notes.add("speed map is not linear: quadratic term " + formatNumber(quad.p(2)) + " +- " + formatNumber(quad.sigma(2), 2) +
                " rad/s (" + formatNumber(std::abs(quad.p(2)) / quad.sigma(2), 3) +
                " sigma); the quadratic departs from the line by up to " + formatNumber(bow) + " rad/s (" +
                formatNumber(100.0 * bow / w_top, 2) + " % of the top speed " + formatNumber(w_top) +
                " rad/s); residual sigma " + formatNumber(lin.residual_sigma) + " rad/s linear, " + formatNumber(quad.residual_sigma) +
                " rad/s quadratic");
  }
  r.plots.push_back({"Rotor speed against throttle", "throttle [0..1]", "rotor speed [rad/s]",
                     {Series{"data", pts.c, pts.w, true},
                      Series{"w = G c + w0", {c_lo, c_hi}, {G * c_lo + w0, G * c_hi + w0}, false},
                      Series{"quadratic", cs, w_quad, false}}});
  r.plots.push_back({"Speed map residuals", "throttle [0..1]", "speed - fit [rad/s]",
                     {Series{"w = G c + w0", pts.c, toStd(lin.residual), true}}});
}

// Rows with thrust and a command: command c, thrust per rotor T, c times battery voltage V.
struct CommandRows {
  std::vector<double> c, T, cV;
  std::vector<int> file;  // index of each row's file
  bool have_voltage = true;
};

CommandRows commandRows(const ThrustRows& rows) {
  CommandRows cr;
  for (std::size_t k = 0; k < rows.thrust_N.size(); ++k) {
    if (!(rows.throttle[k] > 0.0)) continue;
    cr.file.push_back(rows.file[k]);
    cr.c.push_back(rows.throttle[k]);
    cr.T.push_back(rows.thrust_N[k] / rows.rotors[k]);
    cr.cV.push_back(rows.throttle[k] * rows.voltage_V[k]);
    cr.have_voltage = cr.have_voltage && std::isfinite(rows.voltage_V[k]);
  }
  return cr;
}

// Design matrix [x, x^2] of a quadratic through the origin.
Eigen::MatrixXd quadraticDesign(const std::vector<double>& x) {
  Eigen::MatrixXd B(static_cast<Eigen::Index>(x.size()), 2);
  B.col(0) = vec(x);
  B.col(1) = B.col(0).array().square().matrix();
  return B;
}

// The thrust-against-command fit T(c) and the plots that T(cV) adds its curve to.
struct CommandFit {
  Fit byC;
  Plot thrust_plot, residual_plot;
};

// T/rotor = b1 c + b2 c^2: how much of the thrust the command alone predicts; and its plots.
CommandFit thrustByCommand(const CommandRows& cr, const std::vector<double>& tare_var_per_rotor, const std::string& pool,
                           const std::string& command, Result& r) {
  CommandFit out;
  const Eigen::Index m = static_cast<Eigen::Index>(cr.c.size());
  const Eigen::MatrixXd B = quadraticDesign(cr.c);
  Fit& byC = out.byC;
  byC = leastSquares(B, vec(cr.T));
  if (!byC.full_rank) throw InputError(pool, 0, command, "the command takes one value only: no thrust curve to fit");
  addTareUncertainty(byC, B, cr.file, tare_var_per_rotor);
  const std::string rows_used = std::to_string(m) + " rows";
  r.estimates.push_back(
      reported("T(c) b1", byC.p(0), "N", "LSQ T/rotor = b1 c + b2 c^2, " + rows_used, byC.sigma(0)));
  r.estimates.push_back(reported("T(c) b2", byC.p(1), "N", "the same fit", byC.sigma(1)));
  r.estimates.push_back(reported("R^2 T(c)", byC.r2, "1", "thrust per rotor against command only"));
  r.estimates.push_back(reported("residual sigma T(c)", byC.residual_sigma, "N", "sqrt(RSS / (n - 2))"));
  Series curve{"T = b1 c + b2 c^2", {}, {}, false};
  const double t_lo = *std::min_element(cr.c.begin(), cr.c.end()), t_hi = *std::max_element(cr.c.begin(), cr.c.end());
  for (int i = 0; i <= 40; ++i) {
    const double ci = t_lo + (t_hi - t_lo) * i / 40.0;
    curve.x.push_back(ci);
    curve.y.push_back(byC.p(0) * ci + byC.p(1) * ci * ci);
  }
  out.thrust_plot = {"Thrust per rotor against throttle", "throttle [0..1]", "thrust per rotor [N]",
                     {Series{"data", cr.c, cr.T, true}, curve}};
  out.residual_plot = {"Thrust-command residuals", "throttle [0..1]", "thrust - fit [N]",
                       {Series{"T(c)", cr.c, toStd(byC.residual), true}}};
  return out;
}

// T/rotor = a1 cV + a2 (cV)^2: how much the battery voltage adds to the command (a sagging
// battery), compared with T(c) by the residual variance (both fits have two parameters).
void thrustByCommandVoltage(const CommandRows& cr, const std::vector<double>& tare_var_per_rotor, CommandFit& cf,
                            Result& r, Findings& notes) {
  const Fit& byC = cf.byC;
  const Eigen::Index m = static_cast<Eigen::Index>(cr.c.size());
  const Eigen::MatrixXd B = quadraticDesign(cr.cV);
  Fit byCV = leastSquares(B, vec(cr.T));
  addTareUncertainty(byCV, B, cr.file, tare_var_per_rotor);
  const std::string rows_used = std::to_string(m) + " rows";
  r.estimates.push_back(
      reported("T(cV) a1", byCV.p(0), "N/V", "LSQ T/rotor = a1 cV + a2 (cV)^2, " + rows_used, byCV.sigma(0)));
  r.estimates.push_back(reported("T(cV) a2", byCV.p(1), "N/V^2", "the same fit", byCV.sigma(1)));
  r.estimates.push_back(reported("R^2 T(cV)", byCV.r2, "1", "thrust per rotor against command times voltage"));
  r.estimates.push_back(reported("residual sigma T(cV)", byCV.residual_sigma, "N", "sqrt(RSS / (n - 2))"));
  // Both fits have two parameters on the same rows: the variance ratio compares them directly.
  const double explained = 1.0 - std::pow(byCV.residual_sigma / byC.residual_sigma, 2);
  notes.add("thrust per rotor: residual sigma " + formatNumber(byC.residual_sigma) + " N from the command alone (T(c)), " +
            formatNumber(byCV.residual_sigma) + " N from command times voltage (T(cV)): " +
            (explained >= 0.0
                 ? "the voltage explains " + formatNumber(100.0 * explained, 3) + " % of the residual variance of T(c)"
                 : "the voltage does not help (residual variance " + formatNumber(-100.0 * explained, 3) +
                       " % larger; a command already compensated for battery voltage behaves so)"));
  std::vector<double> fit_cV;
  for (std::size_t k = 0; k < cr.c.size(); ++k) fit_cV.push_back(byCV.p(0) * cr.cV[k] + byCV.p(1) * cr.cV[k] * cr.cV[k]);
  cf.thrust_plot.series.push_back(Series{"T = a1 cV + a2 (cV)^2 at the measured V", cr.c, fit_cV, true});
  cf.residual_plot.series.push_back(Series{"T(cV)", cr.c, toStd(byCV.residual), true});
}

// Thrust per rotor against command c and against c times battery voltage V, on the files that
// have a thrust column that is not 0 throughout.
void fitThrustAgainstCommand(const std::vector<StandFile>& files, const StandOptions& o, const std::string& pool,
                             const std::string& command, Result& r, Findings& notes) {
  std::vector<const StandFile*> with_thrust;
  for (const StandFile& f : files) {
    if (f.thrust_N.empty()) continue;
    if (allZero(f.thrust_N)) {
      notes.add("thrust column 0 in every row: left out of the thrust-against-command fit", baseName(f.path));
      continue;
    }
    with_thrust.push_back(&f);
  }
  if (with_thrust.empty()) {
    notes.add("no thrust column: thrust against command and voltage not fitted");
    return;
  }
  const ThrustRows rows = collectThrustRows(with_thrust, o.min_speed_rad_s, notes);
  const CommandRows cr = commandRows(rows);
  if (cr.c.size() < kMinRows) {
    notes.add("only " + std::to_string(cr.c.size()) +
              " rows with thrust, a command and running rotors: thrust against command not fitted");
    return;
  }
  // Thrust per rotor: the tare's variance per rotor is its variance over rotors^2.
  std::vector<double> tare_var_per_rotor;
  for (const StandFile* f : with_thrust)
    tare_var_per_rotor.push_back(rows.tare_var_T_N2[tare_var_per_rotor.size()] / (f->rotors * f->rotors));
  CommandFit cf = thrustByCommand(cr, tare_var_per_rotor, pool, command, r);
  if (cr.have_voltage)
    thrustByCommandVoltage(cr, tare_var_per_rotor, cf, r, notes);
  else
    notes.add("no voltage column in every thrust file: thrust against command times voltage not fitted");
  r.plots.push_back(cf.thrust_plot);
  r.plots.push_back(cf.residual_plot);
}

}  // namespace

Result identifyThrottle(const StandOptions& o) {
  checkOptions(o);
  Result r;
  r.tool = "throttle";
  r.inputs = o.files;
  Findings notes;
  std::vector<StandFile> files;
  for (const std::string& path : o.files) files.push_back(loadStandFile(path, o.columns, false, true, notes));
  const std::string pool = poolName(o.files);
  const std::string command = files.front().command_name;

  const SpeedPoints pts = speedPoints(files, o, notes);
  const SpeedMap map = fitSpeedMap(pts, o, pool, command, r);
  checkSpeedMap(map, pts, r, notes);
  fitThrustAgainstCommand(files, o, pool, command, r, notes);
  r.notes = notes.lines();
  return r;
}

}  // namespace rb::ident
