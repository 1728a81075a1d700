#pragma once
// Log CSV v1: optional "# key: value" metadata lines, one header row, then rows. All SI.
// Columns: t; u1..uN (motor voltage, V) or thr1..thrN (throttle 0..1); w1..wN (rotor speed,
// rad/s); qw,qx,qy,qz (q_WB); phi,theta,psi (rad); p,q,r (body rates, rad/s); x,y,z and
// vx,vy,vz (NED, m, m/s); ax,ay,az (body specific force, m/s^2); vbat (V).
// Rotorbench extensions (readers of v1 may ignore them): wcmd1..N (commanded speed, rad/s),
// T1..TN (rotor thrust, N), duty1..N, phi_sp,theta_sp,psi_sp,p_sp,q_sp,r_sp (setpoints).
#include <cstdio>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "rotorbench/physics/vehicle.hpp"

namespace rb {

/// One logged sample (what the writer needs; SI, frames per physics/conventions.hpp).
struct LogRow {
  double t_s = 0.0;
  RotorArray u = RotorArray::Zero();       ///< input in the vehicle's input unit
  RotorArray w_rad_s = RotorArray::Zero();
  RotorArray thrust_N = RotorArray::Zero();
  Quat4 q_WB = Quat4(1, 0, 0, 0);
  Eigen::Vector3d euler_rad = Eigen::Vector3d::Zero();
  Eigen::Vector3d omega_B_rad_s = Eigen::Vector3d::Zero();  ///< as the rate sensor reports it
  Eigen::Vector3d p_W_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_W_m_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d specific_force_B = Eigen::Vector3d::Zero();
  double vbat_V = 0.0;
  bool has_setpoint = false;
  Eigen::Vector3d euler_sp_rad = Eigen::Vector3d::Zero();
  Eigen::Vector3d rate_sp_rad_s = Eigen::Vector3d::Zero();
};

/// Streams rows to disk, flushing whole lines regularly so that an interrupted run leaves a
/// readable file. No allocation per row.
/// The Log CSV v1 header, the same for every writer: the format line, one "# key: value" line per
/// metadata entry (an entry named "format" is the format line itself and is not repeated), then
/// the comma-separated column names.
void writeLogCsvHeader(std::FILE* f, const std::vector<std::pair<std::string, std::string>>& meta,
                       const std::vector<std::string>& columns);

/// The columns LogCsvWriter writes, in order, for n rotors, an input kind (no input columns for
/// thrust commands: they are the T columns) and with or without the closed-loop setpoints.
std::vector<std::string> logCsvColumns(int n_rotors, InputKind input, bool closed_loop);

class LogCsvWriter {
 public:
  ~LogCsvWriter();
  /// Returns "" or the reason the file cannot be written.
  std::string open(const std::string& path, const std::vector<std::pair<std::string, std::string>>& meta,
                   int n_rotors, InputKind input, bool closed_loop);
  void write(const LogRow& r);
  void flush();
  void close();
  bool isOpen() const { return f_ != nullptr; }

 private:
  std::FILE* f_ = nullptr;
  std::vector<char> buf_;  // stdio buffer, allocated at open()
  int n_ = 0;
  InputKind input_ = InputKind::Voltage;
  bool closed_loop_ = false;
  long rows_since_flush_ = 0;
};

/// A log read back: columns by name (empty cells are NaN = missing).
struct LogData {
  std::string file;
  std::vector<std::pair<std::string, std::string>> meta;
  std::vector<std::string> columns;          ///< recognised columns, in file order
  std::vector<std::string> ignored_columns;  ///< unknown columns, named so the user sees them
  std::map<std::string, std::vector<double>> data;
  std::size_t rows = 0;
  bool has(const std::string& c) const { return data.count(c) != 0; }
  const std::vector<double>& col(const std::string& c) const { return data.at(c); }
};

/// The per-motor input column prefix of a motor.input kind: "u" (voltage), "thr" (throttle),
/// "duty", "wcmd" (commanded speed) or "T" (thrust).
const char* inputColumnPrefix(InputKind k);
/// The plausibility bound of a Log CSV v1 channel (SI): "" when v lies inside it or the channel
/// has none, else "outside -250..250 rad/s: deg/s logged as rad/s?". A value outside is a unit
/// slip at the source, never a flight: readLogCsv and the mapping importer refuse it.
std::string implausibleValue(const std::string& channel, double v);
/// Is this a column name of Log CSV v1 (or a Rotorbench extension)?
bool isLogColumn(const std::string& name);
/// Read a Log CSV v1 file. Throws InputError naming file, line and column on malformed input
/// (no header, no t, non-numeric or NaN cells, non-increasing time, ragged rows).
LogData readLogCsv(const std::string& path);

}  // namespace rb
