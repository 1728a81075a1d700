#pragma once
// The diagnosis's validation: flights from the independent truth generator (core/truth: its own
// rigid body, blade-element rotors, DC motors, controller and sensors, sharing no code with the
// engine) with one hidden effect per case, diagnosed with the vehicle's datasheet as the preset.
//
// The case list is frozen: each case's seed is fixed in this module, the tuning set and the
// hold-out set are drawn apart, and the hold-out set is run only to report. The diagnosis's
// thresholds may be studied on the tuning set (with the ±50 % sensitivity sweep), never on the
// hold-out set.
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "rotorbench/diagnose/diagnose.hpp"
#include "rotorbench/physics/vehicle.hpp"
#include "rotorbench/truth/flight.hpp"

namespace rb::verify {

enum class CaseSet { Tuning, Holdout };
const char* toString(CaseSet s);

struct IndependentCase {
  std::string id;                ///< "micro/inertia_x/t1": class, hidden effect, set and index
  truth::VehicleClass vehicle = truth::VehicleClass::Micro;
  truth::Hidden hidden = truth::Hidden::None;
  CaseSet set = CaseSet::Tuning;
  unsigned long seed = 0;        ///< fixed here, never derived from a run
  /// The candidate a right answer names: "" for nothing hidden, "unexplained" for the effects
  /// outside the library (payload, gust, loose arm).
  std::string expected;
  bool motor = false;            ///< the right answer is the motor finding (airframe: nothing)
};

/// Every case, tuning and hold-out, in a fixed order.
const std::vector<IndependentCase>& independentCases();

/// The preset a user would write from the truth vehicle's datasheet: the class's preset file
/// (crazyflie21_brushed, enroute_qc730) with the datasheet's numbers, the effects that are
/// physically always there on (gyroscopic, rotor acceleration, climb inflow) and the sensor's
/// nominal filter.
Vehicle datasheetVehicle(truth::VehicleClass c);

/// A truth flight as the engine's log: every stream interpolated onto the gyro's clock, as the
/// autopilot-log import does, left empty across its gaps. The rotor speeds w1..w4 are put back
/// by the telemetry's transport delay (the datasheet's), so that each row's speed is the rotor's
/// at the row's time, as a log reader corrects a stream of known latency.
LogData toLogData(const truth::Log& log, const std::string& file, double rotor_telemetry_delay_s = 0.0);

struct IndependentOptions {
  std::vector<CaseSet> sets = {CaseSet::Tuning};  ///< which sets to run
  std::vector<std::string> only;                  ///< run only the cases whose id contains one of these
  double duration_s = 20.0;                       ///< per flight (one trains, one is held out)
  std::string write_logs;                         ///< if set, a folder for each case's logs (Log CSV v1)
  bool verbose = false;                           ///< progress also lists every candidate's verdict per case
  diag::DiagnoseOptions diagnose;                 ///< the diagnosis's options (thresholds under study)
  std::function<void(const std::string&)> progress;
};

struct IndependentCaseResult {
  IndependentCase spec;
  double magnitude = 0.0;          ///< the hidden magnitude drawn
  std::string top_effect, motor_effect;
  std::vector<std::string> findings;  ///< "group: candidate"
  bool correct = false;            ///< strict: see IndependentResult
  double shrink_pct = 0.0;         ///< held-out RMSE reduction of the dominant channel by the named effect
  double closed_pct = 0.0;         ///< share of the held-out gap above the noise floor the named effect closes
  std::string dominant;
  std::string error;               ///< a flight or diagnosis that failed (counted wrong)
  double seconds = 0.0;            ///< the diagnosis alone
  std::vector<std::string> details;  ///< with IndependentOptions::verbose: every candidate's verdict, one per line
};

/// Per set: the targets' numbers.
struct SetScore {
  CaseSet set = CaseSet::Tuning;
  int library_cases = 0, library_right = 0;  ///< hidden effect in the library
  int none_cases = 0, false_positives = 0;   ///< nothing hidden; any finding is a false positive
  int outside_cases = 0, outside_unexplained = 0;
  double median_shrink_pct = 0.0, min_shrink_pct = 0.0;  ///< over library cases (a wrong answer counts 0)
  double top1_pct() const { return library_cases ? 100.0 * library_right / library_cases : 0.0; }
};

struct IndependentResult {
  std::vector<IndependentCaseResult> cases;
  std::vector<SetScore> scores;
  std::string table() const;  ///< per case, then per set against the targets
};

/// Strict scoring of one diagnosis: for an airframe truth the top effect is the hidden one and
/// no motor effect is claimed; for a motor truth the motor finding is it and the airframe names
/// nothing; nothing hidden: no finding at all; outside the library: no airframe effect named.
bool strictlyRight(const IndependentCase& c, const diag::DiagnosisResult& r);

IndependentResult runIndependentBench(const IndependentOptions& o);

}  // namespace rb::verify
