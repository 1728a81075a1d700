// rb::diag replay (diagnose/replay.hpp): equation error and multiple-shooting output error.
// Physics, not plumbing: a log flown closed-loop by rb::Simulation replays through the model that
// flew it with near-zero error by both methods and both drives; a changed model (inertia x1.2,
// rate damping on, sensor lag) shows the expected sign and size of error; the real thesis roll
// doublet and the real Crazyflie flight replay with finite gaps of plausible size (printed).
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "rotorbench/diagnose/replay.hpp"
#include "rotorbench/io/log_import.hpp"
#include "rotorbench/io/vehicle_file.hpp"
#include "rotorbench/sim/simulation.hpp"
#include "test_data.hpp"
#include "test_support.hpp"
#include "diagnose/synthetic_flight.hpp"

namespace {

using rb::diag::Drive;
using rb::diag::Prediction;

const std::string kData = rbtest::dataRoot();

using rbtest::fly;

// Measured against predicted over the rows where both are finite.
struct Compare {
  std::size_t n = 0;
  double rmse = 0, rms = 0, corr = 0, slope = 0;  // slope: least squares of predicted on measured
};
Compare compare(const std::vector<double>& m, const std::vector<double>& p) {
  Compare c;
  double sm = 0, sp = 0;
  for (std::size_t k = 0; k < m.size(); ++k)
    if (std::isfinite(m[k]) && std::isfinite(p[k])) ++c.n, sm += m[k], sp += p[k];
  if (c.n < 2) return c;
  sm /= double(c.n);
  sp /= double(c.n);
  double smm = 0, spp = 0, smp = 0, se = 0, s2 = 0;
  for (std::size_t k = 0; k < m.size(); ++k)
    if (std::isfinite(m[k]) && std::isfinite(p[k])) {
      smm += (m[k] - sm) * (m[k] - sm);
      spp += (p[k] - sp) * (p[k] - sp);
      smp += (m[k] - sm) * (p[k] - sp);
      se += (p[k] - m[k]) * (p[k] - m[k]);
      s2 += m[k] * m[k];
    }
  c.rmse = std::sqrt(se / double(c.n));
  c.rms = std::sqrt(s2 / double(c.n));
  c.corr = smp / std::sqrt(smm * spp);
  c.slope = smp / smm;
  return c;
}
Compare compare(const Prediction& p, const rb::diag::Channel& c) { return compare(p.measured.at(c), p.predicted.at(c)); }
Compare compare(const Prediction& p, const std::string& c) { return compare(p, rb::diag::Channel(c)); }
Compare compare(const Prediction& p, const char* c) { return compare(p, rb::diag::Channel(c)); }

void print(const char* what, const Prediction& p, const std::vector<std::string>& chans) {
  for (const std::string& c : chans) {
    const Compare s = compare(p, c);
    std::printf("  %-34s %-6s n %5zu  rmse %.4g  rms(measured) %.4g  corr %.4f  slope %.4f\n", what, c.c_str(), s.n,
                s.rmse, s.rms, s.corr, s.slope);
  }
}

rb::Model model(const rb::Vehicle& v) {
  rb::Model m;
  EXPECT_EQ(m.init(v), "");
  return m;
}

}  // namespace


namespace {

// Roll, pitch and yaw doublets, overlapping, and a climb-rate step, in closed loop: every rate,
// attitude and the vertical channel are excited, and the yaw doublet drives the rotor speeds
// apart (the rotor-acceleration and drag torques).
const char* const kThreeAxis = R"(
[maneuver]
name = "three_axis_cl"
description = "test: roll, pitch and yaw doublets and a climb step, closed loop"
mode = "closed_loop"
duration = { value = 4.0, unit = "s", source = "test" }
initial_altitude = { value = 10.0, unit = "m", source = "test" }
[[segment]]
channel = "roll_angle"
shape = "doublet"
start = { value = 0.3, unit = "s", source = "test" }
end = { value = 1.9, unit = "s", source = "test" }
amplitude = { value = 10.0, unit = "deg", source = "test" }
[[segment]]
channel = "pitch_angle"
shape = "doublet"
start = { value = 0.8, unit = "s", source = "test" }
end = { value = 2.4, unit = "s", source = "test" }
amplitude = { value = 8.0, unit = "deg", source = "test" }
[[segment]]
channel = "yaw_angle"
shape = "doublet"
start = { value = 1.3, unit = "s", source = "test" }
end = { value = 2.9, unit = "s", source = "test" }
amplitude = { value = 15.0, unit = "deg", source = "test" }
[[segment]]
channel = "climb_rate"
shape = "step"
start = { value = 2.0, unit = "s", source = "test" }
end = { value = 3.0, unit = "s", source = "test" }
amplitude = { value = 1.0, unit = "m/s", source = "test" }
)";

const std::vector<std::string> kVehicles = {"enroute_qc730", "crazyflie21_brushed"};

rb::LogData threeAxis(const rb::Vehicle& v) { return fly(v, rb::loadManeuverFromString(kThreeAxis, "three_axis_cl.toml")); }

// The preset with the velocity-dependent effects on (body drag, rotor drag and flapping), so the
// replayed attitude and velocity matter and the specific force has in-plane parts.
rb::Vehicle withDrag(const std::string& name) {
  rb::Vehicle v = rb::loadVehicle(name);
  EXPECT_EQ(rb::setEffect(&v, rb::Effect::BodyDrag, true), "");
  EXPECT_EQ(rb::setEffect(&v, rb::Effect::RotorDrag, true), "");
  return v;
}

