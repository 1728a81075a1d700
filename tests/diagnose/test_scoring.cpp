// How the diagnosis weighs evidence (diagnose/scoring.hpp), on literal numbers.
#include "rotorbench/diagnose/scoring.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace rb::diag {
namespace {

GapMetrics gap(double rmse, double noise) {
  GapMetrics g;
  g.rmse = rmse;
  g.noise_floor = noise;
  return g;
}

ChannelGap channelGap(const Channel& c, double before, double after, double noise) {
  ChannelGap g;
  g.channel = c;
  g.before = gap(before, noise);
  g.after = gap(after, noise);
  return g;
}

// A hovering az of -9.81 +- 0.2 m/s^2 has a standard deviation of 0.2, not an RMS of 9.8: its
// gap is measured against how much it varies, so that the gravity it carries does not bury it.
TEST(Scoring, ChannelUnitIsTheSignalsOwnVariationNotGravity) {
  EXPECT_DOUBLE_EQ(channelUnit(0.2, 0.01), 0.2);
  EXPECT_DOUBLE_EQ(channelUnit(0.2, 0.1), 0.3);   // at least three noise floors
  EXPECT_DOUBLE_EQ(channelUnit(NAN, NAN), 1.0);   // nothing known: a unit weight, not a NaN
}

// A mass error: az gap 1.0 m/s^2 (az varies by 0.3) cut to 0.1 (98 % of its mean square) while
// a rate gap of 2 rad/s^2 (pdot varies by 20) stays. With each channel in its own variation, the
// candidate closes most of the whole gap; with az in units of g (RMS) it closed only a sliver.
TEST(Scoring, AThrustAxisGapCountsAgainstItsOwnVariation) {
  const std::vector<ChannelGap> gaps = {channelGap("az", 1.0, 0.1, 0.02), channelGap("pdot", 2.0, 2.0, 0.5)};
  const std::map<Channel, double> own = {{"az", channelUnit(0.3, 0.02)}, {"pdot", channelUnit(20.0, 0.5)}};
  EXPECT_GT(closedShare(gaps, own), 0.9);
  const std::map<Channel, double> by_rms = {{"az", 9.81}, {"pdot", 20.0}};
  EXPECT_LT(closedShare(gaps, by_rms), 0.6);  // what the RMS weighting gave: the az cut half hidden
}

TEST(Scoring, ClosedShareCountsOnlyTheGapAboveTheNoiseAndPenalisesHarm) {
  // One channel: before 2, after 1, noise 1: closes (4 - 1) / (4 - 1) = all that can be closed.
  EXPECT_NEAR(closedShare({channelGap("pdot", 2.0, 1.0, 1.0)}, {{"pdot", 1.0}}), 1.0, 1e-12);
  // A second channel at its noise floor that the candidate makes worse counts against it.
  const double s = closedShare({channelGap("pdot", 2.0, 1.0, 1.0), channelGap("qdot", 1.0, 1.5, 1.0)},
                               {{"pdot", 1.0}, {"qdot", 1.0}});
  EXPECT_NEAR(s, (3.0 - 1.25) / 3.0, 1e-12);
  EXPECT_TRUE(std::isnan(closedShare({channelGap("pdot", 1.0, 0.5, 1.0)}, {{"pdot", 1.0}})));
  // Below the noise floor there is nothing more to close: before 2, after 0.5, noise 1 closes
  // all of it, not (4 - 0.25) / 3 = 125 %.
  EXPECT_NEAR(closedShare({channelGap("pdot", 2.0, 0.5, 1.0)}, {{"pdot", 1.0}}), 1.0, 1e-12);
}

// The dominant channel is the one whose gap stands furthest above its own noise: az with a gap
// of ten noise floors beats a pdot gap of twice its (much larger, in its unit) noise floor.
TEST(Scoring, DominantChannelByGapOverNoise) {
  const std::vector<ChannelGap> nominal = {channelGap("pdot", 4.0, 4.0, 2.0), channelGap("az", 0.5, 0.5, 0.05),
                                           channelGap("qdot", 3.0, 3.0, 2.9)};
  ASSERT_TRUE(dominantChannel(nominal).has_value());
  EXPECT_EQ(*dominantChannel(nominal), Channel("az"));
  // Every gap at its floor: still the largest ratio.
  const std::vector<ChannelGap> quiet = {channelGap("pdot", 1.0, 1.0, 0.99), channelGap("az", 0.1, 0.1, 0.099)};
  EXPECT_EQ(*dominantChannel(quiet), Channel("az"));
  EXPECT_FALSE(dominantChannel({}).has_value());
}

TEST(Scoring, AxisGroupsAreRotationTranslationMotor) {
  EXPECT_EQ(axisGroupOf("qdot"), AxisGroup::Rotation);
  EXPECT_EQ(axisGroupOf("p"), AxisGroup::Rotation);
  EXPECT_EQ(axisGroupOf("az"), AxisGroup::Translation);
  EXPECT_EQ(axisGroupOf("vz"), AxisGroup::Translation);
  EXPECT_EQ(axisGroupOf("w3"), AxisGroup::Motor);
  const std::vector<ChannelGap> g = {channelGap("pdot", 1, 1, 0), channelGap("az", 1, 1, 0), channelGap("ax", 1, 1, 0)};
  EXPECT_EQ(gapsOfGroup(g, AxisGroup::Translation).size(), 2u);
}

// The gyroscopic candidate of a preset that has the effect off starts at the preset's rotor
// inertia (4e-8) but the effect is absent at zero: a fit of 4.1e-8 +- 0.5e-8 is eight sigmas from
// "no effect", though only 0.2 from the preset's number.
TEST(Scoring, SignificanceIsMeasuredFromTheEffectOffNotFromThePresetValue) {
  ParamSpec jr{"rotor_inertia", "kg m^2", 4e-8, 1.2e-8, 0.0, 4e-7};
  EXPECT_EQ(judgeEstimate(jr, 4.1e-8, 0.5e-8, false), EstimateKind::WithinUncertainty);  // a parameter error
  jr.reference = 0.0;                                                                     // the effect off
  EXPECT_EQ(judgeEstimate(jr, 4.1e-8, 0.5e-8, false), EstimateKind::Significant);
  ParamSpec pitch{"pitch", "m", 0.1, 0.01, 0.02, 0.5};
  pitch.reference = INFINITY;  // inflow vanishes only at infinite pitch
  EXPECT_EQ(judgeEstimate(pitch, 0.1, 0.05, false), EstimateKind::Significant);
}

// arm_length 0.5 +- 0.0025 at its bound is not "within its own uncertainty".
TEST(Scoring, AParameterAtItsBoundIsReportedAsSuch) {
  const ParamSpec arm{"arm_length_scale", "1", 1.0, 0.1, 0.5, 2.0, true};
  EXPECT_EQ(judgeEstimate(arm, 0.5, 0.0025, true), EstimateKind::AtBound);
  EXPECT_EQ(judgeEstimate(arm, 0.9, 0.01, false), EstimateKind::Significant);
  // A damping stopped at zero, its lower bound and the value without the effect: the data want
  // none of it, which is no change, not "more than the library allows".
  const ParamSpec damping{"damping_x", "N m s/rad", 0.0, 0.002, 0.0, 0.2};
  EXPECT_EQ(judgeEstimate(damping, 0.0, 0.001, true), EstimateKind::WithinUncertainty);
  EXPECT_EQ(judgeEstimate(damping, 0.2, 0.001, true), EstimateKind::AtBound);
  // A gyro filter of the preset's 2.25 ms fitted to zero, its physical limit: the data want a
  // negative time constant, which no filter has.
  const ParamSpec filter{"filter_tau", "s", 0.00225, 0.003, 0.0, 0.1};
  EXPECT_EQ(judgeEstimate(filter, 0.0, 0.0004, true), EstimateKind::BeyondPhysical);
}

// A combination that closes 87 % of pdot but makes az (a real gap) 32 % worse harms az; a
// channel at its noise floor that moves within noise is not a harm, but one lifted well above
// it (qdot at 100 Hz: 2.6 at a floor of 2.5, to 5.1) is.
TEST(Scoring, HarmedChannelsAreTheRealGapsMadeWorse) {
  const std::vector<ChannelGap> g = {channelGap("pdot", 2.0, 0.4, 0.2), channelGap("az", 0.5, 0.66, 0.05),
                                     channelGap("ay", 0.05, 0.053, 0.05), channelGap("qdot", 2.62, 5.07, 2.5)};
  const std::vector<Channel> h = harmedChannels(g);
  ASSERT_EQ(h.size(), 2u);
  EXPECT_EQ(h[0], Channel("az"));
  EXPECT_EQ(h[1], Channel("qdot"));
}

// A rate damping D = 0.01 N m s/rad about x at a steady 2 rad/s roll rate: the predicted roll
// acceleration changes by D p / J = 0.02 / 0.02 = 1 rad/s^2, a torque of 0.02 N m.
TEST(Scoring, EffectSizeIsTheTorqueAndForceChangeInPhysicalUnits) {
  Prediction nominal, fitted;
  nominal.t_s = fitted.t_s = {0.0, 0.1, 0.2};
  nominal.predicted[Channel("pdot")] = {0.0, 0.0, 0.0};
  fitted.predicted[Channel("pdot")] = {-1.0, -1.0, -1.0};
  nominal.predicted[Channel("az")] = {-9.81, -9.81, -9.81};
  fitted.predicted[Channel("az")] = {-9.31, -9.31, -9.31};  // 0.5 m/s^2 less thrust per kg
  const double J[3] = {0.02, 0.02, 0.04};
  const EffectSize e = effectSize({nominal}, {fitted}, J, 2.0, 2.0, 3.0);
  EXPECT_NEAR(e.torque_N_m[0], 0.02, 1e-12);
  EXPECT_NEAR(e.torque_N_m[1], 0.0, 1e-12);
  EXPECT_NEAR(e.force_N[2], 1.0, 1e-12);
  EXPECT_NEAR(e.force_pct_of_weight, 100.0 * 1.0 / (2.0 * 9.80665), 1e-9);
  const std::string t = e.text();
  EXPECT_NE(t.find("0.02 N m about x"), std::string::npos) << t;
  EXPECT_NE(t.find("of the weight"), std::string::npos) << t;
}

// A constant accelerometer bias of 0.05 m/s^2 in ax is no airframe effect: removed per log, a
// drag-like part that varies with the flight stays.
TEST(Scoring, AConstantHorizontalAccelBiasIsRemovedPerLog) {
  Prediction p;
  p.measured[Channel("ax")] = {0.05, 0.15, 0.05, NAN};
  p.predicted[Channel("ax")] = {0.0, 0.0, 0.0, 0.0};
  p.measured[Channel("az")] = {-9.0, -9.0, -9.0, -9.0};
  p.predicted[Channel("az")] = {-9.5, -9.5, -9.5, -9.5};
  removeHorizontalAccelBias(&p);
  const std::vector<double>& ax = p.predicted.at(Channel("ax"));
  EXPECT_NEAR(ax[0], 0.25 / 3.0, 1e-15);  // the mean of the finite differences
  EXPECT_NEAR(p.measured.at(Channel("ax"))[1] - ax[1], 0.15 - 0.25 / 3.0, 1e-15);  // the varying part stays
  EXPECT_DOUBLE_EQ(p.predicted.at(Channel("az"))[0], -9.5);  // az: thrust or mass, kept
}

// A 1 % inertia-like change in a flight whose roll acceleration has an RMS of 10 rad/s^2 is 1 %
// of its torque: below the 3 % a bifilar pendulum measures to. A 1.5 % rotor-speed change is the
// motor's threshold.
TEST(Scoring, EffectSizeRelativeToTheFlight) {
  Prediction nominal, fitted;
  nominal.measured[Channel("pdot")] = {10.0, -10.0};
  nominal.predicted[Channel("pdot")] = {10.0, -10.0};
  fitted.predicted[Channel("pdot")] = {10.1, -10.1};
  nominal.measured[Channel("w1")] = {1000.0, 1000.0};
  nominal.predicted[Channel("w1")] = {1000.0, 1000.0};
  fitted.predicted[Channel("w1")] = {1020.0, 1020.0};
  const double J[3] = {0.02, 0.02, 0.04};
  const EffectSize e = effectSize({nominal}, {fitted}, J, 1.0, 1.0, 0.0);
  EXPECT_NEAR(e.speed_pct, 2.0, 1e-12);
  EXPECT_NEAR(e.relative_pct, 2.0, 1e-12);  // the larger of 1 % torque and 2 % speed
  EXPECT_LT(e.relative_pct, Thresholds{}.min_effect_pct);
}

// The noise of the logged rotor speeds in a prediction, on literal numbers: two rotors of
// 4 rad/s noise at 100 Hz, gains 0.16 and -0.16 rad/s^2 per rad/s, a 0.05 s window (n = 5):
// sqrt(2 * 16 * 0.0256 * w / 5) with w = 6/5 for an angular acceleration, 9/4 for a force; a
// rate gain adds 12 / (h^2 n (n^2 - 1)) per rotor; a rotor of unknown noise adds nothing.
TEST(Scoring, SpeedNoiseFloorPropagatesTheTelemetryNoiseThroughTheSmoothing) {
  const std::vector<StreamNoise> speed = {{4.0, 100.0}, {4.0, 100.0}, {NAN, NAN}};
  const std::vector<double> gain = {0.16, -0.16, 1.0}, none = {0.0, 0.0, 0.0};
  EXPECT_NEAR(speedNoiseFloor(gain, none, 1.2, speed, 0.05), std::sqrt(2.0 * 16.0 * 0.0256 * 1.2 / 5.0), 1e-12);
  EXPECT_NEAR(speedNoiseFloor(gain, none, 2.25, speed, 0.05), std::sqrt(2.0 * 16.0 * 0.0256 * 2.25 / 5.0), 1e-12);
  const std::vector<double> rate = {1e-3, 0.0, 0.0};
  const double slope2 = 12.0 / (0.01 * 0.01 * 5.0 * 24.0);
  EXPECT_NEAR(speedNoiseFloor(none, rate, 1.2, speed, 0.05), std::sqrt(16.0 * 1e-6 * slope2), 1e-12);
  // A window shorter than three samples counts as three.
  EXPECT_NEAR(speedNoiseFloor(gain, none, 1.2, speed, 0.001), std::sqrt(2.0 * 16.0 * 0.0256 * 1.2 / 3.0), 1e-12);
}

// A mass error and a kT error close the same thrust gap (az 2 -> 0.2, noise 0.02); kT also
// closes part of the roll gap (pdot 0.26 -> 0.25, noise 0.16) that mass leaves alone, so it
// ranks first; the share a verdict is judged on is the thrust group's for both.
TEST(Scoring, GroupEvidenceRanksTheCandidateThatAlsoClosesAnotherGroupFirst) {
  const std::map<Channel, double> unit = {{"az", 1.0}, {"pdot", 0.3}};
  const GroupEvidence kT = groupEvidence({channelGap("az", 2.0, 0.2, 0.02), channelGap("pdot", 0.26, 0.25, 0.16)}, unit);
  const GroupEvidence mass = groupEvidence({channelGap("az", 2.0, 0.2, 0.02), channelGap("pdot", 0.26, 0.26, 0.16)}, unit);
  ASSERT_TRUE(kT.best && mass.best);
  EXPECT_EQ(*kT.best, AxisGroup::Translation);
  EXPECT_NEAR(kT.share, mass.share, 1e-12);
  EXPECT_NEAR(kT.share, (4.0 - 0.04) / (4.0 - 0.0004), 1e-12);
  EXPECT_NEAR(kT.rank - mass.rank, (0.26 * 0.26 - 0.25 * 0.25) / (0.26 * 0.26 - 0.16 * 0.16), 1e-12);
  // Losing ground in another group counts against: a kT that made pdot 0.3 ranks below mass.
  const GroupEvidence worse = groupEvidence({channelGap("az", 2.0, 0.2, 0.02), channelGap("pdot", 0.26, 0.30, 0.16)}, unit);
  EXPECT_LT(worse.rank, mass.rank);
  // Nothing with a gap: no group, NaN.
  const GroupEvidence none = groupEvidence({channelGap("az", 0.02, 0.02, 0.02)}, unit);
  EXPECT_FALSE(none.best);
  EXPECT_TRUE(std::isnan(none.rank));
}

}  // namespace
}  // namespace rb::diag
