#pragma once
// Sim-to-real gap diagnosis: where the gap between a log and the model lies.
// Pure functions of measured and predicted samples (no model, no IO): the gap of a channel
// beside trivial baselines and the measurement noise floor, by flight regime, by time window and
// by frequency band (Welch residual spectrum).
#include <cstddef>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "rotorbench/diagnose/types.hpp"

namespace rb::diag {

/// Gap of `predicted` against `measured` over the samples where both are finite (the vectors must
/// have the same length, else std::invalid_argument). Means and standard deviations are population
/// ones (divide by n), so that MSE = (mean yhat - mean y)^2 + (s_yhat - s_y)^2
/// + 2 (1 - r) s_yhat s_y exactly and U^M + U^S + U^C = 1 (Theil 1966). fit_pct = 100 (1 - nrmse):
/// MATLAB compare's 100 (1 - |y - yhat| / |y - mean y|) has the same denominator as nrmse.
/// `noise_floor` is copied into the result. With n < 2 every metric is NaN; nrmse and fit_pct are
/// NaN if std(measured) = 0, U1 if both signals are 0, and the Theil split if the prediction is
/// perfect (MSE = 0).
GapMetrics gapMetrics(const std::vector<double>& measured, const std::vector<double>& predicted,
                      double noise_floor);
/// The same for one channel of a prediction, with noise_floor = noiseFloor(t_s, measured).
/// Throws std::out_of_range if the channel is not in both measured and predicted.
GapMetrics gapMetrics(const Prediction& p, const Channel& channel);

/// RMS of the measurement noise of y(t) = smooth signal + white noise, by the high-order
/// difference method (Tintner's variate difference method): the k-th difference (k = 4) of white
/// noise of variance s^2 has variance s^2 C(2k, k), while that of a smooth signal sampled fast is
/// of order h^k y^(k) and vanishes. On a jittered clock it uses k-th divided differences with their
/// exact noise gain sum(w_j^2), which reduces to C(2k, k) / (k! h^k)^2 on a uniform one.
/// Runs of finite samples are used separately: NaN and time gaps (> 10 median steps) break them.
/// Quantisation: a signal quantised in steps q that moves less than q per sample has a correlated
/// (sawtooth) quantisation error, which this estimate partly sees; no floor of q / sqrt(12) is
/// applied: a caller that knows q should take max(noiseFloor, q / sqrt(12)) itself.
/// Needs two windows of k + 1 consecutive usable samples, else NaN.
double noiseFloor(const std::vector<double>& t_s, const std::vector<double>& y);

/// A logged stream slower than the log's rows, interpolated linearly onto them (rotor-speed
/// telemetry at 100 Hz in a 500 Hz log). Its own samples are where the straight runs of the
/// interpolated series meet (they may fall between rows; a row beside one blends two samples
/// and has less noise than either, which would hide most of it from noiseFloor). `sigma` is
/// noiseFloor over those samples, `rate_Hz` their count per second of finite log. A series with
/// no straight runs over most of its rows is a stream logged on every row: its noiseFloor and
/// the row rate. NaN when fewer than six samples are found.
struct StreamNoise {
  double sigma = 0.0;
  double rate_Hz = 0.0;
};
StreamNoise streamNoise(const std::vector<double>& t_s, const std::vector<double>& y);

/// Per-sample flight-regime masks (1 = in the regime), in this order when their channels exist:
///   "hover"    |vz| < 0.3 m/s and, if p, q, r are logged, |omega| < 0.3 rad/s;
///   "climb"    vz < -0.5 m/s (NED: up is negative);   "descent"  vz > 0.5 m/s;
///   "roll excitation", "pitch excitation", "yaw excitation": the axis' rate (p, q, r) or its
///              rate command (p_sp, q_sp, r_sp) dominates: |x| >= 0.2 rad/s, |x| > RMS(x) over the
///              log, and |x| >= the other logged axes' |x|;
///   "high rates" |omega| >= max(0.3 rad/s, min(P90(|omega|), 1 rad/s)) (the top decile, or
///              everything above 1 rad/s in a lively flight, never gyro noise near hover; needs
///              all of p, q, r);
///   "low battery" vbat, smoothed over 1 s (the state of charge, not load transients), in the
///              lowest 20 % of its range over the log (none if vbat is constant).
/// A regime whose channels are missing is absent; one whose channels exist may be all zeros.
/// NaN samples are in no regime. Every channel used must have t_s.size() samples, else
/// std::invalid_argument.
using Regimes = std::vector<std::pair<std::string, std::vector<char>>>;
Regimes classifyRegimes(const std::map<std::string, std::vector<double>>& ch,
                        const std::vector<double>& t_s);

/// RMSE of every channel (in both measured and predicted) in every regime: regime-major, channels
/// in name order. n = 0 and rmse NaN where the regime has no finite sample of the channel.
std::vector<SliceGap> gapByRegime(const Prediction& p, const Regimes& regimes);

/// The k windows [t0, t0 + window_s) with the largest RMSE of `channel`, non-overlapping, worst
/// first (greedy: a sliding window starting at every sample; the worst is taken, windows
/// overlapping it are dropped, and so on). A window needs at least half of its samples finite
/// (and 2). Label "t 12.50-13.00 s". Fewer than k if the log does not hold k; none if it is shorter
/// than one window. Throws std::out_of_range for an unknown channel.
std::vector<SliceGap> worstWindows(const Prediction& p, const Channel& channel, double window_s,
                                   int k);

/// One-sided power spectral density by Welch's method.
struct Spectrum {
  std::vector<double> f_Hz;  ///< bin frequencies k fs / L, k = 0 .. L/2
  std::vector<double> psd;   ///< unit^2 / Hz, of the signal minus its mean
  double mean = 0.0;         ///< the removed mean (its power mean^2 sits at 0 Hz)
  double fs_Hz = 0.0;        ///< the (resampled) sample rate
  double df_Hz = 0.0;        ///< bin width fs / L
  std::size_t segment = 0;   ///< L
  std::size_t segments = 0;  ///< segments averaged (0: record too short, psd empty)
};

/// Welch PSD of x(t): Hann window (periodic), 50 % overlap, mean removed (over the whole record)
/// and reported apart, so that mean^2 + sum(psd) df = mean square of x (Parseval, in expectation).
/// A jittered clock (a step more than 1 % off the median) is first resampled to the median step by
/// linear interpolation; interpolation never bridges a NaN or a time gap (> 3 median steps).
/// Segments lie inside runs of finite samples (a segment never holds a NaN). segment = 0 picks
/// the largest power of two not above the longest run nor max(256, samples / 8); a given segment
/// must be a power of two >= 8. Runs shorter than 8 samples give segments = 0.
Spectrum powerSpectrum(const std::vector<double>& t_s, const std::vector<double>& x,
                       std::size_t segment = 0);

/// Welch PSD of the residual measured - predicted of `channel` (for plots and gapByBand).
/// Throws std::out_of_range for an unknown channel.
Spectrum residualSpectrum(const Prediction& p, const Channel& channel, std::size_t segment = 0);

/// Residual RMS per frequency band [lo, hi) Hz from residualSpectrum: sqrt(sum psd df over bins
/// whose frequency is in the band, plus mean^2 for the band holding 0 Hz); a band reaching Nyquist
/// includes the Nyquist bin, so bands covering [0, Nyquist] add up (in squares) to the residual
/// mean square. Label "2-5 Hz"; n = bins in the band; rmse NaN if the record is too short.
std::vector<SliceGap> gapByBand(const Prediction& p, const Channel& channel,
                                const std::vector<std::pair<double, double>>& bands_Hz);
/// The same over defaultBands of the spectrum's own Nyquist frequency (half of 1 / median step),
/// so that the bands always cover 0 .. Nyquist.
std::vector<SliceGap> gapByBand(const Prediction& p, const Channel& channel);

/// 0-0.5, 0.5-2, 2-5, 5-10, 10-Nyquist Hz, cut at Nyquist (bands above it dropped).
std::vector<std::pair<double, double>> defaultBands(double nyquist_Hz);

}  // namespace rb::diag
