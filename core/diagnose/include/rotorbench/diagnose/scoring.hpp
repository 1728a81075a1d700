#pragma once
// How the diagnosis weighs evidence: the unit each channel's gap is measured in, the share of a
// held-out gap a candidate closes, the dominant channel, whether a fitted change is real, which
// channels a candidate makes worse, and how large a supported effect is in physical terms. Pure
// functions on numbers, so that each rule is tested on literal values (tests/diagnose/
// test_scoring.cpp) apart from the fits that feed it.
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "rotorbench/diagnose/candidates.hpp"
#include "rotorbench/diagnose/metrics.hpp"
#include "rotorbench/diagnose/types.hpp"

namespace rb::diag {

/// The diagnosis's decision thresholds in one place, so that how its answers move with each can
/// be measured (verify/independent_bench.hpp sweeps them by +-50 %).
struct Thresholds {
  double above_noise = 0.2;       ///< a gap is real when its part above the noise floor is this share of its mean square
  double sigmas = 3.0;            ///< a fitted change counts beyond this many of its own sigmas
  double supported_share = 0.15;  ///< supported: closes at least this share of the held-out gap
  double harm = 0.05;             ///< a channel is harmed when its RMSE grows by more than this share
  double alternatives_points = 10.0;  ///< alternatives: within this many points of the top's share
  double combination_gain = 0.05;     ///< a combination step must lower the weighted gap by this share
  /// Supported only if the effect is at least this large, in percent (EffectSize::relative_pct):
  /// of the flight's RMS torque per axis or of the weight. 3 %: about what a bifilar pendulum or a
  /// thrust stand measures to, so that a smaller change is within what the preset is known to.
  double min_effect_pct = 3.0;
  /// The same for a motor candidate: its RMS change of the rotor speeds in percent of their mean
  /// (1.5 % of speed is 3 % of thrust).
  double min_speed_pct = 1.5;
};

/// Mean square of a noise floor; an unknown (non-finite) floor counts as none.
double noiseSquare(double noise_floor);

/// A gap stands above its noise floor when the part above it is at least `share` (a fifth) of its
/// mean square (its RMS some 12 % above the floor): noise floors are estimates, good to a few percent.
bool aboveNoise(double rmse, double noise_floor, double share = Thresholds{}.above_noise);

/// The unit a channel's gap is measured in when channels are added up: the measured signal's own
/// variation about its mean (its standard deviation), but at least three noise floors. Not its
/// RMS about zero: az hovers at about -g, and measuring its gap against g would make a 70-98 %
/// cut of a mass or ground-effect gap count for almost nothing beside a rate gap.
double channelUnit(double std_measured, double noise_floor);

/// Share of the held-out gap above the noise floor that `after` closes, over the channels of
/// `gaps` that have a unit, each weighted by 1 / unit^2: sum (before^2 - max(after^2, noise^2))
/// / sum (before^2 - noise^2), at most 1: below the noise floor there is nothing to close (the
/// fit follows noise, or the floor is estimated high). With `below_noise` the credit goes on
/// below it, sum (before^2 - after^2) / sum (before^2 - noise^2), which still tells two
/// candidates apart that both reach the floor (the ranking's key). A channel at its noise floor
/// (not aboveNoise) has nothing to close and can only count against a candidate that makes it
/// worse. NaN if no channel has a gap.
double closedShare(const std::vector<ChannelGap>& gaps, const std::map<Channel, double>& unit,
                   double above_noise = Thresholds{}.above_noise, bool below_noise = false);

/// Independent evidence: the body's rotation (rate derivatives), its translation (the specific
/// force, thrust axis included) and the motors (rotor speeds). One finding per group.
enum class AxisGroup { Rotation, Translation, Motor };
AxisGroup axisGroupOf(const Channel& c);
const char* toString(AxisGroup g);
/// The gaps of one group only.
std::vector<ChannelGap> gapsOfGroup(const std::vector<ChannelGap>& gaps, AxisGroup g);

/// How a candidate's held-out gaps read per axis group. `share` is closedShare in the group where
/// the candidate closes most (`best`; none if no group has a gap), the share a verdict is judged
/// on; `rank` the ranking key: that group's share with credit below the noise floor, plus the
/// shares closed (or, negative, lost) in the other groups. A kT error closes the thrust gap and
/// part of the roll and pitch gaps, a mass error the thrust gap alone: on the same thrust gap
/// the two tie, and the other groups tell them apart.
struct GroupEvidence {
  std::optional<AxisGroup> best;
  double share = NAN, rank = NAN;
};
GroupEvidence groupEvidence(const std::vector<ChannelGap>& gaps, const std::map<Channel, double>& unit,
                            double above_noise = Thresholds{}.above_noise);

/// The dominant channel: of those above their noise floor, the one whose gap stands furthest
/// above it, (rmse^2 - noise^2) / noise^2 (gap over noise, so units do not matter); if none is
/// above its floor, the largest such ratio anyway; nothing if no gap is finite.
std::optional<Channel> dominantChannel(const std::vector<ChannelGap>& nominal,
                                      double above_noise = Thresholds{}.above_noise);

/// What a fitted parameter says.
enum class EstimateKind {
  Significant,        ///< moved more than three sigmas from its reference
  WithinUncertainty,  ///< within three sigmas of it
  AtBound,            ///< stopped at a bound away from the effect off: the data want more than the library allows
  /// Pinned at zero, the physical limit of a quantity that cannot be negative (a filter's time
  /// constant, a damping, an area), while the preset's value is above it: the data want less
  /// than none, so this effect is not what they show (a timing difference, say).
  BeyondPhysical,
};
/// The reference is the value without the effect (ParamSpec::reference), not the preset's value:
/// a gyroscopic candidate that starts at the preset's rotor inertia with the effect off is
/// significant when it differs from zero inertia.
EstimateKind judgeEstimate(const ParamSpec& spec, double value, double sigma, bool at_bound,
                           double sigmas = Thresholds{}.sigmas);

/// A constant accelerometer bias, per log, removed from the horizontal specific force: no
/// airframe candidate makes a constant ax or ay (they all scale with airspeed, rates or tilt),
/// and a bias of a few hundredths of a m/s^2 would otherwise be the largest gap of a hover in
/// units of the channel's own small variation. Predicted ax, ay move by the mean of measured
/// minus predicted over the log's finite rows. az keeps its offset: there it is thrust or mass.
void removeHorizontalAccelBias(Prediction* p);

/// Channels that the candidate makes worse by more than `tolerance` of their RMSE, to a gap above
/// their noise floor: a channel at its floor that a candidate lifts well above it is harmed too.
std::vector<Channel> harmedChannels(const std::vector<ChannelGap>& gaps, double tolerance = Thresholds{}.harm,
                                    double above_noise = Thresholds{}.above_noise);

/// The noise that the logged rotor speeds carry into an equation-error prediction. The model's
/// torque and thrust follow from the logged speeds, so their noise (telemetry is noisy and
/// quantised) is in the prediction as the gyro's is in the measured side; a noise floor of the
/// gyro alone would count it as a gap that no effect can close. Per rotor i: value_gain[i], the
/// channel's sensitivity to w_i (d value / d w_i at the flight's mean speeds), times the stream's
/// noise, through the replay's smoothing over the stream's own samples in the window, n =
/// smoothing_s times the stream's rate (at least 3), whose weights have a sum of squares
/// `value_weights` / n: 9/4 for the local quadratic's value (the specific force), 6/5 for its
/// slope of the running integral (the angular accelerations: an Epanechnikov kernel, 3/4 (1 - x^2),
/// is what the slope weights of a quadratic become when summed from each sample on); and
/// rate_gain[i], the sensitivity to dw_i/dt (the rotor-acceleration torque, spin J_r / J_zz),
/// through the slope weights 12 / (h^2 n (n^2 - 1)). Rotors whose noise is unknown count
/// nothing; the sum is in quadrature.
double speedNoiseFloor(const std::vector<double>& value_gain, const std::vector<double>& rate_gain,
                       double value_weights,
                       const std::vector<StreamNoise>& speed, double smoothing_s);

/// The physical size of a change of the model on held-out data: the RMS difference between the
/// fitted and the nominal prediction, as a torque (J times the angular-acceleration change) per
/// body axis and as a force (m times the specific-force change) per axis, that force as a share
/// of hover weight, with the RMS body rate and speed of the held-out flight (from its log) that
/// it was measured at.
struct EffectSize {
  double torque_N_m[3] = {0.0, 0.0, 0.0};
  double force_N[3] = {0.0, 0.0, 0.0};
  double force_pct_of_weight = 0.0;  ///< |force| / (m g) in percent
  /// The largest of: each axis's torque change in percent of the flight's RMS torque about it
  /// (J times the RMS measured angular acceleration; in output error, which predicts the rates,
  /// the rates' change in percent of their RMS), the force change in percent of the weight, and
  /// the rotor speeds' RMS change in percent of their mean.
  double relative_pct = 0.0;
  double speed_pct = 0.0;  ///< the rotor speeds' RMS change in percent of their mean
  double rate_rms_rad_s = 0.0, speed_rms_m_s = 0.0;
  std::string text() const;          ///< "0.0021 N m about x at 1.2 rad/s RMS; 0.12 N (4 % of weight) ..."
};
EffectSize effectSize(const std::vector<Prediction>& nominal, const std::vector<Prediction>& fitted,
                      const double inertia_diag_kg_m2[3], double mass_kg, double rate_rms_rad_s,
                      double speed_rms_m_s);

}  // namespace rb::diag