double medianDt(const rb::LogData& d) {
  std::vector<double> dt;
  for (std::size_t k = 1; k < d.rows; ++k) dt.push_back(d.col("t")[k] - d.col("t")[k - 1]);
  std::nth_element(dt.begin(), dt.begin() + static_cast<long>(dt.size() / 2), dt.end());
  return dt[dt.size() / 2];
}

}  // namespace

TEST(DiagReplaySynthetic, SameModelEquationError) {
  for (const std::string& name : kVehicles) {
    const rb::Vehicle v = withDrag(name);
    const rb::LogData log = threeAxis(v);
    rb::diag::ReplayReport rep;
    const Prediction p = rb::diag::equationError(model(v), log, {}, &rep);
    std::printf("%s three-axis: %s\n", name.c_str(), rep.summary().c_str());
    print("same model, equation error", p, {"pdot", "qdot", "rdot", "ax", "ay", "az"});
    // Only a 0.025 s half-window is lost at each end of the log.
    const double h = medianDt(log);
    EXPECT_LE(log.rows - rep.samples_predicted, 2 * static_cast<std::size_t>(std::ceil(0.025 / h)) + 2);
    // Both sides go through the same filter (the local-quadratic slope D), so for the model that
    // flew the log the only difference is the trapezoid rule under D: a relative error
    // (h^2 / 12) w^2 at the angular frequency w; the 0.05 s window passes up to about 10 Hz.
    const double w_pass = 2.0 * rb::kPi * 0.5 / 0.05;
    const double rel_tol = h * h / 12.0 * w_pass * w_pass;
    // Yaw also carries the rotor-acceleration torque, which the replay integrates exactly (J_r w).
    for (const char* c : {"pdot", "qdot", "rdot"}) {
      const Compare s = compare(p, c);
      EXPECT_LE(s.rmse, rel_tol * s.rms) << name << " " << c;
    }
    // Specific force at the logged state is the simulation's own: equal to rounding.
    for (const char* c : {"ax", "ay", "az"}) {
      const Compare s = compare(p, c);
      EXPECT_GT(s.rms, 0.01) << c << ": drag gives an in-plane specific force";
      EXPECT_LE(s.rmse, 1e-12 * s.rms) << name << " " << c;
    }
  }
}

TEST(DiagReplaySynthetic, SameModelOutputError) {
  for (const std::string& name : kVehicles) {
    const rb::Vehicle v = withDrag(name);
    const rb::LogData log = threeAxis(v);
    const double h = medianDt(log);
    for (const Drive d : {Drive::MeasuredSpeeds, Drive::Inputs}) {
      rb::diag::OutputErrorOptions o;
      o.drive = d;
      rb::diag::ReplayReport rep;
      const Prediction p = rb::diag::outputError(v, log, o, &rep);
      std::printf("%s three-axis: %s\n", name.c_str(), rep.summary().c_str());
      std::vector<std::string> chans = {"p", "q", "r", "phi", "theta", "psi", "vz", "ax", "ay", "az"};
      if (d == Drive::Inputs) chans.insert(chans.end(), {"w1", "w2", "w3", "w4"});
      print(rb::diag::toString(d), p, chans);
      EXPECT_EQ(rep.windows_run, static_cast<int>(std::ceil(4.0 / 0.5 - 1e-9)));
      EXPECT_EQ(rep.windows_diverged, 0);
      EXPECT_EQ(rep.samples_predicted, log.rows);
      // Measured speeds: the flight's rotor speeds between two rows are not linear in time, the
      // replay's are. With the motor lag tau the deviation is about (h/tau)^2 / 8 of the speed
      // change, 3e-4 for the Crazyflie (h 2 ms, tau 40 ms); the tolerance is 3x that, with
      // tau 40 ms for both (the QC730's PMSM is slower: (1.5 p^2 lambda^2 / R + 2 kQ w) / J_r
      // = 12.7 1/s, 79 ms).
      // Inputs: the same held inputs and RK4 as the flight, 1 ms against its 0.1 ms steps; the
      // global error of RK4 goes as (dt / tau)^4 = 4e-7 for tau 40 ms.
      const double rel_tol = d == Drive::MeasuredSpeeds ? 3.0 * h * h / (8.0 * 0.04 * 0.04) : 4e-6;
      for (const std::string& c : chans) {
        const Compare s = compare(p, c);
        EXPECT_LE(s.rmse, rel_tol * s.rms) << name << " " << rb::diag::toString(d) << " " << c;
      }
    }
  }
}

