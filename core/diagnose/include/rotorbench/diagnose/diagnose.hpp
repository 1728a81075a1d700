#pragma once
// The sim-to-real gap diagnosis: where the model departs from a real log, which
// candidate effect causes it, and how far the gap shrinks once it is added, on held-out data the
// fit never saw. Fits use equation error (diagnose/replay.hpp), candidates come from
// diagnose/candidates.hpp, metrics from diagnose/metrics.hpp, the report from diagnose/report.hpp.
#include <functional>
#include <string>
#include <vector>

#include "rotorbench/diagnose/scoring.hpp"
#include "rotorbench/diagnose/types.hpp"
#include "rotorbench/io/log_csv.hpp"
#include "rotorbench/physics/vehicle.hpp"

namespace rb::diag {

struct DiagnoseOptions {
  std::string vehicle;                  ///< preset name or file
  std::vector<std::string> fragments;   ///< merged over the vehicle (identify output)
  std::vector<std::string> logs;        ///< training logs (Log CSV v1, or through `mapping`)
  std::vector<std::string> holdout;     ///< held-out logs; none: split every log by time
  std::string mapping;                  ///< presets/logs/ mapping for all logs ("" = Log CSV v1)
  double split = 0.7;                   ///< without holdout logs: first share of each log trains
  double smoothing_s = 0.05;            ///< equation-error differentiation window [s]
  double window_s = 0.5;                ///< output-error window [s]
  std::size_t max_fit_rows = 12000;     ///< training rows per fit evaluation (logs thinned evenly)
  int max_combination = 3;              ///< forward-stepwise combination size
  Thresholds thresholds;                ///< the decision thresholds (diagnose/scoring.hpp)
  std::function<void(const std::string&)> progress;  ///< one line per step (may be empty)
};

/// Logs already loaded, split into training and held-out parts.
struct LogSet {
  std::vector<LogData> train, holdout;
  std::string split;  ///< how ("by flight: ...", "by time: first 70 % of each log")
};

/// Load vehicle and logs, split, diagnose. Throws InputError for bad input.
DiagnosisResult diagnose(const DiagnoseOptions& o);
/// The logs of `o` loaded (through o.mapping, rotors numbered as o.vehicle) and split into
/// training and held-out parts, as diagnose() does. Throws InputError for bad input.
LogSet loadLogSet(const DiagnoseOptions& o);
/// The diagnosis proper, on loaded data (also what diagnose-bench calls).
DiagnosisResult diagnoseData(const Vehicle& nominal, const LogSet& data, const DiagnoseOptions& o);

/// Rows [first, last) of a log (metadata kept, time unchanged).
LogData sliceRows(const LogData& d, std::size_t first, std::size_t last);

}  // namespace rb::diag
