// Thrust-stand fits (identify/stand.hpp): kT and kQ (seed 001 §3.2-3.3), CT and CQ (seed 004
// §3.1), the throttle-to-speed map (seed 001 §3.4), thrust against command and voltage.
// This file: the least-squares fits and the tare-corrected rows that both tools use, and
// identifyThrust; stand files are read in stand_files.cpp, identifyThrottle is in
// stand_throttle.cpp.
#include "rotorbench/identify/stand.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "rotorbench/io/input_error.hpp"
#include "rotorbench/physics/conventions.hpp"
#include "stand_internal.hpp"

namespace rb::ident {

// The stand files and fits both tools share (stand_internal.hpp).
using namespace detail;

namespace detail {

Fit leastSquares(const Eigen::MatrixXd& A, const Eigen::VectorXd& y) {
  // Columns scaled to unit norm first: sum w^2 is ~1e7 (rad/s)^2 beside a column of ones.
  const Eigen::VectorXd norm = A.colwise().norm().transpose();
  const Eigen::MatrixXd As = A * norm.cwiseInverse().asDiagonal();
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(As);
  Fit f;
  f.full_rank = qr.rank() == A.cols() && (norm.array() > 0.0).all();
  if (!f.full_rank) return f;
  f.p = qr.solve(y).cwiseQuotient(norm);
  f.residual = y - A * f.p;
  const double rss = f.residual.squaredNorm();
  const double dof = static_cast<double>(A.rows() - A.cols());
  f.residual_sigma = std::sqrt(rss / dof);
  const Eigen::MatrixXd inv_norm = norm.cwiseInverse().asDiagonal();
  f.inv_AtA = inv_norm * (As.transpose() * As).inverse() * inv_norm;
  f.cov = f.inv_AtA * (rss / dof);
  f.sigma = f.cov.diagonal().cwiseSqrt();
  const double tss = (y.array() - y.mean()).square().sum();
  f.r2 = tss > 0.0 ? 1.0 - rss / tss : 0.0;
  return f;
}

// What the LSQ sigma does not see: residuals correlated from row to row (ramps, load-cell lag,
// hysteresis) and readings far off the fit (a speed sensor that double-counts).
void residualNotes(const std::string& fit, const Eigen::VectorXd& res, Findings& notes) {
  const Eigen::Index n = res.size();
  const double lag1 = res.head(n - 1).dot(res.tail(n - 1)) / res.squaredNorm();
  if (lag1 > 0.5)
    notes.add(fit + ": residuals are correlated from row to row (lag-1 " + formatNumber(lag1, 2) +
              "): the LSQ sigma assumes independent rows; for AR(1) residuals the true uncertainty is about " +
              formatNumber(std::sqrt((1.0 + lag1) / (1.0 - lag1)), 2) + " times larger");
  std::vector<double> a(res.data(), res.data() + n);
  for (double& x : a) x = std::abs(x);
  std::nth_element(a.begin(), a.begin() + n / 2, a.end());
  const double robust_sigma = 1.4826 * a[static_cast<std::size_t>(n / 2)];  // MAD of a normal distribution
  const long far = static_cast<long>((res.array().abs() > 5.0 * robust_sigma).count());
  if (far > 0)
    notes.add(fit + ": " + std::to_string(far) + " of " + std::to_string(n) + " residuals beyond 5 robust sigma (" +
              formatNumber(5.0 * robust_sigma, 3) + "): outliers such as speed-sensor glitches; the fit keeps them");
}

// A tare subtracted from every row of file g moves the fit by (A^T A)^-1 A^T 1_g per unit of
// tare error: its variance adds var_g (A^T A)^-1 s_g s_g^T (A^T A)^-1 with s_g = A^T 1_g. NaN
// var_g (a single tare row) stands for one reading with the fit's residual noise.
void addTareUncertainty(Fit& f, const Eigen::MatrixXd& A, const std::vector<int>& group,
                        const std::vector<double>& group_var) {
  for (std::size_t g = 0; g < group_var.size(); ++g) {
    Eigen::VectorXd s_g = Eigen::VectorXd::Zero(A.cols());
    for (Eigen::Index k = 0; k < A.rows(); ++k)
      if (group[static_cast<std::size_t>(k)] == static_cast<int>(g)) s_g += A.row(k).transpose();
    const double var = std::isfinite(group_var[g]) ? group_var[g] : f.residual_sigma * f.residual_sigma;
    const Eigen::VectorXd shift = f.inv_AtA * s_g;
    f.cov += var * shift * shift.transpose();
  }
  f.sigma = f.cov.diagonal().cwiseSqrt();
}

Eigen::VectorXd vec(const std::vector<double>& v) {
  return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}

Estimate reported(const std::string& label, double value, const std::string& unit, const std::string& method,
                  double sigma) {
  Estimate e{"", label, {value}, {}, unit, method};
  if (std::isfinite(sigma)) e.sigma = {sigma};
  return e;
}

namespace {

double mean(const std::vector<double>& v) {
  double m = 0.0;
  for (const double x : v) m += x / static_cast<double>(v.size());
  return m;
}

// Variance of the mean of `v`: s^2 / n; NaN for one value (noise unknown); 0 for none (no tare).
double varianceOfMean(const std::vector<double>& v) {
  if (v.size() < 2) return v.empty() ? 0.0 : kNaN;
  const double m = mean(v);
  double ss = 0.0;
  for (const double x : v) ss += (x - m) * (x - m);
  return ss / static_cast<double>(v.size() - 1) / static_cast<double>(v.size());
}

}  // namespace

// Tare: rows with every rotor stopped at zero command (or with no command column); their mean
// reading is what the load cell shows with no thrust (the Bitcraze 2021 ramps start at -1.1 g).
// Rows with only some rotors stopped, or a rotor at or below min speed, are dropped: a stopped
// rotor at non-zero command is a motor start or a speed sensor that did not read.
ThrustRows collectThrustRows(const std::vector<const StandFile*>& files, double min_speed, Findings& notes) {
  ThrustRows out;
  for (const StandFile* f : files) {
    if (out.thrust_name.empty()) out.thrust_name = f->thrust_name;
    const std::size_t n = f->lines.size();
    std::vector<bool> running(n, true);
    std::vector<double> tare_rows_T, tare_rows_Q;
    long n_dropped = 0;
    for (std::size_t k = 0; k < n; ++k) {
      bool all_stopped = true;
      for (const std::vector<double>& w : f->speed_rad_s) {
        all_stopped = all_stopped && w[k] <= 0.0;
        running[k] = running[k] && w[k] > min_speed;
      }
      if (all_stopped && (f->throttle.empty() || f->throttle[k] <= 0.0)) {
        tare_rows_T.push_back(f->thrust_N[k]);
        if (!f->torque_N_m.empty()) tare_rows_Q.push_back(f->torque_N_m[k]);
      } else if (!running[k]) {
        ++n_dropped;
      }
    }
    const std::string base = baseName(f->path);
    const double tare_T = tare_rows_T.empty() ? 0.0 : mean(tare_rows_T);
    const double tare_Q = tare_rows_Q.empty() ? 0.0 : mean(tare_rows_Q);
    out.tare_var_T_N2.push_back(varianceOfMean(tare_rows_T));
    out.tare_var_Q_N2m2.push_back(varianceOfMean(tare_rows_Q));
    if (!tare_rows_T.empty())
      notes.add("tare subtracted (its uncertainty is in the sigmas): mean reading of the rows with every rotor "
                "stopped at zero command",
                base + " " + formatNumber(tare_T) + " N (" + formatNumber(tare_T / kNPerGf) + " gf) over " +
                    std::to_string(tare_rows_T.size()) + " rows");
    if (n_dropped > 0)
      notes.add("rows dropped: a rotor stopped (at non-zero command) or at or below the minimum speed " +
                    formatNumber(min_speed) + " rad/s",
                base + " " + std::to_string(n_dropped) + " of " + std::to_string(n), n_dropped);
    const double per_column = f->rotors / static_cast<double>(f->speed_rad_s.size());
    for (std::size_t k = 0; k < n; ++k) {
      if (!running[k]) continue;
      double s = 0.0;
      for (const std::vector<double>& w : f->speed_rad_s) s += w[k] * w[k];
      out.sum_w2.push_back(per_column * s);
      out.thrust_N.push_back(f->thrust_N[k] - tare_T);
      out.torque_N_m.push_back(f->torque_N_m.empty() ? kNaN : f->torque_N_m[k] - tare_Q);
      out.throttle.push_back(f->throttle.empty() ? kNaN : f->throttle[k]);
      out.voltage_V.push_back(f->voltage_V.empty() ? kNaN : f->voltage_V[k]);
      out.rotors.push_back(f->rotors);
      out.file.push_back(static_cast<int>(out.tare_var_T_N2.size() - 1));
    }
  }
  return out;
}

bool allZero(const std::vector<double>& v) {
  return std::all_of(v.begin(), v.end(), [](double x) { return x == 0.0; });
}

std::vector<double> toStd(const Eigen::VectorXd& v) { return std::vector<double>(v.data(), v.data() + v.size()); }

}  // namespace detail

namespace {

// A fitted straight line y = slope x + intercept, drawn from x = 0 to x_max.
Series line(const std::string& name, double x_max, double slope, double intercept = 0.0) {
  return Series{name, {0.0, x_max}, {intercept, intercept + slope * x_max}, false};
}

// Q = kQ w^2 on a one-rotor stand (a multi-rotor stand cancels the torques by spin).
void fitTorque(const ThrustRows& rows, const std::vector<StandFile>& files, const StandOptions& o,
               const std::string& pool, Result& r, Findings& notes) {
  std::vector<double> x, q;
  std::string name;
  for (const StandFile& f : files) {
    if (f.torque_N_m.empty()) continue;
    name = f.torque_name;
    if (f.rotors != 1.0)
      throw InputError(f.path, f.header_line, f.torque_name,
                       "torque with " + formatNumber(f.rotors) + " rotors on the stand: their drag torques cancel by spin; "
                       "kQ needs one rotor on the stand");
  }
  if (name.empty()) {
    notes.add("no torque column: kQ not identified");
    return;
  }
  std::vector<int> file;
  for (std::size_t k = 0; k < rows.sum_w2.size(); ++k)
    if (std::isfinite(rows.torque_N_m[k])) {
      x.push_back(rows.sum_w2[k]);
      q.push_back(rows.torque_N_m[k]);
      file.push_back(rows.file[k]);
    }
  if (x.size() < kMinRows)
    throw InputError(pool, 0, name, "only " + std::to_string(x.size()) + " usable rows with torque; need at least " +
                                        std::to_string(kMinRows));
  // The stand's torque sign depends on the spin direction; the drag torque's size is what counts.
  Fit fit = leastSquares(vec(x), vec(q));
  if (fit.p(0) < 0.0) {
    for (double& v : q) v = -v;
    fit = leastSquares(vec(x), vec(q));
    notes.add("torque column '" + name + "' reads negative for this spin direction: its magnitude is used");
  }
  addTareUncertainty(fit, vec(x), file, rows.tare_var_Q_N2m2);
  residualNotes("torque fit", fit.residual, notes);
  const double kQ = fit.p(0), s_kQ = fit.sigma(0);
  if (!(kQ > 0.0)) throw InputError(pool, 0, name, "torque does not rise with speed^2 (kQ = 0)");
  const std::string n_rows = std::to_string(x.size()) + " rows";
  r.estimates.push_back({"propeller.kQ", "kQ", {kQ}, {s_kQ}, "N m/(rad/s)^2",
                         "LSQ through origin, Q = kQ w^2, " + n_rows + ", R^2 " + formatNumber(fit.r2)});
  r.estimates.push_back(reported("R^2 (torque)", fit.r2, "1", "Q = kQ w^2"));
  if (o.diameter_m > 0.0)
    r.estimates.push_back(reported("CQ", torqueCoefficient(kQ, o.air_density_kg_m3, o.diameter_m), "1",
                                   "CQ = Q / (rho n^2 d^5) = 4 pi^2 kQ / (rho d^5) (seed 004 §3.1)",
                                   torqueCoefficient(s_kQ, o.air_density_kg_m3, o.diameter_m)));
  const double x_max = *std::max_element(x.begin(), x.end());
  r.plots.push_back({"Torque against rotor speed^2", "w^2 [(rad/s)^2]", "torque [N m]",
                     {Series{"data", x, q, true}, line("Q = kQ w^2", x_max, kQ)}});
  r.plots.push_back({"Torque residuals", "w^2 [(rad/s)^2]", "torque - fit [N m]",
                     {Series{"Q = kQ w^2", x, toStd(fit.residual), true}}});
}

}  // namespace

double thrustCoefficient(double kT_N_s2, double rho_kg_m3, double diameter_m) {
  return 4.0 * kPi * kPi * kT_N_s2 / (rho_kg_m3 * std::pow(diameter_m, 4));
}

double kTFromThrustCoefficient(double CT, double rho_kg_m3, double diameter_m) {
  return CT * rho_kg_m3 * std::pow(diameter_m, 4) / (4.0 * kPi * kPi);
}

double torqueCoefficient(double kQ_N_m_s2, double rho_kg_m3, double diameter_m) {
  return 4.0 * kPi * kPi * kQ_N_m_s2 / (rho_kg_m3 * std::pow(diameter_m, 5));
}

Result identifyThrust(const StandOptions& o) {
  checkOptions(o);
  Result r;
  r.tool = "thrust";
  r.inputs = o.files;
  Findings notes;
  std::vector<StandFile> files;
  std::vector<const StandFile*> pointers;
  for (const std::string& path : o.files) files.push_back(loadStandFile(path, o.columns, true, false, notes));
  for (const StandFile& f : files) {
    if (allZero(f.thrust_N))
      throw InputError(f.path, f.header_line, f.thrust_name,
                       "0 in every row: no thrust was measured (a speed-only file: use identify throttle)");
    pointers.push_back(&f);
  }
  const ThrustRows rows = collectThrustRows(pointers, o.min_speed_rad_s, notes);
  const std::string pool = poolName(o.files);
  const std::size_t n = rows.sum_w2.size();
  if (n < kMinRows)
    throw InputError(pool, 0, rows.thrust_name,
                     "only " + std::to_string(n) + " usable rows (every rotor above " + formatNumber(o.min_speed_rad_s) +
                         " rad/s); need at least " + std::to_string(kMinRows));

  // Seed 001 §3.2: kT is the gradient of thrust against speed^2; seed 004 eq. 4 sums the rotors.
  const Eigen::VectorXd x = vec(rows.sum_w2), T = vec(rows.thrust_N);
  Eigen::MatrixXd A2(static_cast<Eigen::Index>(n), 2);
  A2.col(0) = x;
  A2.col(1).setOnes();
  Fit origin = leastSquares(x, T), offset = leastSquares(A2, T);
  if (!origin.full_rank || !offset.full_rank)
    throw InputError(pool, 0, rows.thrust_name, "every usable row has the same rotor speeds: no slope to fit");
  addTareUncertainty(origin, x, rows.file, rows.tare_var_T_N2);
  addTareUncertainty(offset, A2, rows.file, rows.tare_var_T_N2);
  if (!(origin.p(0) > 0.0) || !(offset.p(0) > 0.0))
    throw InputError(pool, 0, rows.thrust_name,
                     "thrust does not rise with speed^2 (slope " + formatNumber(origin.p(0)) +
                         " N/(rad/s)^2 through the origin, " + formatNumber(offset.p(0)) +
                         " with an intercept): thrust read negative (reverse it) or the wrong column?");
  const double kT = origin.p(0), s_kT = origin.sigma(0);
  const std::string n_rows = std::to_string(n) + " rows";
  r.estimates.push_back({"propeller.kT", "kT", {kT}, {s_kT}, "N/(rad/s)^2",
                         "LSQ through origin, T = kT sum w^2, " + n_rows + ", R^2 " + formatNumber(origin.r2)});
  r.estimates.push_back(reported("kT per rpm^2", kT * kRadPerRpm * kRadPerRpm, "N/rpm^2", "the same fit per rpm^2",
                                 s_kT * kRadPerRpm * kRadPerRpm));
  r.estimates.push_back(reported("R^2 (through origin)", origin.r2, "1", "1 - RSS / sum (T - mean T)^2"));
  r.estimates.push_back(
      reported("residual sigma (through origin)", origin.residual_sigma, "N", "sqrt(RSS / (n - 1))"));
  r.estimates.push_back(reported("kT (with intercept)", offset.p(0), "N/(rad/s)^2",
                                 "LSQ T = kT sum w^2 + T0, " + n_rows, offset.sigma(0)));
  r.estimates.push_back(reported("T0 (intercept)", offset.p(1), "N", "LSQ T = kT sum w^2 + T0", offset.sigma(1)));
  r.estimates.push_back(reported("R^2 (with intercept)", offset.r2, "1", "1 - RSS / sum (T - mean T)^2"));
  r.estimates.push_back(
      reported("residual sigma (with intercept)", offset.residual_sigma, "N", "sqrt(RSS / (n - 2))"));
  if (o.diameter_m > 0.0)
    r.estimates.push_back(reported("CT", thrustCoefficient(kT, o.air_density_kg_m3, o.diameter_m), "1",
                                   "CT = T / (rho n^2 d^4) = 4 pi^2 kT / (rho d^4) (seed 004 §3.1), d " +
                                       formatNumber(o.diameter_m) + " m, rho " + formatNumber(o.air_density_kg_m3) + " kg/m^3",
                                   thrustCoefficient(s_kT, o.air_density_kg_m3, o.diameter_m)));

  const double T_max = T.maxCoeff();
  if (std::abs(offset.p(1)) > 3.0 * offset.sigma(1))
    notes.add("intercept T0 = " + formatNumber(offset.p(1)) + " +- " + formatNumber(offset.sigma(1), 2) + " N is significant (" +
              formatNumber(100.0 * offset.p(1) / T_max, 2) +
              " % of the largest thrust): tare drift or a term linear in speed");
  residualNotes("thrust fit through the origin", origin.residual, notes);
  for (const StandFile& f : files)
    if (f.rotors > 1.0)
      notes.add("thrust is the sum of " + formatNumber(f.rotors) + " rotors on the stand: kT is per rotor", baseName(f.path));
  fitTorque(rows, files, o, pool, r, notes);

  const double x_max = x.maxCoeff();
  r.plots.push_back({"Thrust against sum of rotor speed^2", "sum w^2 [(rad/s)^2]", "thrust [N]",
                     {Series{"data", rows.sum_w2, rows.thrust_N, true}, line("T = kT sum w^2", x_max, kT),
                      line("T = kT sum w^2 + T0", x_max, offset.p(0), offset.p(1))}});
  r.plots.push_back({"Thrust residuals", "sum w^2 [(rad/s)^2]", "thrust - fit [N]",
                     {Series{"through origin", rows.sum_w2, toStd(origin.residual), true},
                      Series{"with intercept", rows.sum_w2, toStd(offset.residual), true}}});
  r.notes = notes.lines();
  return r;
}

}  // namespace rb::ident
