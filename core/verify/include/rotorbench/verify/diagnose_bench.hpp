#pragma once
// The withheld-effect check of the diagnosis: synthetic "real" logs flown
// closed-loop by the engine with one hidden effect per case, realistic imperfections (gyro noise
// and bias, rotor-speed quantisation, time jitter, 5-10 % variation of the hidden effect's size),
// then diagnosed from the log and the nominal vehicle only. Seeded and deterministic.
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

namespace rb::diag {

struct BenchOptions {
  std::string vehicle = "enroute_qc730";
  unsigned seed = 1;
  bool small = false;  ///< the CI subset: four cases, on the rate chirps and doublets only
  std::vector<std::string> only;  ///< run only the cases whose names contain one of these
  std::string write_logs;         ///< if set, a folder: each case's logs are written there as Log CSV v1
  bool verbose = false;           ///< progress also lists every candidate's verdict per case
  std::function<void(const std::string&)> progress;
};

struct BenchCaseResult {
  std::string name;      ///< "inertia_x x1.15", "none (seed 2)", "outside: 3 Hz roll torque"
  std::string expected;  ///< candidate name, "" for no effect, "unexplained" for outside the library
  std::string got;       ///< top effect ("" = no candidate explains the gap)
  bool correct = false;
  /// Not the top effect, but named beside it as indistinguishable in this log (alternatives):
  /// on a gimbal stand, say, vehicle and ring inertia are one parameter per axis.
  bool among_alternatives = false;
  double shrink_pct = 0.0;  ///< held-out gap of the dominant channel closed by the top effect
  std::string dominant;
  std::size_t rows = 0;   ///< log rows diagnosed (training + held out, 500 Hz)
  double seconds = 0.0;   ///< wall time of the diagnosis alone (not the flights)
};

struct BenchResult {
  std::vector<BenchCaseResult> cases;
  double top1_pct = 0.0;           ///< of the cases with a library effect
  double median_shrink_pct = 0.0;  ///< over the cases with a library effect (mean of the middle two if even)
  double min_shrink_pct = 0.0;     ///< the smallest of those shrinks
  int false_positives = 0;         ///< no-effect cases where an effect was named
  bool outside_unexplained = false;
  std::string table() const;       ///< for the terminal
  /// The same as a Markdown table, without the wall times (a machine's, not the method's), for
  /// the docs: what the bench's result is, reproducible byte for byte.
  std::string markdown() const;
};

BenchResult runDiagnoseBench(const BenchOptions& o);

}  // namespace rb::diag
