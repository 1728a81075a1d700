// Internal to the thrust-stand fits (stand*.cpp): the stand files as read
// (stand_files.cpp), the least-squares fits and the tare-corrected rows (stand.cpp) that
// identifyThrust (stand.cpp) and identifyThrottle (stand_throttle.cpp) share. Public
// interface: identify/stand.hpp.
#pragma once

#include <Eigen/Dense>
#include <algorithm>
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "rotorbench/identify/stand.hpp"
#include "rotorbench/physics/conventions.hpp"

namespace rb::ident::detail {

constexpr double kRadPerRpm = 2.0 * kPi / 60.0;
constexpr double kNPerGf = kGravity_m_s2 * 1e-3;
constexpr std::size_t kMinRows = 5;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string baseName(const std::string& path);

// Findings that many files share (208 Strawson sweeps): one note per finding, listing files.
class Findings {
 public:
  void add(const std::string& what, const std::string& item = "", long rows = 0) {
    auto it = std::find_if(list_.begin(), list_.end(), [&](const F& f) { return f.what == what; });
    if (it == list_.end()) it = list_.insert(list_.end(), F{what, {}, 0});
    if (!item.empty()) it->items.push_back(item);
    it->rows += rows;
  }
  std::vector<std::string> lines() const {
    constexpr std::size_t kListed = 6;
    std::vector<std::string> out;
    for (const F& f : list_) {
      std::string s = f.what;
      if (f.rows > 0) s += " (" + std::to_string(f.rows) + " in all)";
      for (std::size_t i = 0; i < f.items.size() && i < kListed; ++i) s += (i ? "; " : ": ") + f.items[i];
      if (f.items.size() > kListed) s += "; and " + std::to_string(f.items.size() - kListed) + " more files";
      out.push_back(s);
    }
    return out;
  }

 private:
  struct F {
    std::string what;
    std::vector<std::string> items;
    long rows;
  };
  std::vector<F> list_;
};

// One stand file, its columns found and converted to SI.
struct StandFile {
  std::string path;
  long header_line = 0;
  std::vector<long> lines;
  std::vector<std::string> speed_names;
  std::vector<std::vector<double>> speed_rad_s;  // [column][row]
  double rotors = 1.0;                           // rotors on the stand (thrust is their sum)
  std::string thrust_name, torque_name, command_name;
  std::vector<double> thrust_N, torque_N_m, throttle, voltage_V;  // empty: no such column
};

StandFile loadStandFile(const std::string& path, const StandColumns& c, bool need_thrust, bool need_command,
                        Findings& notes);
// Every file of the pool as one name for errors that concern the pooled fit.
std::string poolName(const std::vector<std::string>& files);
void checkOptions(const StandOptions& o);

// Linear least squares y = A p: p, its covariance sigma^2 (A^T A)^-1 with sigma^2 = RSS/(n-p)
// (plus the tare's share, addTareUncertainty),
// the residuals, R^2 = 1 - RSS / sum (y - mean y)^2 (centred also for a fit through the origin,
// so that it compares with the fit with an intercept).
struct Fit {
  Eigen::VectorXd p, sigma, residual;
  Eigen::MatrixXd inv_AtA, cov;
  double residual_sigma = 0.0, r2 = 0.0;
  bool full_rank = true;
};

Fit leastSquares(const Eigen::MatrixXd& A, const Eigen::VectorXd& y);
// What the LSQ sigma does not see: residuals correlated from row to row (ramps, load-cell lag,
// hysteresis) and readings far off the fit (a speed sensor that double-counts).
void residualNotes(const std::string& fit, const Eigen::VectorXd& res, Findings& notes);
// A tare subtracted from every row of file g moves the fit by (A^T A)^-1 A^T 1_g per unit of
// tare error: its variance adds var_g (A^T A)^-1 s_g s_g^T (A^T A)^-1 with s_g = A^T 1_g. NaN
// var_g (a single tare row) stands for one reading with the fit's residual noise.
void addTareUncertainty(Fit& f, const Eigen::MatrixXd& A, const std::vector<int>& group,
                        const std::vector<double>& group_var);
Eigen::VectorXd vec(const std::vector<double>& v);
Estimate reported(const std::string& label, double value, const std::string& unit, const std::string& method,
                  double sigma = kNaN);

// Rows of the pooled files with every rotor running above min speed, tare subtracted.
struct ThrustRows {
  std::vector<double> sum_w2, thrust_N, torque_N_m, throttle, voltage_V, rotors;  // NaN: no column
  std::vector<int> file;                             // index of each row's file
  std::vector<double> tare_var_T_N2, tare_var_Q_N2m2;  // per file: variance of the subtracted tare
  std::string thrust_name;
};

// Tare: rows with every rotor stopped at zero command (or with no command column); their mean
// reading is what the load cell shows with no thrust (the Bitcraze 2021 ramps start at -1.1 g).
// Rows with only some rotors stopped, or a rotor at or below min speed, are dropped: a stopped
// rotor at non-zero command is a motor start or a speed sensor that did not read.
ThrustRows collectThrustRows(const std::vector<const StandFile*>& files, double min_speed, Findings& notes);
bool allZero(const std::vector<double>& v);
std::vector<double> toStd(const Eigen::VectorXd& v);

}  // namespace rb::ident::detail
