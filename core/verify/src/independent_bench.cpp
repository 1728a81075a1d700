// The diagnosis's validation on the independent truth generator (verify/independent_bench.hpp).
#include "rotorbench/verify/independent_bench.hpp"

#include "rotorbench/diagnose/report.hpp"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <stdexcept>

#include "rotorbench/io/input_error.hpp"
#include "rotorbench/io/log_csv.hpp"
#include "rotorbench/io/vehicle_file.hpp"
#include "rotorbench/logs/channel_map.hpp"

namespace rb::verify {
namespace {

using truth::Hidden;
using truth::VehicleClass;

struct Expectation {
  Hidden hidden;
  const char* micro;  // the candidate a right answer names on each class; nullptr: not flown
  const char* heavy;
  bool motor_micro, motor_heavy;
};

// What each hidden effect is called in the candidate library (diagnose/candidates.hpp). On the
// heavy class the motor is a PMSM driven by voltage, so kQ acts through the rotor speeds and is
// judged there; the micro class's motor is a first-order lag. A rotor-inertia error changes the
// spin-up, the gyroscopic torque and the rotor-acceleration torque: its name is rotor_inertia.
constexpr Expectation kExpect[] = {
    {Hidden::None, "", "", false, false},
    {Hidden::InertiaX, "inertia_x", "inertia_x", false, false},
    {Hidden::InertiaY, "inertia_y", "inertia_y", false, false},
    {Hidden::InertiaZ, "inertia_z", "inertia_z", false, false},
    {Hidden::Mass, "mass", "mass", false, false},
    {Hidden::ThrustCoeff, "kT", "kT", false, false},
    {Hidden::TorqueCoeff, "kQ", "kQ", false, true},
    {Hidden::ArmLength, "arm_length", "arm_length", false, false},
    {Hidden::CogOffset, "cog_offset", "cog_offset", false, false},
    {Hidden::ThrustImbalance, "thrust_imbalance", "thrust_imbalance", false, false},
    {Hidden::RateDamping, "rate_damping", "rate_damping", false, false},
    {Hidden::BodyDrag, "body_drag", "body_drag", false, false},
    {Hidden::RotorDrag, "rotor_drag", "rotor_drag", false, false},
    {Hidden::GroundEffect, "ground_effect", "ground_effect", false, false},
    {Hidden::MotorLag, "motor_lag", nullptr, true, true},
    {Hidden::BackEmf, nullptr, "back_emf", true, true},
    // Battery sag is not flown: the heavy class's logs give motor voltages reconstructed with the
    // logged battery voltage, which carry the sag; it is a model error only for duty inputs,
    // which neither class has.
    {Hidden::BatterySag, nullptr, nullptr, true, true},
    {Hidden::RotorInertia, "rotor_inertia", "rotor_inertia", false, false},
    {Hidden::Latency, "latency", "latency", false, false},
    {Hidden::SensorLowpass, "sensor_lowpass", "sensor_lowpass", false, false},
    {Hidden::Payload, "unexplained", "unexplained", false, false},
    {Hidden::Gust, "unexplained", "unexplained", false, false},
    {Hidden::LooseArm, "unexplained", "unexplained", false, false},
};

// Nothing-hidden cases per class and set: the false-positive count needs several.
constexpr int kNoneCases = 4;

// Seeds: fixed per case, the tuning set from 1000 and the hold-out set from 900000, so that no
// run of one set can reach the other's flights.
constexpr unsigned long kTuningSeed = 1000, kHoldoutSeed = 900000;

std::vector<IndependentCase> buildCases() {
  std::vector<IndependentCase> out;
  for (const CaseSet set : {CaseSet::Tuning, CaseSet::Holdout}) {
    unsigned long seed = set == CaseSet::Tuning ? kTuningSeed : kHoldoutSeed;
    for (const VehicleClass vc : {VehicleClass::Micro, VehicleClass::Heavy}) {
      const char* cls = vc == VehicleClass::Micro ? "micro" : "heavy";
      for (const Expectation& e : kExpect) {
        const char* name = vc == VehicleClass::Micro ? e.micro : e.heavy;
        if (!name) continue;
        const int repeats = e.hidden == Hidden::None ? kNoneCases : 1;
        for (int k = 1; k <= repeats; ++k) {
          IndependentCase c;
          c.vehicle = vc;
          c.hidden = e.hidden;
          c.set = set;
          c.seed = seed++;
          c.expected = name;
          c.motor = vc == VehicleClass::Micro ? e.motor_micro : e.motor_heavy;
          c.id = std::string(cls) + "/" + truth::toString(e.hidden) + "/" + (set == CaseSet::Tuning ? "t" : "h") +
                 std::to_string(k);
          out.push_back(c);
        }
      }
    }
  }
  return out;
}

bool selected(const IndependentOptions& o, const IndependentCase& c) {
  if (std::find(o.sets.begin(), o.sets.end(), c.set) == o.sets.end()) return false;
  return o.only.empty() || std::any_of(o.only.begin(), o.only.end(), [&](const std::string& s) {
           return c.id.find(s) != std::string::npos;
         });
}

std::string slug(const std::string& s) {
  std::string out;
  for (const char ch : s) out += std::isalnum(static_cast<unsigned char>(ch)) ? ch : '_';
  return out;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// The named effect's held-out RMSE reduction of the dominant channel (w1 for a motor finding).
double shrinkOf(const diag::DiagnosisResult& r, const std::string& name) {
  for (const diag::CandidateResult& cr : r.ranked)
    if (cr.name == name) return cr.heldout_reduction_pct;
  return 0.0;
}

// The heavy class's ESC applies u V_terminal / V_ref for a command u (truth/flight.hpp); the
// engine's voltage input is the motor's voltage, as the thesis logs it. A user turns the logged
// commands into motor voltages with the logged battery voltage, as here: u vbat / V_ref.
void commandsToMotorVoltages(const truth::Datasheet& d, LogData* log) {
  const double v_ref = d.cells * d.cell_full_V;
  if (!log->has("vbat") || !(v_ref > 0.0)) throw std::runtime_error(log->file + ": no vbat to turn commands into voltages");
  const std::vector<double>& vbat = log->col("vbat");
  for (int i = 1; i <= static_cast<int>(d.rotor_position_B_m.size()); ++i) {
    std::vector<double>& u = log->data.at("u" + std::to_string(i));
    for (std::size_t k = 0; k < u.size(); ++k) u[k] *= vbat[k] / v_ref;
  }
}

IndependentCaseResult runCase(const IndependentCase& c, const IndependentOptions& o) {
  IndependentCaseResult res;
  res.spec = c;
  truth::CaseSpec spec;
  spec.vehicle = c.vehicle;
  spec.hidden = c.hidden;
  spec.duration_s = o.duration_s;
  spec.seed = c.seed;
  try {
    const truth::Log train = truth::fly(spec, 0), hold = truth::fly(spec, 1);
    res.magnitude = train.magnitude;
    diag::LogSet set;
    const double telemetry_delay_s = truth::datasheet(c.vehicle).telemetry_delay_s;
    set.train.push_back(toLogData(train, c.id + " training flight", telemetry_delay_s));
    set.holdout.push_back(toLogData(hold, c.id + " held-out flight", telemetry_delay_s));
    if (c.vehicle == VehicleClass::Heavy)
      for (LogData* d : {&set.train[0], &set.holdout[0]}) commandsToMotorVoltages(truth::datasheet(c.vehicle), d);
    set.split = "by flight: the second flight of the same vehicle is held out";
    if (!o.write_logs.empty()) {
      std::filesystem::create_directories(o.write_logs);
      writeLogData(set.train[0], o.write_logs + "/" + slug(c.id) + "_train.csv");
      writeLogData(set.holdout[0], o.write_logs + "/" + slug(c.id) + "_holdout.csv");
    }
    const auto t0 = std::chrono::steady_clock::now();
    const diag::DiagnosisResult r = diag::diagnoseData(datasheetVehicle(c.vehicle), set, o.diagnose);
    res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    res.top_effect = r.top_effect;
    res.motor_effect = r.motor_effect;
    for (const auto& [group, name] : r.findings) res.findings.push_back(group + ": " + name);
    res.dominant = r.dominantName();
    res.correct = strictlyRight(c, r);
    if (o.verbose) res.details = diag::rankedCandidatesText(r.ranked, "    ");
    for (const diag::CandidateResult& cr : r.ranked)
      if (cr.name == (r.top_effect.empty() ? r.motor_effect : r.top_effect)) res.closed_pct = cr.heldout_closed_pct;
    if (res.correct && !c.expected.empty() && c.expected != "unexplained") res.shrink_pct = shrinkOf(r, c.expected);
  } catch (const std::exception& e) {
    res.error = e.what();
  }
  return res;
}

SetScore score(CaseSet set, const std::vector<IndependentCaseResult>& cases) {
  SetScore s;
  s.set = set;
  std::vector<double> shrinks;
  for (const IndependentCaseResult& r : cases) {
    if (r.spec.set != set) continue;
    if (r.spec.expected.empty()) {
      ++s.none_cases;
      s.false_positives += !r.correct;
    } else if (r.spec.expected == "unexplained") {
      ++s.outside_cases;
      s.outside_unexplained += r.correct;
    } else {
      ++s.library_cases;
      s.library_right += r.correct;
      shrinks.push_back(r.correct ? r.shrink_pct : 0.0);
    }
  }
  s.median_shrink_pct = median(shrinks);
  s.min_shrink_pct = shrinks.empty() ? 0.0 : *std::min_element(shrinks.begin(), shrinks.end());
  return s;
}

}  // namespace

const char* toString(CaseSet s) { return s == CaseSet::Tuning ? "tuning" : "hold-out"; }

const std::vector<IndependentCase>& independentCases() {
  static const std::vector<IndependentCase> cases = buildCases();
  return cases;
}

Vehicle datasheetVehicle(VehicleClass c) {
  const truth::Datasheet d = truth::datasheet(c);
  Vehicle v = loadVehicle(c == VehicleClass::Micro ? "crazyflie21_brushed" : "enroute_qc730");
  v.name = d.name + " (datasheet)";
  v.mass_kg = d.mass_kg;
  v.J_B_kg_m2 = d.inertia_diag_kg_m2.asDiagonal();
  if (d.rotor_position_B_m.size() != static_cast<std::size_t>(v.n_rotors))
    throw std::runtime_error("datasheet " + d.name + ": rotor count differs from its preset");
  for (int i = 0; i < v.n_rotors; ++i) {
    RotorGeometry& r = v.rotors[static_cast<std::size_t>(i)];
    r.r_B_m = d.rotor_position_B_m[static_cast<std::size_t>(i)];
    r.spin = d.spin[static_cast<std::size_t>(i)];
    r.thrust_scale = 1.0;
  }
  v.prop.kT_N_s2 = d.kT_N_per_rad2_s2;
  v.prop.kQ_N_m_s2 = d.kQ_N_m_per_rad2_s2;
  v.prop.diameter_m = d.prop_diameter_m;
  v.prop.pitch_m = d.prop_pitch_m;
  v.prop.rotor_inertia_kg_m2 = d.rotor_inertia_kg_m2;
  v.prop.max_speed_rad_s = d.max_speed_rad_s;
  if (v.motor.model == MotorModel::FirstOrder) {
    v.motor.tau_up_s = d.tau_up_s;
    v.motor.tau_down_s = d.tau_down_s;
  } else {
    // A DC motor's Q = Ke (V - Ke w) / R_dc is the engine's PMSM (thesis eqs. 1.2-1.5: i =
    // (V / sqrt 3 - ke w) / R, Q = 1.5 ke i) for ke = Ke / sqrt 3 (flux = ke / pole pairs) and
    // R = R_dc / 2: the same torque at every voltage and speed.
    v.motor.flux_linkage_Wb = d.ke_V_s_per_rad / (std::sqrt(3.0) * v.motor.pole_pairs);
    v.motor.resistance_ohm = 0.5 * d.resistance_ohm;
    v.motor.inductance_H = 0.0;
    v.battery.cells = d.cells;
    v.battery.cell_full_V = d.cell_full_V;
    v.battery.internal_resistance_ohm = d.internal_resistance_ohm;
    v.battery.capacity_C = 3600.0 * d.capacity_Ah;
  }
  for (int e = 0; e < kEffectCount; ++e) v.effects.set(static_cast<Effect>(e), false);
  for (const Effect e : {Effect::Gyroscopic, Effect::RotorAccel, Effect::ClimbInflow, Effect::Sensor}) v.effects.set(e, true);
  // The flight controller's gyro filter is a second-order Butterworth; the engine's sensor
  // effect is first order. The first-order filter of the same low-frequency group delay,
  // sqrt 2 / (2 pi fc) for the Butterworth, has its corner at fc / sqrt 2.
  v.effects.sensor_latency_s = d.gyro_latency_s;
  v.effects.sensor_cutoff_Hz = d.gyro_cutoff_Hz / std::sqrt(2.0);
  const std::string err = validate(v);
  if (!err.empty()) throw std::runtime_error("datasheet " + d.name + ": " + err);
  return v;
}

LogData toLogData(const truth::Log& log, const std::string& file, double rotor_telemetry_delay_s) {
  if (!std::isfinite(rotor_telemetry_delay_s)) throw std::invalid_argument(file + ": rotor telemetry delay must be finite");
  LogData d;
  d.file = file;
  for (const auto& [k, val] : log.meta) d.meta.emplace_back(k, val);
  const std::vector<double>& clock = log.data.at("t");
  d.rows = clock.size();
  for (const std::string& name : log.columns) {
    const std::vector<double>& v = log.data.at(name);
    d.columns.push_back(name);
    const bool rotor_speed = name.size() == 2 && name[0] == 'w' && name[1] >= '1' && name[1] <= '9';
    const double shift_s = rotor_speed ? rotor_telemetry_delay_s : 0.0;
    if (name == "t" || (shift_s == 0.0 && std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); }))) {
      d.data[name] = v;
      continue;
    }
    alog::Series s;
    s.field = name;
    for (std::size_t k = 0; k < v.size(); ++k)
      if (std::isfinite(v[k])) s.t_s.push_back(clock[k] - shift_s), s.value.push_back(v[k]);
    d.data[name] = alog::resample(s, clock);
  }
  return d;
}