// Inertia x1.2 about roll: on a pure roll doublet (q = r = 0, so no (Iyy - Izz) q r coupling
// and no gyroscopic roll torque -q h_z) every roll acceleration scales by exactly 1/1.2.
TEST(DiagReplaySynthetic, RollInertiaTwentyPercentHigher) {
  for (const std::string& name : kVehicles) {
    const rb::Vehicle v = rb::loadVehicle(name);
    const rb::LogData log = fly(v, rb::loadManeuver("roll_doublet_cl"));
    rb::Vehicle heavy = v;
    heavy.J_B_kg_m2(0, 0) *= 1.2;
    const Prediction p = rb::diag::equationError(model(heavy), log);
    const Compare s = compare(p, "pdot");
    std::printf("%s, Ixx x1.2: equation-error pdot slope %.5f (1/1.2 = %.5f), rmse %.4g of rms %.4g\n",
                name.c_str(), s.slope, 1 / 1.2, s.rmse, s.rms);
    // The same-model error is below 1e-3 of the rms (SameModelEquationError).
    EXPECT_NEAR(s.slope, 1.0 / 1.2, 1e-3) << name;
    EXPECT_NEAR(s.rmse / s.rms, 1.0 - 1.0 / 1.2, 1e-3) << name;
    // Output error with the measured speeds: the roll rate's change over each window, too.
    rb::diag::ReplayReport rep;
    const Prediction o = rb::diag::outputError(heavy, log, {}, &rep);
    std::vector<double> dm, dp;
    const std::vector<double>& pm = o.measured.at("p");
    const std::vector<double>& pp = o.predicted.at("p");
    std::size_t anchor = 0;
    for (std::size_t k = 0; k < pm.size(); ++k) {
      if (k == 0 || o.window[k] != o.window[k - 1]) anchor = k;
      dm.push_back(pm[k] - pm[anchor]);
      dp.push_back(pp[k] - pm[anchor]);
    }
    const Compare w = compare(dm, dp);
    std::printf("%s, Ixx x1.2: output-error roll-rate change slope %.5f, %s\n", name.c_str(), w.slope,
                rep.summary().c_str());
    EXPECT_NEAR(w.slope, 1.0 / 1.2, 2e-3) << name;
    // Pitch and yaw are untouched: Ixx enters their equations only through the (Izz - Ixx) r p
    // and (Ixx - Iyy) p q couplings, zero here with q = r = 0, so their gaps stay at the
    // same-model level (round-off), far below 1e-6 rad/s^2, itself under 1e-6 of the roll
    // acceleration's rms (2-4 rad/s^2).
    for (const char* c : {"qdot", "rdot"}) {
      const Compare u = compare(p, c);
      std::printf("%s, Ixx x1.2: %s rmse %.3g\n", name.c_str(), c, u.rmse);
      EXPECT_LE(u.rmse, 1e-6) << name << " " << c;
    }
  }
}

// Rate damping switched on in the model but not in the flight: every angular acceleration gets
// -D omega / I, so the equation-error residual regresses on the logged rate with slope -D/I.
TEST(DiagReplaySynthetic, RateDampingOnGivesMinusDOverI) {
  for (const std::string& name : kVehicles) {
    const rb::Vehicle v = rb::loadVehicle(name);
    const rb::LogData log = threeAxis(v);
    rb::Vehicle damped = v;
    ASSERT_EQ(rb::setEffect(&damped, rb::Effect::RateDamping, true), "");
    const Prediction p = rb::diag::equationError(model(damped), log);
    const char* rates[3] = {"p", "q", "r"};
    const char* acc[3] = {"pdot", "qdot", "rdot"};
    for (int a = 0; a < 3; ++a) {
      std::vector<double> res(p.t_s.size());
      for (std::size_t k = 0; k < res.size(); ++k) res[k] = p.predicted.at(acc[a])[k] - p.measured.at(acc[a])[k];
      const Compare s = compare(log.col(rates[a]), res);
      const double expect = -v.effects.rate_damping_N_m_s[a] / v.J_B_kg_m2(a, a);
      std::printf("%s, rate damping on: %s residual / %s slope %.5f 1/s (expected -D/I = %.5f), corr %.4f\n",
                  name.c_str(), acc[a], rates[a], s.slope, expect, s.corr);
      // The residual is -D/I times the rate seen through the comparison filter, whose gain at
      // frequency f is 1 - (2 pi f W)^2 / 40 (W = 0.05 s): below 1 % up to 2 Hz, and the attitude
      // loops (angle_kp 4.5 and 5 1/s, 0.7-0.8 Hz) keep the rates' power below that.
      EXPECT_NEAR(s.slope, expect, 0.01 * std::fabs(expect)) << name << " " << acc[a];
      EXPECT_LT(s.corr, -0.99) << name << " " << acc[a];
    }
  }
}

// A rate gyro with latency and a low-pass (the sensor effect) in the flight: the replay with the
// same sensor model agrees; without it the residual is the lag of pdot. A pure roll doublet, so
// that no rate-dependent term (omega x J omega, gyroscopic) sees the lagged rates the replay
// takes as the state: that approximation of the equation error is not what is tested here.
TEST(DiagReplaySynthetic, SensorLagModelledOrNot) {
  rb::Vehicle v = rb::loadVehicle("enroute_qc730");  // latency 5 ms, cutoff 40 Hz
  ASSERT_EQ(rb::setEffect(&v, rb::Effect::Sensor, true), "");
  const rb::LogData log = fly(v, rb::loadManeuver("roll_doublet_cl"));
  rb::Vehicle no_sensor = v;
  ASSERT_EQ(rb::setEffect(&no_sensor, rb::Effect::Sensor, false), "");
  const Compare with = compare(rb::diag::equationError(model(v), log), "pdot");
  const Prediction without = rb::diag::equationError(model(no_sensor), log);
  // Without the sensor model the residual is about pdot(t) - pdot(t - L - tau): RMS about
  // (L + tau) rms(d pdot / dt) for content well below the 40 Hz corner.
  const std::vector<double>& m = without.measured.at("pdot");
  double s2 = 0.0;
  std::size_t n = 0;
  for (std::size_t k = 1; k < m.size(); ++k)
    if (std::isfinite(m[k]) && std::isfinite(m[k - 1])) {
      const double d = (m[k] - m[k - 1]) / (without.t_s[k] - without.t_s[k - 1]);
      s2 += d * d, ++n;
    }
  const double lag_s = v.effects.sensor_latency_s + 1.0 / (2.0 * rb::kPi * v.effects.sensor_cutoff_Hz);
  const double expect_without = lag_s * std::sqrt(s2 / double(n));
  const double rmse_without = compare(without, "pdot").rmse;
  std::printf("sensor 5 ms + 40 Hz in the flight, pdot: rmse %.4g with the sensor model, %.4g without "
              "((L + tau) rms(d pdot/dt) = %.4g), rms %.4g\n", with.rmse, rmse_without, expect_without, with.rms);
  EXPECT_NEAR(rmse_without, expect_without, 0.3 * expect_without);
  // The flight's sensor runs at 0.1 ms steps (backward-Euler low-pass, whole-step delay), the
  // replay's exactly on the log rows: a lag difference near dt / 2 = 0.05 ms of the 9 ms, so
  // well under 5 % of the unmodelled residual.
  EXPECT_LE(with.rmse, 0.05 * rmse_without);
}

