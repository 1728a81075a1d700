// The diagnosis's validation on the independent truth generator (verify/independent_bench.hpp):
// the frozen case list, the datasheet preset against the truth's own flight, the log
// conversion, the strict scoring, and a CI subset of cases asserted one by one.
#include "rotorbench/verify/independent_bench.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "rotorbench/diagnose/replay.hpp"
#include "rotorbench/physics/model.hpp"

namespace rb::verify {
namespace {

using truth::Hidden;
using truth::VehicleClass;

TEST(IndependentBench, CaseListIsFrozenWithDisjointTuningAndHoldoutSeeds) {
  const std::vector<IndependentCase>& cases = independentCases();
  EXPECT_GE(cases.size(), 60u);
  std::set<std::string> ids;
  std::set<unsigned long> tuning, holdout;
  int none_holdout = 0, outside_holdout = 0, heavy = 0, micro = 0;
  for (const IndependentCase& c : cases) {
    EXPECT_TRUE(ids.insert(c.id).second) << "duplicate id " << c.id;
    (c.set == CaseSet::Tuning ? tuning : holdout).insert(c.seed);
    if (c.set == CaseSet::Holdout) {
      none_holdout += c.expected.empty();
      outside_holdout += c.expected == "unexplained";
    }
    (c.vehicle == VehicleClass::Micro ? micro : heavy)++;
  }
  for (const unsigned long s : tuning) EXPECT_EQ(holdout.count(s), 0u) << "seed " << s << " in both sets";
  EXPECT_GE(none_holdout, 6);
  EXPECT_GE(outside_holdout, 3);
  EXPECT_GT(micro, 20);
  EXPECT_GT(heavy, 20);
  // The seeds are the list's, not a run's: the first case is always the same flight.
  EXPECT_EQ(cases.front().seed, 1000u);
  EXPECT_EQ(cases.front().id, "micro/none/t1");
}

// The datasheet preset is what a user would build: the engine's hover speed for it is the rotor
// speed the independent truth vehicle actually hovers at, within a few percent (the two share
// no code: this is the engine checked against an independent model).
TEST(IndependentBench, DatasheetPresetHoversAtTheTruthsRotorSpeed) {
  for (const VehicleClass vc : {VehicleClass::Micro, VehicleClass::Heavy}) {
    const Vehicle v = datasheetVehicle(vc);
    const double w_hover = std::sqrt(v.mass_kg * kGravity_m_s2 / (v.n_rotors * v.prop.kT_N_s2));
    truth::CaseSpec spec;
    spec.vehicle = vc;
    spec.duration_s = 6.0;
    spec.seed = 7;
    const LogData d = toLogData(truth::fly(spec, 0), "hover");
    double s = 0.0;
    int n = 0;
    for (int i = 1; i <= v.n_rotors; ++i)
      for (const double w : d.col("w" + std::to_string(i)))
        if (std::isfinite(w)) s += w, ++n;
    ASSERT_GT(n, 100);
    EXPECT_NEAR(s / n / w_hover, 1.0, 0.05) << v.name;
  }
}

// With nothing hidden, the engine replaying the truth's flight from its datasheet sees a small
// equation-error gap in the rates: the nominal model and the truth agree to within the small
// effects the truth always has.
TEST(IndependentBench, NothingHiddenReplaysWithASmallRateGap) {
  for (const VehicleClass vc : {VehicleClass::Micro, VehicleClass::Heavy}) {
    const Vehicle v = datasheetVehicle(vc);
    truth::CaseSpec spec;
    spec.vehicle = vc;
    spec.duration_s = 10.0;
    spec.seed = 11;
    const LogData d = toLogData(truth::fly(spec, 0), "none");
    Model m;
    ASSERT_EQ(m.init(v), "");
    diag::EquationErrorReplay replay(d, v.n_rotors, {});
    diag::Prediction p;
    replay.evaluate(m, &p);
    for (int a = 0; a < 2; ++a) {
      const std::vector<double>& y = p.measured.at(diag::Channel::rateDot(a));
      const std::vector<double>& yhat = p.predicted.at(diag::Channel::rateDot(a));
      double e2 = 0.0, y2 = 0.0, mean = 0.0;
      int n = 0;
      for (std::size_t k = 0; k < y.size(); ++k)
        if (std::isfinite(y[k]) && std::isfinite(yhat[k])) mean += y[k], ++n;
      ASSERT_GT(n, 1000);
      mean /= n;
      for (std::size_t k = 0; k < y.size(); ++k)
        if (std::isfinite(y[k]) && std::isfinite(yhat[k]))
          e2 += (y[k] - yhat[k]) * (y[k] - yhat[k]), y2 += (y[k] - mean) * (y[k] - mean);
      EXPECT_LT(std::sqrt(e2 / y2), 0.5) << v.name << " axis " << a;  // NRMSE
    }
  }
}

TEST(IndependentBench, StreamsAreInterpolatedOntoTheGyroClockAndDropoutsStayEmpty) {
  truth::Log log;
  log.columns = {"t", "p", "ax"};
  for (int k = 0; k < 200; ++k) {
    log.data["t"].push_back(0.002 * k);
    log.data["p"].push_back(0.1 * k);
    // accelerometer at half the rate, with a 60 ms dropout from row 100
    log.data["ax"].push_back(k % 2 == 0 && (k < 100 || k >= 130) ? 1.0 * k : NAN);
  }
  const LogData d = toLogData(log, "x");
  EXPECT_EQ(d.rows, 200u);
  EXPECT_DOUBLE_EQ(d.col("ax")[11], 11.0);  // between samples 10 and 12
  EXPECT_TRUE(std::isnan(d.col("ax")[110]));  // inside the dropout
  EXPECT_DOUBLE_EQ(d.col("p")[7], 0.7);
}

TEST(IndependentBench, StrictScoring) {
  IndependentCase c;
  c.expected = "inertia_x";
  diag::DiagnosisResult r;
  r.top_effect = "inertia_x";
  EXPECT_TRUE(strictlyRight(c, r));
  r.motor_effect = "motor_lag";  // a motor effect claimed for an airframe truth
  EXPECT_FALSE(strictlyRight(c, r));
  c.expected = "motor_lag";
  c.motor = true;
  r.top_effect = "";
  EXPECT_TRUE(strictlyRight(c, r));
  c.expected = "";
  c.motor = false;
  r = {};
  r.findings = {{"translation", "mass"}};
  EXPECT_FALSE(strictlyRight(c, r));  // nothing hidden: any finding is a false positive
  c.expected = "unexplained";
  EXPECT_TRUE(strictlyRight(c, r));
}

// The CI subset: tuning-set cases of both classes, each asserted on its own (the whole bench is
// `rotorbench validate-diagnosis`; the hold-out set is never run by the tests).
TEST(IndependentBench, CiSubsetIsRightCaseByCase) {
  IndependentOptions o;
  o.only = {"micro/inertia_y/t1", "heavy/inertia_x/t1", "micro/none/t3"};
  const IndependentResult r = runIndependentBench(o);
  ASSERT_EQ(r.cases.size(), o.only.size());
  for (const IndependentCaseResult& c : r.cases) {
    EXPECT_EQ(c.error, "") << c.spec.id;
    EXPECT_TRUE(c.correct) << c.spec.id << ": expected '" << c.spec.expected << "', named '" << c.top_effect << "' + motor '"
                           << c.motor_effect << "'";
    EXPECT_EQ(c.spec.set, CaseSet::Tuning);
    if (!c.spec.expected.empty()) {
      EXPECT_GT(c.shrink_pct, 20.0) << c.spec.id;
    }
  }
}

}  // namespace
}  // namespace rb::verify