bool strictlyRight(const IndependentCase& c, const diag::DiagnosisResult& r) {
  if (c.expected.empty()) return r.top_effect.empty() && r.motor_effect.empty() && r.findings.empty();
  if (c.expected == "unexplained") return r.top_effect.empty() && r.motor_effect.empty();
  // A candidate judged on both replays (kQ and rotor inertia with a PMSM) is one finding in both
  // places, not an extra claim.
  if (c.motor) return r.motor_effect == c.expected && (r.top_effect.empty() || r.top_effect == c.expected);
  return r.top_effect == c.expected && (r.motor_effect.empty() || r.motor_effect == c.expected);
}

IndependentResult runIndependentBench(const IndependentOptions& o) {
  IndependentResult out;
  for (const IndependentCase& c : independentCases()) {
    if (!selected(o, c)) continue;
    IndependentCaseResult r = runCase(c, o);
    if (o.progress) {
      const std::string named = r.top_effect.empty() ? "(none)" : r.top_effect;
      o.progress(c.id + ": expected " + (c.expected.empty() ? "(none)" : c.expected) + ", named " + named +
                 (r.motor_effect.empty() ? "" : " + motor " + r.motor_effect) +
                 (r.error.empty() ? (r.correct ? " (ok)" : " (WRONG)") : " (ERROR: " + r.error + ")"));
      for (const std::string& line : r.details) o.progress(line);
    }
    out.cases.push_back(std::move(r));
  }
  for (const CaseSet s : o.sets) out.scores.push_back(score(s, out.cases));
  return out;
}