// The time offset shifts the rotor speeds: a log whose speeds were stamped 10 ms early (the
// outputs lag them, TimeOffset::lag_s > 0) replays as the original with time_offset_s = +0.01.
TEST(DiagReplaySynthetic, TimeOffsetShiftsTheSpeeds) {
  const rb::Vehicle v = rb::loadVehicle("crazyflie21_brushed");  // 500 Hz: 10 ms = 5 rows
  const rb::LogData log = threeAxis(v);
  rb::LogData early = log;
  for (int i = 1; i <= 4; ++i)
    for (const std::string& c : {"w" + std::to_string(i), "wcmd" + std::to_string(i)}) {
      std::vector<double>& col = early.data.at(c);
      for (std::size_t k = 0; k < col.size(); ++k) col[k] = k + 5 < col.size() ? log.col(c)[k + 5] : NAN;
    }
  const Compare ref = compare(rb::diag::equationError(model(v), log), "pdot");
  for (const double off : {0.01, 0.0, -0.01}) {
    rb::diag::EquationErrorOptions eo;
    eo.time_offset_s = off;
    const Compare e = compare(rb::diag::equationError(model(v), early, eo), "pdot");
    rb::diag::OutputErrorOptions oo;
    oo.time_offset_s = off;
    const Compare o = compare(rb::diag::outputError(v, early, oo), "p");
    std::printf("speeds 10 ms early, time_offset_s %+.2f: equation-error pdot rmse %.4g (unshifted log %.4g), "
                "output-error p rmse %.4g\n", off, e.rmse, ref.rmse, o.rmse);
    // A prepared replay moved to the offset predicts the same as one prepared with it.
    rb::diag::EquationErrorReplay moved(early, v.n_rotors);
    moved.setTimeOffset(off);
    Prediction pm;
    moved.evaluate(model(v), &pm);
    const Prediction fresh = rb::diag::equationError(model(v), early, eo);
    for (std::size_t k = 0; k < pm.t_s.size(); ++k) {
      const double a = pm.predicted.at("pdot")[k], b = fresh.predicted.at("pdot")[k];
      ASSERT_TRUE(a == b || (std::isnan(a) && std::isnan(b))) << "row " << k;
    }
    if (off > 0.0) {
      EXPECT_LE(e.rmse, 1.01 * ref.rmse);  // the same rows but the last 5, exactly re-aligned
      EXPECT_LE(o.rmse, 1e-3 * o.rms);
    } else {
      EXPECT_GT(e.rmse, 100.0 * ref.rmse);
      EXPECT_GT(o.rmse, 10.0 * 1e-3 * o.rms);
    }
  }
}

// A latency fit differences the residuals in the offset around zero, so they must be continuous
// there: a dropout in the logged speeds (telemetry gaps, the log's ends) must not move which rows
// are predicted when the offset moves by a hair, or the fit reads a jump of whole smoothing
// windows as a slope and never leaves zero.
TEST(DiagReplaySynthetic, TimeOffsetIsSmoothAcrossSpeedDropouts) {
  const rb::Vehicle v = rb::loadVehicle("crazyflie21_brushed");
  rb::LogData log = threeAxis(v);
  for (int i = 1; i <= 4; ++i)
    for (std::size_t k = 300; k < 310; ++k) log.data.at("w" + std::to_string(i))[k] = NAN;
  rb::diag::EquationErrorReplay replay(log, v.n_rotors);
  Prediction at0, at_eps, at_1ms;
  replay.evaluate(model(v), &at0);
  replay.setTimeOffset(1e-9);
  replay.evaluate(model(v), &at_eps);
  replay.setTimeOffset(1e-3);
  replay.evaluate(model(v), &at_1ms);
  const std::vector<double>& p0 = at0.predicted.at("pdot");
  const std::vector<double>& pe = at_eps.predicted.at("pdot");
  const std::vector<double>& pm = at_1ms.predicted.at("pdot");
  double max_eps = 0.0, max_1ms = 0.0;
  for (std::size_t k = 0; k < p0.size(); ++k) {
    ASSERT_EQ(std::isfinite(p0[k]), std::isfinite(pe[k])) << "row " << k;
    ASSERT_EQ(std::isfinite(p0[k]), std::isfinite(pm[k])) << "row " << k;
    if (!std::isfinite(p0[k])) continue;
    max_eps = std::max(max_eps, std::fabs(pe[k] - p0[k]));
    max_1ms = std::max(max_1ms, std::fabs(pm[k] - p0[k]));
  }
  std::printf("largest pdot change: %.3g rad/s^2 for 1 ns, %.3g rad/s^2 for 1 ms\n", max_eps, max_1ms);
  // Linear in the offset to first order: 1 ns moves it a millionth of what 1 ms does (10x slack).
  EXPECT_GT(max_1ms, 0.0);
  EXPECT_LT(max_eps, 1e-5 * max_1ms);
}

