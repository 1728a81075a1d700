#pragma once
// Sim-to-real gap diagnosis: the data types shared by the replay, the gap metrics,
// the candidate fits and the report. All SI; channels are typed (diagnose/channel.hpp), with
// the Log CSV v1 names only at the boundary.
#include <cstddef>
#include <map>
#include <string>
#include <optional>
#include <vector>

#include "rotorbench/diagnose/channel.hpp"

namespace rb::diag {

/// Measured against predicted, sample by sample, for some channels of one log.
struct Prediction {
  std::string log;                                       ///< the log file
  std::vector<double> t_s;                               ///< log time
  std::map<Channel, std::vector<double>> measured;   ///< per channel; NaN = not logged
  std::map<Channel, std::vector<double>> predicted;  ///< per channel; NaN = not predicted
  std::vector<int> window;  ///< output error: the multiple-shooting window of each sample (-1: none)
};

/// Gap of one channel. NaN where undefined.
struct GapMetrics {
  std::size_t n = 0;          ///< samples with both measured and predicted finite
  double rmse = 0.0;          ///< in the channel's unit
  double nrmse = 0.0;         ///< rmse / std(measured) (the denominator: std of the measured signal)
  double fit_pct = 0.0;       ///< MATLAB compare: 100 (1 - |y - yhat| / |y - mean y|)
  double theil_u = 0.0;       ///< Theil's inequality coefficient U1 in [0, 1]
  double theil_bias = 0.0;    ///< U^M, share of the MSE from the mean difference
  double theil_variance = 0.0;    ///< U^S, from the standard-deviation difference
  double theil_covariance = 0.0;  ///< U^C, from imperfect correlation (U^M + U^S + U^C = 1)
  double rmse_zero = 0.0;     ///< baseline: predict 0
  double rmse_mean = 0.0;     ///< baseline: predict the mean of the measured signal
  double noise_floor = 0.0;   ///< estimated RMS of the measurement noise (no model can beat it)
};

/// One channel's gap before (nominal model) and after (augmented model), on held-out data.
struct ChannelGap {
  Channel channel = Channel::rate(0);
  GapMetrics before, after;
  /// Share of the reducible gap closed: (rmse_before - rmse_after) / (rmse_before - noise floor),
  /// in percent; NaN if the gap before is already at the noise floor.
  double closed_pct = 0.0;
};

/// The gap in one flight regime or one time window.
struct SliceGap {
  std::string label;          ///< "hover", "roll excitation", "t 12.5-13.0 s", "2-5 Hz", ...
  Channel channel = Channel::rate(0);
  double t0_s = 0.0, t1_s = 0.0;  ///< for time windows (0, 0 otherwise)
  double rmse = 0.0;
  std::size_t n = 0;
};

/// One fitted parameter with its 95 % confidence interval from the Jacobian at the optimum.
struct ParamEstimate {
  std::string name, unit;
  double nominal = 0.0, value = 0.0, sigma = 0.0, ci_lo = 0.0, ci_hi = 0.0;
  double lower = 0.0, upper = 0.0;  ///< bounds used
  bool at_bound = false;
};

enum class Verdict { Supported, NotSupported, NotIdentifiable };
const char* toString(Verdict v);

struct CandidateResult {
  std::string name;         ///< "rotor_drag", "inertia_scale", ...
  std::string description;  ///< one line for the user
  std::vector<ParamEstimate> params;
  std::vector<std::string> correlated;  ///< "a ~ b (rho 0.97)" for |rho| > 0.9
  double train_cost_before = 0.0, train_cost_after = 0.0;
  std::vector<ChannelGap> heldout;  ///< per channel, nominal vs this candidate, held-out data
  double heldout_reduction_pct = 0.0;  ///< RMSE reduction on the dominant channel
  /// Share of the held-out gap above the noise floor that the candidate closes in the axis group
  /// where it closes most, each channel weighted by 1 / unit^2 so units cancel, in percent, at
  /// most 100 (scoring.hpp closedShare).
  double heldout_closed_pct = 0.0;
  /// The ranking's key: that share with credit below the noise floor (it may pass 100), plus the
  /// shares closed (or, negative, lost) in the other axis groups.
  double heldout_rank_pct = 0.0;
  double bic = 0.0;
  /// Channels with a real held-out gap that this candidate makes more than 5 % worse.
  std::vector<Channel> harmed;
  /// Its size in physical terms on the held-out flights (torque at their rates, force at their
  /// speeds, share of the weight); empty unless supported.
  std::string effect_size;
  /// Its size relative to the flight (EffectSize::relative_pct; for a motor candidate the rotor
  /// speeds' change in percent of their mean).
  double effect_pct = 0.0;
  Verdict verdict = Verdict::NotSupported;
  std::string reason;  ///< why this verdict (and, if not identifiable, which experiment would tell)
};

/// A curve for the report's overlays: one channel of a held-out log.
struct Overlay {
  std::string log;
  Channel channel = Channel::rate(0);
  std::vector<double> t_s, measured, nominal, augmented;
};

struct DiagnosisResult {
  std::string vehicle;
  std::vector<std::string> train_logs, holdout_logs;
  std::string split;          ///< how the held-out part was chosen ("by flight", "by maneuver 70/30")
  std::string method;         ///< replay method(s) used
  /// The replay the candidates were fitted and judged in: "equation error", or "output error"
  /// when the log is too slow for its differentiated rates.
  std::string decided_by;
  double time_offset_s = 0.0; ///< estimated input-to-output offset applied
  std::optional<Channel> dominant_channel;  ///< none only when no channel could be compared
  /// The dominant channel's name, "" if none.
  std::string dominantName() const { return dominant_channel ? dominant_channel->name() : std::string(); }
  std::vector<ChannelGap> nominal;    ///< held-out gap of the nominal model (after = before)
  std::vector<SliceGap> by_regime, worst_windows, by_band;
  std::vector<CandidateResult> ranked;     ///< best first
  std::vector<std::string> combination;    ///< forward-stepwise selection (may be empty)
  std::vector<ChannelGap> combined;        ///< held-out gap with the combination
  std::string top_effect;                  ///< "" = no candidate explains the gap
  std::string motor_effect;                ///< best supported motor-model candidate ("" = none), judged on w1..wN
  /// One finding per independent axis group ("rotation", "translation", "motor"): the best
  /// supported candidate of that group's channels, when it closes at least 15 % of their gap.
  std::vector<std::pair<std::string, std::string>> findings;  ///< (group, candidate)
  /// Other supported candidates that close nearly as much of the gap as the top effect (within
  /// 10 points of its heldout_closed_pct): this log cannot tell them from it.
  std::vector<std::string> alternatives;
  std::string summary;                     ///< the answer in words
  std::vector<Overlay> overlays;
  double seconds = 0.0;                    ///< wall time of the diagnosis
};

}  // namespace rb::diag