std::string IndependentResult::table() const {
  std::string s;
  char b[320];
  std::snprintf(b, sizeof b, "%-30s %-16s %-26s %-4s %7s %7s %8s %-8s %6s\n", "case", "expected", "named", "ok", "closed",
                "shrink", "size", "dominant", "s");
  s += b;
  for (const IndependentCaseResult& c : cases) {
    std::string named = c.top_effect.empty() ? "(none)" : c.top_effect;
    if (!c.motor_effect.empty()) named += " +m " + c.motor_effect;
    if (!c.error.empty()) named = "error";
    std::snprintf(b, sizeof b, "%-30s %-16s %-26s %-4s %6.0f%% %6.0f%% %8.3g %-8s %6.2f\n", c.spec.id.c_str(),
                  c.spec.expected.empty() ? "(none)" : c.spec.expected.c_str(), named.c_str(), c.correct ? "yes" : "NO",
                  c.closed_pct, c.shrink_pct, c.magnitude, c.dominant.c_str(), c.seconds);
    s += b;
    if (!c.error.empty()) s += "    " + c.error + "\n";
  }
  for (const SetScore& sc : scores) {
    std::snprintf(b, sizeof b,
                  "%s set: top-1 %.0f %% of %d (target >= 95), false positives %d of %d nothing-hidden (target 0), "
                  "outside unexplained %d of %d (target >= 90 %%), median shrink %.0f %% (target >= 80), minimum %.0f %%\n",
                  toString(sc.set), sc.top1_pct(), sc.library_cases, sc.false_positives, sc.none_cases,
                  sc.outside_unexplained, sc.outside_cases, sc.median_shrink_pct, sc.min_shrink_pct);
    s += b;
  }
  return s;
}

}  // namespace rb::verify
