// diagnose-bench (verify/diagnose_bench.hpp).
#include "rotorbench/verify/diagnose_bench.hpp"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>

#include "rotorbench/diagnose/candidates.hpp"
#include "rotorbench/diagnose/diagnose.hpp"
#include "rotorbench/diagnose/report.hpp"
#include "rotorbench/io/log_csv.hpp"
#include "rotorbench/io/log_import.hpp"
#include "rotorbench/io/vehicle_file.hpp"
#include "rotorbench/sim/maneuver.hpp"
#include "rotorbench/sim/simulation.hpp"

namespace rb::diag {
namespace {

constexpr double kLogRate_Hz = 500.0;

struct Imperfections {
  double gyro_noise_rad_s = 0.004, gyro_bias_rad_s = 0.002;
  double accel_noise_m_s2 = 0.05;
  double speed_quantum_rad_s = 0.5;  // rotor-speed telemetry resolution
  double jitter_s = 1e-4;            // logger timestamp jitter
};

// Fly a maneuver with the truth vehicle and log it as a real logger would.
LogData fly(const Vehicle& truth, const std::string& maneuver, std::mt19937* rng, const Imperfections& im,
            double outside_torque_N_m) {
  Simulation sim;
  RunOptions ro;
  ro.log_rate_Hz = kLogRate_Hz;
  const std::string err = sim.init(truth, loadManeuver(maneuver), ro);
  if (!err.empty()) throw std::runtime_error("diagnose-bench: " + maneuver + ": " + err);
  const int n = truth.n_rotors;
  LogData d;
  d.file = "synthetic " + maneuver;
  std::vector<std::string> cols = {"t", "p", "q", "r", "qw", "qx", "qy", "qz", "vx", "vy", "vz", "z", "ax", "ay", "az"};
  const std::string up = inputColumnPrefix(truth.motor.input);
  for (int i = 1; i <= n; ++i) cols.push_back(up + std::to_string(i)), cols.push_back("w" + std::to_string(i));
  d.columns = cols;
  std::normal_distribution<double> g(0.0, 1.0);
  const Eigen::Vector3d bias(im.gyro_bias_rad_s * g(*rng), im.gyro_bias_rad_s * g(*rng), im.gyro_bias_rad_s * g(*rng));
  const long every = std::max(1L, std::lround(1.0 / (kLogRate_Hz * ro.dt_s)));
  const double J_x = truth.J_B_kg_m2(0, 0);
  const auto push = [&](const LogRow& r) {
    // Outside the library: a 3 Hz roll torque of amplitude A (say a swinging payload) seen in the
    // rates as its integral A / (J 2 pi f) sin, which no candidate's physics produces.
    const double f = 3.0;
    const double dp = outside_torque_N_m / (J_x * 2.0 * 3.14159265358979 * f) * std::sin(2.0 * 3.14159265358979 * f * r.t_s);
    d.data["t"].push_back(r.t_s + im.jitter_s * g(*rng));
    for (int a = 0; a < 3; ++a)
      d.data[std::string(1, "pqr"[a])].push_back(r.omega_B_rad_s[a] + (a == 0 ? dp : 0.0) + bias[a] + im.gyro_noise_rad_s * g(*rng));
    const char* qn[4] = {"qw", "qx", "qy", "qz"};
    for (int a = 0; a < 4; ++a) d.data[qn[a]].push_back(r.q_WB[a]);
    d.data["vx"].push_back(r.v_W_m_s[0]);
    d.data["vy"].push_back(r.v_W_m_s[1]);
    d.data["vz"].push_back(r.v_W_m_s[2]);
    d.data["z"].push_back(r.p_W_m[2]);
    const char* an[3] = {"ax", "ay", "az"};
    for (int a = 0; a < 3; ++a) d.data[an[a]].push_back(r.specific_force_B[a] + im.accel_noise_m_s2 * g(*rng));
    for (int i = 0; i < n; ++i) {
      d.data[up + std::to_string(i + 1)].push_back(r.u[i]);
      d.data["w" + std::to_string(i + 1)].push_back(im.speed_quantum_rad_s * std::round(r.w_rad_s[i] / im.speed_quantum_rad_s));
    }
  };
  push(sim.sample());
  long k = 0;
  while (sim.step())
    if (++k % every == 0) push(sim.sample());
  if (sim.diverged()) throw std::runtime_error("diagnose-bench: " + maneuver + " diverged: " + sim.reason());
  d.rows = d.data["t"].size();
  // Jitter must not reorder samples.
  std::vector<double>& t = d.data["t"];
  for (std::size_t i = 1; i < t.size(); ++i) t[i] = std::max(t[i], t[i - 1] + 1e-6);
  return d;
}

struct Case {
  std::string name, expected;
  std::string candidate;  // library candidate that makes the truth ("" none)
  std::vector<double> offset_scales;  // truth = nominal + offset * scale, per parameter
  double outside_torque_frac = 0.0;   // of the hover roll-torque authority
};

std::vector<Case> cases(bool small) {
  std::vector<Case> c = {
      {"inertia_x x1.2", "inertia_x", "inertia_x", {2.0}},
      {"rate_damping", "rate_damping", "rate_damping", {3.0, 3.0, 3.0}},
      {"no effect (1)", "", "", {}},
      {"outside: 3 Hz roll torque", "unexplained", "", {}, 0.05},
  };
  if (small) return c;
  const std::vector<Case> more = {
      // (qc730: Ixx + Iyy = 0.166 only just exceeds Izz = 0.154, so Iyy may not shrink nor Izz grow much)
      {"inertia_y x1.2", "inertia_y", "inertia_y", {2.0}},
      {"inertia_z x0.8", "inertia_z", "inertia_z", {-2.0}},
      {"kT x0.9", "kT", "kT", {-1.0}},
      {"mass x1.1", "mass", "mass", {1.0}},
      {"arm_length x0.9", "arm_length", "arm_length", {-1.0}},
      {"cog_offset", "cog_offset", "cog_offset", {2.0, -1.5}},
      {"thrust_imbalance", "thrust_imbalance", "thrust_imbalance", {2.0, -1.0, 0.0}},
      {"kQ x1.15", "kQ", "kQ", {1.5}},
      {"back_emf: flux x1.05", "back_emf", "back_emf", {1.0, 0.0}},
      {"climb_inflow", "climb_inflow", "climb_inflow", {-1.0}},
      {"ground_effect", "ground_effect", "ground_effect", {}},
      {"sensor_lowpass 10 Hz", "sensor_lowpass", "sensor_lowpass", {5.3}},
      // Only in the libraries of vehicles that can have them (skipped on the others):
      {"motor_lag x1.6", "motor_lag", "motor_lag", {2.0}},
      {"gimbal_inertia +0.3 J", "gimbal_inertia", "gimbal_inertia", {3.0, 3.0, 3.0}},
      {"gimbal_friction", "gimbal_friction", "gimbal_friction", {3.0, 3.0, 3.0, 3.0, 3.0, 3.0}},
      {"rotor_drag", "rotor_drag", "rotor_drag", {3.0, 0.0}},
      {"body_drag", "body_drag", "body_drag", {25.0, 25.0, 25.0}},  // CdA about 0.05 m^2: the preset's own estimate
      {"gyroscopic x3", "gyroscopic", "gyroscopic", {6.0}},
      {"latency 10 ms", "latency", "latency", {2.0}},
      {"no effect (2)", "", "", {}},
      {"no effect (3)", "", "", {}},
  };
  c.insert(c.end(), more.begin(), more.end());
  return c;
}

// Whether --case selects this case (no filter: every case).
bool selected(const BenchOptions& o, const Case& cs) {
  return o.only.empty() || std::any_of(o.only.begin(), o.only.end(), [&](const std::string& s) {
           return cs.name.find(s) != std::string::npos;
         });
}

// The truth vehicle of a case: the nominal one with the case's candidate moved by its offsets
// (times a random 0.9 .. 1.1) inside the bounds. False when the candidate is not in the library
// of this vehicle (the case is skipped).
bool makeTruth(const Case& cs, const std::vector<Candidate>& lib, const BenchOptions& o, std::mt19937& rng,
               Vehicle* truth) {
  std::uniform_real_distribution<double> vary(0.9, 1.1);  // 5-10 % variation of the effect's size
  if (cs.candidate.empty()) return true;
  const Candidate* c = nullptr;
  for (const Candidate& x : lib)
    if (x.name == cs.candidate) c = &x;
  if (!c) {
    if (o.progress) o.progress(cs.name + ": skipped (" + cs.candidate + " is not in " + o.vehicle + "'s library)");
    return false;
  }
  std::vector<double> v = nominalValues(*c);
  const double f = vary(rng);
  for (std::size_t i = 0; i < v.size() && i < cs.offset_scales.size(); ++i)
    v[i] = std::clamp(v[i] + f * cs.offset_scales[i] * c->params[i].scale, c->params[i].lower, c->params[i].upper);
  c->apply(v.data(), truth);
  return true;
}

// The case's logs, flown with the truth vehicle.
LogSet flyCase(const Vehicle& truth, const BenchOptions& o, std::mt19937& rng, double torque) {
  LogSet set;
  const Imperfections im;
  // Rate chirps on every axis, a translation excitation (airspeed, climb and descent) and a
  // hover near the ground train; doublets and other variants of the last two are held out.
  // The CI subset's cases (inertia, rate damping, none, outside) need the rate flights only.
  std::vector<const char*> train = {"roll_chirp", "pitch_chirp", "yaw_chirp"};
  std::vector<const char*> hold = {"roll_doublet_cl", "pitch_doublet_cl", "yaw_doublet_cl"};
  if (!o.small) {
    train.insert(train.end(), {"excite_translate_cl", "ground_hover_cl"});
    hold.insert(hold.end(), {"excite_translate_b_cl", "ground_hover_b_cl"});
  }
  for (const char* m : train) set.train.push_back(fly(truth, m, &rng, im, torque));
  for (const char* m : hold) set.holdout.push_back(fly(truth, m, &rng, im, torque));
  set.split = o.small ? "by maneuver: the chirps train, the doublets are held out"
                      : "by maneuver: the chirps and the first variants train, the doublets and the second variants are held out";
  return set;
}

// The diagnosis judged against the hidden effect: named, among the alternatives, its shrink.
BenchCaseResult judgeCase(const Case& cs, const std::vector<Candidate>& lib, const DiagnosisResult& r) {
  BenchCaseResult c;
  c.name = cs.name;
  c.expected = cs.expected;
  c.got = r.top_effect;
  c.dominant = r.dominantName();
  // A motor-model candidate (kQ on a PMSM, back-EMF, motor lag) is judged on the rotor speeds
  // and reported beside the airframe's top effect, which must then name nothing else.
  const bool motor_case = std::any_of(lib.begin(), lib.end(), [&](const Candidate& x) {
    return x.name == cs.expected && x.needs == Needs::Motor;
  });
  c.correct = cs.expected == "unexplained" ? r.top_effect.empty()
              : motor_case                 ? r.motor_effect == cs.expected && r.top_effect.empty()
                                           : r.top_effect == cs.expected;
  if (motor_case) c.got = r.motor_effect + (r.top_effect.empty() ? "" : " + " + r.top_effect);
  c.among_alternatives = !c.correct && std::find(r.alternatives.begin(), r.alternatives.end(), cs.expected) != r.alternatives.end();
  for (const CandidateResult& cr : r.ranked)
    if (cr.name == (motor_case ? r.motor_effect : r.top_effect)) c.shrink_pct = cr.heldout_reduction_pct;
  return c;
}

// Counts over the cases for the summary line.
struct Tally {
  std::vector<double> shrinks;
  int with_effect = 0, right = 0;
};

void tallyCase(const Case& cs, const BenchCaseResult& c, const DiagnosisResult& r, Tally& t, BenchResult& br) {
  if (!cs.expected.empty() && cs.expected != "unexplained") {
    ++t.with_effect;
    t.right += c.correct;
    t.shrinks.push_back(c.correct ? c.shrink_pct : 0.0);
  }
  if (cs.expected.empty() && !r.top_effect.empty()) ++br.false_positives;
  if (cs.expected == "unexplained") br.outside_unexplained = r.top_effect.empty();
}

// --write-logs: the case's logs as Log CSV v1, named after the case and the maneuver.
void writeCaseLogs(const Case& cs, const LogSet& set, const BenchOptions& o) {
  std::string slug;
  for (const char ch : cs.name) slug += std::isalnum(static_cast<unsigned char>(ch)) ? ch : '_';
  std::filesystem::create_directories(o.write_logs);
  for (const LogData& d : set.train) writeLogData(d, o.write_logs + "/" + slug + "_train_" + d.file.substr(10) + ".csv");
  for (const LogData& d : set.holdout) writeLogData(d, o.write_logs + "/" + slug + "_holdout_" + d.file.substr(10) + ".csv");
}

// --verbose: the nominal gap per channel and every candidate's verdict.
void reportVerbose(const Case& cs, const DiagnosisResult& r, const BenchOptions& o) {
  o.progress("  " + cs.name + ": dominant " + r.dominantName() + "; " + r.summary);
  for (const ChannelGap& g : r.nominal) {
    char b[256];
    std::snprintf(b, sizeof b, "    gap %-5s rmse %10.4g  noise %10.4g  rms %10.4g", g.channel.name().c_str(), g.before.rmse,
                  g.before.noise_floor, g.before.rmse_zero);
    o.progress(b);
  }
  for (const std::string& line : rankedCandidatesText(r.ranked, "    ")) o.progress(line);
}

}  // namespace

std::string BenchResult::table() const {
  std::string s;
  char b[256];
  std::snprintf(b, sizeof b, "%-28s %-16s %-16s %-4s %7s  %-8s %7s %6s\n", "case", "expected", "named", "ok", "shrink",
                "dominant", "rows", "s");
  s += b;
  for (const BenchCaseResult& c : cases) {
    std::snprintf(b, sizeof b, "%-28s %-16s %-16s %-4s %6.0f%%  %-8s %7zu %6.2f\n", c.name.c_str(),
                  c.expected.empty() ? "(none)" : c.expected.c_str(), c.got.empty() ? "(none)" : c.got.c_str(),
                  c.correct ? "yes" : c.among_alternatives ? "alt" : "NO", c.shrink_pct, c.dominant.c_str(), c.rows, c.seconds);
    s += b;
  }
  std::snprintf(b, sizeof b, "top-1 %.0f %% (target >= 90), median shrink %.0f %% (target >= 70, minimum %.0f %%), false positives %d (target 0), outside case %s\n",
                top1_pct, median_shrink_pct, min_shrink_pct, false_positives, outside_unexplained ? "unexplained (ok)" : "ATTRIBUTED");
  s += b;
  const long alt = std::count_if(cases.begin(), cases.end(), [](const BenchCaseResult& c) { return c.among_alternatives; });
  if (alt > 0) {
    std::snprintf(b, sizeof b, "alt: %ld case(s) where the hidden effect was named beside the top one as indistinguishable in these logs\n", alt);
    s += b;
  }
  return s;
}

std::string BenchResult::markdown() const {
  std::string s = "| case | expected | named | right | shrink | dominant | rows |\n|---|---|---|---|---:|---|---:|\n";
  char b[256];
  for (const BenchCaseResult& c : cases) {
    std::snprintf(b, sizeof b, "| %s | %s | %s | %s | %.0f %% | %s | %zu |\n", c.name.c_str(),
                  c.expected.empty() ? "(none)" : c.expected.c_str(), c.got.empty() ? "(none)" : c.got.c_str(),
                  c.correct ? "yes" : c.among_alternatives ? "alt" : "no", c.shrink_pct, c.dominant.c_str(), c.rows);
    s += b;
  }
  std::snprintf(b, sizeof b, "\ntop-1 %.0f %%, median shrink %.0f %% (minimum %.0f %%), false positives %d, outside case %s\n",
                top1_pct, median_shrink_pct, min_shrink_pct, false_positives, outside_unexplained ? "unexplained" : "attributed");
  s += b;
  return s;
}

BenchResult runDiagnoseBench(const BenchOptions& o) {
  const Vehicle nominal = loadVehicle(o.vehicle);
  const std::vector<Candidate> lib = candidateLibrary(nominal);
  BenchResult br;
  Tally tally;
  unsigned k = 0;
  for (const Case& cs : cases(o.small)) {
    // The seed of a case depends on its place in the full list only, so --case reproduces it.
    std::mt19937 rng(o.seed * 7919u + k++);
    if (!selected(o, cs)) continue;
    Vehicle truth = nominal;
    if (!makeTruth(cs, lib, o, rng, &truth)) continue;
    const double torque = cs.outside_torque_frac * nominal.mass_kg * kGravity_m_s2 * nominal.rotors[0].r_B_m.head<2>().norm();
    const LogSet set = flyCase(truth, o, rng, torque);
    DiagnoseOptions dopt;
    std::size_t rows = 0;
    for (const LogData& d : set.train) rows += d.rows;
    for (const LogData& d : set.holdout) rows += d.rows;
    const auto t_diag = std::chrono::steady_clock::now();
    const DiagnosisResult r = diagnoseData(nominal, set, dopt);
    BenchCaseResult c = judgeCase(cs, lib, r);
    c.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_diag).count();
    c.rows = rows;
    tallyCase(cs, c, r, tally, br);
    if (!o.write_logs.empty()) writeCaseLogs(cs, set, o);
    if (o.verbose && o.progress) reportVerbose(cs, r, o);
    if (o.progress) o.progress(c.name + ": named " + (c.got.empty() ? "(none)" : c.got) + (c.correct ? " (ok)" : " (WRONG)"));
    br.cases.push_back(c);
  }
  // Top-1 rate, median and minimum shrink over the cases with a hidden library effect.
  br.top1_pct = tally.with_effect ? 100.0 * tally.right / tally.with_effect : 0.0;
  std::vector<double>& shrinks = tally.shrinks;
  if (!shrinks.empty()) {
    std::sort(shrinks.begin(), shrinks.end());
    const std::size_t n = shrinks.size();
    br.median_shrink_pct = n % 2 ? shrinks[n / 2] : 0.5 * (shrinks[n / 2 - 1] + shrinks[n / 2]);
    br.min_shrink_pct = shrinks.front();
  }
  return br;
}

}  // namespace rb::diag