namespace {

// A centred moving average of half-width half_s, subtracted: what remains is the content above
// about 1 / (2 half_s) Hz (the slow trend removed, as estimateTimeOffsets does).
std::vector<double> detrend(const std::vector<double>& t, const std::vector<double>& y, double half_s) {
  std::vector<double> out(y.size(), NAN);
  std::size_t lo = 0, hi = 0;
  double sum = 0.0;
  int n = 0;
  for (std::size_t k = 0; k < y.size(); ++k) {
    while (hi < y.size() && t[hi] <= t[k] + half_s) {
      if (std::isfinite(y[hi])) sum += y[hi], ++n;
      ++hi;
    }
    while (t[lo] < t[k] - half_s) {
      if (std::isfinite(y[lo])) sum -= y[lo], --n;
      ++lo;
    }
    if (n > 0 && t[k] - half_s >= t.front() && t[k] + half_s <= t.back()) out[k] = y[k] - sum / n;
  }
  return out;
}

double mean(const std::vector<double>& y) {
  double s = 0;
  std::size_t n = 0;
  for (double v : y)
    if (std::isfinite(v)) s += v, ++n;
  return s / double(n);
}

// Output error against equation error: with the speeds imposed and no velocity-dependent effect,
// the rate error of a window is the integral of the angular-acceleration residual e from its
// anchor, so (Cauchy-Schwarz) its RMS over a window of length W is at most W / sqrt(2) rms(e).
void expectConsistent(const Prediction& eq, const Prediction& oe, double window_s, const std::string& what) {
  const char* rates[3] = {"p", "q", "r"};
  const char* acc[3] = {"pdot", "qdot", "rdot"};
  for (int a = 0; a < 3; ++a) {
    const Compare e = compare(eq, acc[a]), o = compare(oe, rates[a]);
    std::printf("  %s %s: output-error rmse %.4g rad/s <= W/sqrt2 x equation-error rmse %.4g = %.4g\n", what.c_str(),
                rates[a], o.rmse, e.rmse, window_s / std::sqrt(2.0) * e.rmse);
    EXPECT_TRUE(std::isfinite(o.rmse)) << what << " " << rates[a];
    EXPECT_LE(o.rmse, window_s / std::sqrt(2.0) * e.rmse) << what << " " << rates[a];
  }
}

}  // namespace

// The thesis roll doublet (100 Hz, voltages, speeds, gyro; no attitude) through the nominal
// enroute_qc730.
TEST(DiagReplayReal, ThesisRollDoublet) {
  RB_REQUIRE_DATA("thesis_doublets/roll.csv");
  const std::string file = kData + "/thesis_doublets/roll.csv";
  const rb::ImportedLog th = rb::importLog(file, "thesis_doublets");
  const rb::Vehicle v = rb::loadVehicle("enroute_qc730");
  rb::diag::ReplayReport rep;
  const Prediction eq = rb::diag::equationError(model(v), th.log, {}, &rep);
  std::printf("thesis roll.csv: %s\n", rep.summary().c_str());
  print("equation error", eq, {"pdot", "qdot", "rdot"});
  std::printf("  mean pdot residual %.4g rad/s^2\n", mean(eq.predicted.at("pdot")) - mean(eq.measured.at("pdot")));
  // The roll doublet is the excitation and roll torque is thrust difference times arm: a model
  // with the right geometry, numbering and signs follows it closely whatever its gains.
  const Compare p = compare(eq, "pdot");
  EXPECT_GT(p.corr, 0.95);
  EXPECT_LT(p.rmse, p.rms);
  for (const Drive d : {Drive::MeasuredSpeeds, Drive::Inputs}) {
    rb::diag::OutputErrorOptions o;
    o.drive = d;
    const Prediction oe = rb::diag::outputError(v, th.log, o, &rep);
    std::printf("%s\n", rep.summary().c_str());
    print(rb::diag::toString(d), oe, {"p", "q", "r"});
    EXPECT_EQ(rep.windows_run, 10);
    EXPECT_EQ(rep.windows_diverged, 0);
    EXPECT_EQ(rep.samples_predicted, th.log.rows);
    EXPECT_EQ(oe.predicted.count("phi"), 0u) << "no attitude logged, none predicted";
    if (d == Drive::MeasuredSpeeds) expectConsistent(eq, oe, o.window_s, "thesis");
    if (d == Drive::Inputs) {
      print("inputs", oe, {"w1", "w2", "w3", "w4"});
      // The PMSM model from the logged voltages follows the logged speeds: within 5 % of the
      // hover speed (252 rad/s, README table) over a 0.5 s window.
      for (const char* c : {"w1", "w2", "w3", "w4"}) EXPECT_LT(compare(oe, c).rmse, 0.05 * 252.0) << c;
    }
  }
}

// The Crazyflie flight brushed_jana00 (507 Hz rows with jitter, attitude, velocity, specific
// force) through the nominal crazyflie21_brushed.
TEST(DiagReplayReal, CrazyflieFlight) {
  RB_REQUIRE_DATA("crazyflie/brushed_jana00.csv");
  const std::string file = kData + "/crazyflie/brushed_jana00.csv";
  const rb::ImportedLog cf = rb::importLog(file, "crazyflie");
  const rb::Vehicle v = rb::loadVehicle("crazyflie21_brushed");
  rb::diag::ReplayReport rep;
  const Prediction eq = rb::diag::equationError(model(v), cf.log, {}, &rep);
  std::printf("crazyflie brushed_jana00: %s\n", rep.summary().c_str());
  print("equation error", eq, {"pdot", "qdot", "rdot", "ax", "ay", "az"});
  // The nominal model turns the rotors' hover speed differences (rpm 18913, 19989, 20663, 19180:
  // more thrust on the left and behind) into a steady torque the real airframe does not feel
  // (its centre of gravity sits towards those rotors, or their propellers thrust less).
  const double bias_p = mean(eq.predicted.at("pdot")) - mean(eq.measured.at("pdot"));
  const double bias_q = mean(eq.predicted.at("qdot")) - mean(eq.measured.at("qdot"));
  std::printf("  mean residual pdot %.4g, qdot %.4g rad/s^2\n", bias_p, bias_q);
  EXPECT_GT(bias_p, 0.0) << "left rotors faster: right-down (positive) roll acceleration predicted";
  EXPECT_LT(bias_q, 0.0) << "rear rotors faster: nose-down (negative) pitch acceleration predicted";
  // With that trend removed (0.6 s), the predicted and measured angular accelerations agree.
  for (const char* c : {"pdot", "qdot"}) {
    const Compare d = compare(detrend(eq.t_s, eq.measured.at(c), 0.3), detrend(eq.t_s, eq.predicted.at(c), 0.3));
    std::printf("  %s detrended (0.6 s): corr %.4f, slope %.4f, rmse %.4g of rms %.4g\n", c, d.corr, d.slope, d.rmse,
                d.rms);
    EXPECT_GT(d.corr, 0.5) << c;
  }
  rb::diag::OutputErrorOptions o;
  const Prediction oe = rb::diag::outputError(v, cf.log, o, &rep);
  std::printf("%s\n", rep.summary().c_str());
  print("measured speeds", oe, {"p", "q", "r", "phi", "theta", "psi", "vz", "ax", "ay", "az"});
  EXPECT_EQ(rep.samples_predicted, cf.log.rows);
  EXPECT_EQ(rep.windows_diverged, 0);
  expectConsistent(eq, oe, o.window_s, "crazyflie");
  // The preset's motor input is a speed command, the log holds PWM duty (thr): drive Inputs
  // needs the vehicle's own input columns.
  o.drive = Drive::Inputs;
  const std::string err = rbtest::inputErrorOf([&] { rb::diag::outputError(v, cf.log, o); });
  EXPECT_NE(err.find("wcmd1"), std::string::npos) << err;
  EXPECT_NE(err.find("brushed_jana00.csv"), std::string::npos) << err;
  // With a throttle map w = CR thr + b fitted to this log (pooled least squares), it runs.
  double sx = 0, sy = 0, sxx = 0, sxy = 0, n = 0;
  for (int i = 1; i <= 4; ++i)
    for (std::size_t k = 0; k < cf.log.rows; ++k) {
      const double x = cf.log.col("thr" + std::to_string(i))[k], y = cf.log.col("w" + std::to_string(i))[k];
      sx += x, sy += y, sxx += x * x, sxy += x * y, ++n;
    }
  rb::Vehicle thr = v;
  thr.motor.input = rb::InputKind::Throttle;
  thr.motor.throttle_gain_rad_s = (n * sxy - sx * sy) / (n * sxx - sx * sx);
  thr.motor.throttle_offset_rad_s = (sy - thr.motor.throttle_gain_rad_s * sx) / n;
  std::printf("  throttle map fitted to the log: CR %.1f rad/s, b %.1f rad/s\n", thr.motor.throttle_gain_rad_s,
              thr.motor.throttle_offset_rad_s);
  const Prediction oi = rb::diag::outputError(thr, cf.log, o, &rep);
  std::printf("%s\n", rep.summary().c_str());
  print("inputs (fitted throttle map)", oi, {"w1", "w2", "w3", "w4", "p", "q"});
  // One pooled map cannot hold each motor's own hover speed (they differ by 9 %): within 5 % of
  // the mean speed over a 0.5 s window, as the thesis PMSM.
  for (const char* c : {"w1", "w2", "w3", "w4"}) EXPECT_LT(compare(oi, c).rmse, 0.05 * mean(oi.measured.at(c))) << c;
}

TEST(DiagReplay, BadInputIsAnInputError) {
  const rb::Vehicle v = rb::loadVehicle("crazyflie21_brushed");
  const rb::LogData log = fly(v, rb::loadManeuver("roll_doublet_cl"), 1.0);
  const rb::Model m = model(v);
  const auto eqError = [&](const rb::LogData& d, rb::diag::EquationErrorOptions o = {}) {
    return rbtest::inputErrorOf([&] { rb::diag::equationError(m, d, o); });
  };
  const auto oeError = [&](const rb::LogData& d, rb::diag::OutputErrorOptions o = {}) {
    return rbtest::inputErrorOf([&] { rb::diag::outputError(v, d, o); });
  };
  const auto without = [&](const std::string& c) {
    rb::LogData d = log;
    d.data.erase(c);
    return d;
  };
  for (const std::string& c : {std::string("w3"), std::string("q")}) {
    EXPECT_NE(eqError(without(c)).find(": " + c + ": "), std::string::npos) << eqError(without(c));
    EXPECT_NE(oeError(without(c)).find(": " + c + ": "), std::string::npos) << oeError(without(c));
  }
  rb::LogData stuck = log;
  stuck.data.at("t")[10] = stuck.data.at("t")[9];
  EXPECT_NE(eqError(stuck).find("strictly increasing at row 11"), std::string::npos) << eqError(stuck);
  EXPECT_NE(oeError(stuck).find("strictly increasing at row 11"), std::string::npos) << oeError(stuck);
  rb::LogData short_log = log;
  for (auto& [name, col] : short_log.data) col.resize(2);
  short_log.rows = 2;
  EXPECT_NE(eqError(short_log).find("at least 3 rows"), std::string::npos) << eqError(short_log);
  rb::diag::EquationErrorOptions narrow;
  narrow.smoothing_s = 0.003;  // +-1.5 ms on 2 ms rows: one sample
  EXPECT_NE(eqError(log, narrow).find("smoothing_s: smoothing_s = 0.003 s holds 1 samples"), std::string::npos)
      << eqError(log, narrow);
  narrow.smoothing_s = -1;
  EXPECT_NE(eqError(log, narrow).find("must be > 0"), std::string::npos);
  rb::diag::EquationErrorOptions shifted;
  shifted.time_offset_s = NAN;
  EXPECT_NE(eqError(log, shifted).find("time_offset_s: time_offset_s must be finite"), std::string::npos);
  rb::diag::OutputErrorOptions bad;
  bad.window_s = 0.0;
  EXPECT_NE(oeError(log, bad).find("window_s: window_s = 0 must be > 0"), std::string::npos) << oeError(log, bad);
  bad = {};
  bad.dt_s = 0.1;
  EXPECT_NE(oeError(log, bad).find("dt_s: dt_s = 0.1 must be > 0 and <= 0.05"), std::string::npos) << oeError(log, bad);
  bad = {};
  bad.drive = Drive::Inputs;
  EXPECT_NE(oeError(without("wcmd2"), bad).find(": wcmd2: drive 'inputs' needs the logged inputs wcmd1..wcmd4"),
            std::string::npos)
      << oeError(without("wcmd2"), bad);
  // Every message names the log.
  EXPECT_EQ(eqError(without("w3")).rfind(log.file + ":", 0), 0u) << eqError(without("w3"));
}

// A NaN cell costs the rows whose windows hold it, not the log; an output-error window anchored on
// it is skipped and counted.
TEST(DiagReplay, NanCellIsLocal) {
  const rb::Vehicle v = rb::loadVehicle("crazyflie21_brushed");
  rb::LogData log = fly(v, rb::loadManeuver("roll_doublet_cl"), 2.0);  // 500 Hz, t 0 .. 1.998 s
  log.data.at("p")[400] = NAN;
  rb::diag::ReplayReport rep;
  const Prediction eq = rb::diag::equationError(model(v), log, {}, &rep);
  // Lost: the 13 rows at each end within 0.025 s (half a 0.05 s window) of it, and the 25 whose
  // window holds row 400.
  ASSERT_EQ(log.rows, 1000u);
  EXPECT_EQ(rep.samples_predicted, log.rows - 2 * 13 - 25) << rep.summary();
  EXPECT_FALSE(std::isfinite(eq.predicted.at("pdot")[400]));
  EXPECT_TRUE(std::isfinite(eq.predicted.at("pdot")[440]));
  log.data.at("p")[400] = 0.0;
  log.data.at("q")[500] = NAN;  // the anchor of the third 0.5 s window
  const Prediction oe = rb::diag::outputError(v, log, {}, &rep);
  EXPECT_EQ(rep.windows_skipped, 1) << rep.summary();
  EXPECT_EQ(rep.windows_run, 3) << rep.summary();  // 0-0.5, 0.5-1, (1-1.5 skipped), 1.5-2 s
  EXPECT_EQ(oe.window[500], -1);
  EXPECT_FALSE(std::isfinite(oe.predicted.at("p")[600]));
  EXPECT_TRUE(std::isfinite(oe.predicted.at("p")[800]));
}

// A window that diverges is cut at that row and counted: a model with 1/100 of the inertia on a
// log with a steady torque imbalance spins up past the 200 rad/s limit.
TEST(DiagReplay, DivergingWindowIsCut) {
  RB_REQUIRE_DATA("crazyflie/brushed_jana00.csv");
  const std::string file = kData + "/crazyflie/brushed_jana00.csv";
  const rb::ImportedLog cf = rb::importLog(file, "crazyflie");
  rb::Vehicle v = rb::loadVehicle("crazyflie21_brushed");
  v.J_B_kg_m2 *= 0.01;
  rb::diag::ReplayReport rep;
  const Prediction oe = rb::diag::outputError(v, cf.log, {}, &rep);
  std::printf("inertia / 100: %s, first cut at %.3f s\n", rep.summary().c_str(),
              rep.diverged_at_s.empty() ? NAN : rep.diverged_at_s[0]);
  ASSERT_GT(rep.windows_diverged, 0);
  EXPECT_EQ(rep.diverged_at_s.size(), static_cast<std::size_t>(rep.windows_diverged));
  EXPECT_LT(rep.samples_predicted, cf.log.rows);
  // Rows of a cut window after the cut are NaN but keep their window index; before it, finite.
  std::size_t k = 0;
  while (oe.t_s[k] < rep.diverged_at_s[0]) ++k;
  EXPECT_FALSE(std::isfinite(oe.predicted.at("p")[k]));
  EXPECT_TRUE(std::isfinite(oe.predicted.at("p")[k - 1]));
  EXPECT_EQ(oe.window[k], oe.window[k - 1]);
}

// a 60 s, 500 Hz log, about 20 candidates. Information only (no timed assertion).
TEST(DiagReplay, TimingSixtySecondsAt500Hz) {
  const rb::Vehicle v = withDrag("crazyflie21_brushed");
  const auto t0 = std::chrono::steady_clock::now();
  const rb::LogData log = fly(v, rb::loadManeuver("roll_chirp"), 60.0);
  const auto t1 = std::chrono::steady_clock::now();
  rb::diag::EquationErrorReplay replay(log, v.n_rotors);
  const auto t2 = std::chrono::steady_clock::now();
  Prediction p;
  const rb::Model m = model(v);
  for (int i = 0; i < 20; ++i) replay.evaluate(m, &p);
  const auto t3 = std::chrono::steady_clock::now();
  rb::diag::OutputErrorOptions o;
  const Prediction oe = rb::diag::outputError(v, log, o);
  const auto t4 = std::chrono::steady_clock::now();
  o.drive = Drive::Inputs;
  o.dt_s = 1e-4;
  const Prediction oi = rb::diag::outputError(v, log, o);
  const auto t5 = std::chrono::steady_clock::now();
  const auto ms = [](auto a, auto b) { return std::chrono::duration<double, std::milli>(b - a).count(); };
  std::printf("%zu rows (%.0f s at 500 Hz): flight %.0f ms; equation error: prepare %.1f ms, evaluate %.2f ms each "
              "(x20 %.0f ms); output error measured speeds dt 1 ms %.0f ms; inputs dt 0.1 ms %.0f ms\n",
              log.rows, log.col("t").back(), ms(t0, t1), ms(t1, t2), ms(t2, t3) / 20, ms(t2, t3), ms(t3, t4), ms(t4, t5));
  EXPECT_EQ(replay.rows(), log.rows);
  EXPECT_LE(compare(p, "pdot").rmse, 1e-3 * compare(p, "pdot").rms);
  EXPECT_LE(compare(oe, "p").rmse, 1e-3 * compare(oe, "p").rms);
  EXPECT_LE(compare(oi, "p").rmse, 1e-6 * compare(oi, "p").rms);
}

namespace {

// Bit-for-bit equality of two predictions: the same channels, rows, windows and values (NaN
// where the other has NaN).
void expectSameBits(const Prediction& a, const Prediction& b, const std::string& what) {
  ASSERT_EQ(a.window, b.window) << what;
  ASSERT_EQ(a.predicted.size(), b.predicted.size()) << what;
  for (const auto& [c, pa] : a.predicted) {
    const std::vector<double>& pb = b.predicted.at(c);
    ASSERT_EQ(pa.size(), pb.size()) << what << " " << c.name();
    std::size_t differ = 0, finite = 0;
    for (std::size_t k = 0; k < pa.size(); ++k) {
      finite += std::isfinite(pa[k]) ? 1 : 0;
      if (std::isnan(pa[k]) ? !std::isnan(pb[k]) : pa[k] != pb[k]) ++differ;
    }
    EXPECT_EQ(differ, 0u) << what << " " << c.name() << ": rows that differ";
    EXPECT_GT(finite, pa.size() / 2) << what << " " << c.name();
  }
}

}  // namespace

// The windows as vehicles of one batch, stepped by the vectorised kernel, give the bits of the
// same windows through the scalar engine: both drives, a time offset (the speed line then
// changes within a row), and log times with jitter (every window its own substep sizes).
TEST(DiagReplay, BatchedWindowsEqualTheScalarWindowsBitForBit) {
  for (const std::string& name : kVehicles) {
    const rb::Vehicle v = rb::loadVehicle(name);
    rb::LogData log = threeAxis(v);
    std::vector<double>& t = log.data.at("t");
    const double h = medianDt(log);
    for (std::size_t k = 1; k + 1 < t.size(); ++k) t[k] += 0.3 * h * std::sin(1.7 * double(k));  // +-30 %, still increasing
    for (const Drive d : {Drive::MeasuredSpeeds, Drive::Inputs})
      for (const double offset : {0.0, 0.0031}) {
        rb::diag::OutputErrorOptions o;
        o.drive = d;
        o.time_offset_s = offset;
        o.dt_s = 0.7 * h;  // two substeps in some row intervals, one in others
        rb::diag::ReplayReport rv, rs;
        const Prediction pv = rb::diag::outputError(v, log, o, &rv);
        o.vectorise = false;
        const Prediction ps = rb::diag::outputError(v, log, o, &rs);
        const std::string what = name + " " + rb::diag::toString(d) + " offset " + std::to_string(offset);
        // The preset is on the kernel's lean path with both drives (speed-driven or its own motor).
        EXPECT_EQ(rv.windows_vectorised, rv.windows_run) << what;
        EXPECT_GE(rv.windows_run, 8) << what;
        EXPECT_EQ(rs.windows_vectorised, 0) << what;
        EXPECT_EQ(rv.windows_run, rs.windows_run) << what;
        EXPECT_EQ(rv.samples_predicted, rs.samples_predicted) << what;
        expectSameBits(pv, ps, what);
      }
  }
}

// A window that diverges in the batch is cut at the same row as in the scalar engine, and the
// other windows are not affected.
TEST(DiagReplay, ABatchedWindowThatDivergesIsCutWhereTheScalarOneIs) {
  rb::Vehicle v = rb::loadVehicle("crazyflie21_brushed");
  const rb::LogData log = threeAxis(v);
  v.J_B_kg_m2 *= 0.004;  // the doublets' torques now spin it past 200 rad/s in some windows
  rb::diag::OutputErrorOptions o;
  rb::diag::ReplayReport rv, rs;
  const Prediction pv = rb::diag::outputError(v, log, o, &rv);
  o.vectorise = false;
  const Prediction ps = rb::diag::outputError(v, log, o, &rs);
  std::printf("inertia x 0.004: %s\n", rv.summary().c_str());
  ASSERT_GT(rv.windows_diverged, 0);
  EXPECT_LT(rv.windows_diverged, rv.windows_run);
  EXPECT_EQ(rv.diverged_at_s, rs.diverged_at_s);
  EXPECT_TRUE(std::is_sorted(rv.diverged_at_s.begin(), rv.diverged_at_s.end()));
  expectSameBits(pv, ps, "inertia x 0.004");
}
