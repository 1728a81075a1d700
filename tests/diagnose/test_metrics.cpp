// Gap metrics of the sim-to-real diagnosis against analytic cases.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "rotorbench/diagnose/metrics.hpp"

using namespace rb::diag;

namespace {

const double kNaN = std::numeric_limits<double>::quiet_NaN();
const double kPi = 3.14159265358979323846;

/// t_i = i / fs (exact for the sample times the tests compare against).
std::vector<double> timeAxis(std::size_t n, double fs_Hz) {
  std::vector<double> t(n);
  for (std::size_t i = 0; i < n; ++i) t[i] = static_cast<double>(i) / fs_Hz;
  return t;
}

/// sin(2 pi f t) over whole periods (mean 0 and mean square 1/2 to rounding).
std::vector<double> sine(const std::vector<double>& t, double f_Hz, double amp = 1.0,
                         double phase = 0.0) {
  std::vector<double> y(t.size());
  for (std::size_t i = 0; i < t.size(); ++i) y[i] = amp * std::sin(2 * kPi * f_Hz * t[i] + phase);
  return y;
}

double theilSum(const GapMetrics& g) {
  return g.theil_bias + g.theil_variance + g.theil_covariance;
}

double meanSquare(const std::vector<double>& e) {
  double s = 0;
  std::size_t n = 0;
  for (double v : e)
    if (std::isfinite(v)) s += v * v, ++n;
  return s / static_cast<double>(n);
}

Prediction predictionOf(const std::vector<double>& t, const std::vector<double>& measured,
                        const std::vector<double>& predicted, const Channel& channel = "p") {
  Prediction p;
  p.log = "synthetic.csv";
  p.t_s = t;
  p.measured[channel] = measured;
  p.predicted[channel] = predicted;
  return p;
}

}  // namespace

// ---- gapMetrics ------------------------------------------------------------------------------

TEST(GapMetrics, PerfectPredictionHasZeroGapAndAnalyticBaselines) {
  // y = 2 + sin over 10 whole periods: mean 2, population std 1/sqrt(2), mean square 4.5.
  const std::vector<double> t = timeAxis(1000, 100.0);
  std::vector<double> y = sine(t, 1.0);
  for (double& v : y) v += 2.0;
  const GapMetrics g = gapMetrics(y, y, 0.01);
  EXPECT_EQ(g.n, 1000u);
  EXPECT_EQ(g.rmse, 0.0);
  EXPECT_EQ(g.nrmse, 0.0);
  EXPECT_EQ(g.fit_pct, 100.0);
  EXPECT_EQ(g.theil_u, 0.0);
  EXPECT_TRUE(std::isnan(g.theil_bias));  // the split of a zero MSE is undefined
  EXPECT_NEAR(g.rmse_zero, std::sqrt(4.5), 1e-12);
  EXPECT_NEAR(g.rmse_mean, std::sqrt(0.5), 1e-12);
  EXPECT_EQ(g.noise_floor, 0.01);
}

TEST(GapMetrics, ConstantOffsetIsAllBias) {
  const std::vector<double> t = timeAxis(1000, 100.0);
  const std::vector<double> y = sine(t, 1.0);
  std::vector<double> yh = y;
  for (double& v : yh) v += 0.3;
  const GapMetrics g = gapMetrics(y, yh, 0.0);
  EXPECT_NEAR(g.rmse, 0.3, 1e-12);
  EXPECT_NEAR(g.nrmse, 0.3 * std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(g.fit_pct, 100.0 * (1 - 0.3 * std::sqrt(2.0)), 1e-9);
  EXPECT_NEAR(g.theil_bias, 1.0, 1e-12);
  EXPECT_NEAR(g.theil_variance, 0.0, 1e-12);
  EXPECT_NEAR(g.theil_covariance, 0.0, 1e-12);
  // U1 = 0.3 / (sqrt(1/2) + sqrt(1/2 + 0.09)).
  EXPECT_NEAR(g.theil_u, 0.3 / (std::sqrt(0.5) + std::sqrt(0.59)), 1e-12);
}

TEST(GapMetrics, ScaledSignalIsAllVariance) {
  // yhat = 0.8 y, y of zero mean: r = 1, equal means, MSE = 0.04 mean(y^2) = (s_yh - s_y)^2.
  const std::vector<double> t = timeAxis(1000, 100.0);
  const std::vector<double> y = sine(t, 1.0);
  std::vector<double> yh = y;
  for (double& v : yh) v *= 0.8;
  const GapMetrics g = gapMetrics(y, yh, 0.0);
  EXPECT_NEAR(g.rmse, 0.2 * std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(g.theil_variance, 1.0, 1e-9);
  EXPECT_NEAR(g.theil_bias, 0.0, 1e-12);
  EXPECT_NEAR(g.theil_covariance, 0.0, 1e-9);
}

TEST(GapMetrics, PhaseShiftIsAllCovariance) {
  // sin(wt) against sin(wt + phi): equal means and stds, r = cos(phi), MSE = 1 - cos(phi).
  const double phi = 0.4;
  const std::vector<double> t = timeAxis(1000, 100.0);
  const GapMetrics g = gapMetrics(sine(t, 1.0), sine(t, 1.0, 1.0, phi), 0.0);
  EXPECT_NEAR(g.rmse, std::sqrt(1 - std::cos(phi)), 1e-12);
  EXPECT_NEAR(g.theil_covariance, 1.0, 1e-9);
  EXPECT_NEAR(g.theil_bias, 0.0, 1e-12);
  EXPECT_NEAR(g.theil_variance, 0.0, 1e-9);
}

TEST(GapMetrics, WhiteNoiseIsMostlyCovarianceAndRmseIsItsRms) {
  // yhat = y + e, e white (sigma 0.1) independent of y: U^M ~ 1/n, U^S ~ sigma^2 / (4 s_y^2)
  // = 0.005, so U^C > 0.98; the rmse is the sample RMS of e exactly.
  const std::vector<double> t = timeAxis(10000, 100.0);
  const std::vector<double> y = sine(t, 1.0);
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.1);
  std::vector<double> yh = y, e(y.size());
  for (std::size_t i = 0; i < y.size(); ++i) yh[i] += e[i] = noise(rng);
  const GapMetrics g = gapMetrics(y, yh, 0.0);
  EXPECT_NEAR(g.rmse, std::sqrt(meanSquare(e)), 1e-12);
  EXPECT_GT(g.theil_covariance, 0.98);
  EXPECT_LT(g.theil_bias, 0.01);
  EXPECT_LT(g.theil_variance, 0.01);
  EXPECT_NEAR(theilSum(g), 1.0, 1e-12);
}

TEST(GapMetrics, TheilSplitSumsToOneForMixedErrors) {
  const std::vector<double> t = timeAxis(2000, 100.0);
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0.0, 0.2);
  for (int c = 0; c < 5; ++c) {
    const std::vector<double> y = sine(t, 0.7 + c, 1.0 + c);
    std::vector<double> yh = sine(t, 0.7 + c, 0.9 * (1.0 + c), 0.1 * c);
    for (double& v : yh) v += 0.05 * c + noise(rng);
    EXPECT_NEAR(theilSum(gapMetrics(y, yh, 0.0)), 1.0, 1e-12) << "case " << c;
  }
}

TEST(GapMetrics, FitMatchesMatlabCompareFormula) {
  // 100 (1 - ||y - yhat|| / ||y - mean y||), computed here from the norms directly.
  const std::vector<double> t = timeAxis(500, 100.0);
  const std::vector<double> y = sine(t, 2.0, 1.5);
  const std::vector<double> yh = sine(t, 2.0, 1.2, 0.2);
  double num = 0, den = 0, mean = 0;
  for (double v : y) mean += v / static_cast<double>(y.size());
  for (std::size_t i = 0; i < y.size(); ++i) {
    num += (y[i] - yh[i]) * (y[i] - yh[i]);
    den += (y[i] - mean) * (y[i] - mean);
  }
  const GapMetrics g = gapMetrics(y, yh, 0.0);
  EXPECT_NEAR(g.fit_pct, 100.0 * (1 - std::sqrt(num / den)), 1e-9);
  EXPECT_NEAR(g.fit_pct, 100.0 * (1 - g.nrmse), 1e-9);
}

TEST(GapMetrics, NaNSamplesAreSkipped) {
  const std::vector<double> t = timeAxis(1000, 100.0);
  const std::vector<double> y = sine(t, 1.0);
  const std::vector<double> yh = sine(t, 1.0, 0.9, 0.1);
  std::vector<double> y_gaps = y, yh_gaps = yh, y_kept, yh_kept;
  for (std::size_t i = 0; i < y.size(); ++i) {
    if (i % 7 == 0) y_gaps[i] = kNaN;
    if (i % 11 == 0) yh_gaps[i] = kNaN;
    if (i % 7 != 0 && i % 11 != 0) y_kept.push_back(y[i]), yh_kept.push_back(yh[i]);
  }
  const GapMetrics a = gapMetrics(y_gaps, yh_gaps, 0.0), b = gapMetrics(y_kept, yh_kept, 0.0);
  EXPECT_EQ(a.n, y_kept.size());
  EXPECT_DOUBLE_EQ(a.rmse, b.rmse);
  EXPECT_DOUBLE_EQ(a.fit_pct, b.fit_pct);
  EXPECT_DOUBLE_EQ(a.theil_u, b.theil_u);
  EXPECT_DOUBLE_EQ(a.theil_covariance, b.theil_covariance);
  EXPECT_DOUBLE_EQ(a.rmse_mean, b.rmse_mean);
}

TEST(GapMetrics, FewerThanTwoSamplesGiveNaN) {
  const GapMetrics g = gapMetrics({1.0, kNaN, 3.0}, {1.5, 2.0, kNaN}, 0.2);
  EXPECT_EQ(g.n, 1u);
  EXPECT_TRUE(std::isnan(g.rmse));
  EXPECT_TRUE(std::isnan(g.nrmse));
  EXPECT_TRUE(std::isnan(g.fit_pct));
  EXPECT_TRUE(std::isnan(g.theil_u));
  EXPECT_TRUE(std::isnan(g.theil_bias));
  EXPECT_TRUE(std::isnan(g.rmse_zero));
  EXPECT_TRUE(std::isnan(g.rmse_mean));
  EXPECT_EQ(g.noise_floor, 0.2);
  EXPECT_EQ(gapMetrics({}, {}, 0.0).n, 0u);
}

TEST(GapMetrics, ChannelOfPredictionUsesTheMeasuredNoiseFloor) {
  const std::vector<double> t = timeAxis(1000, 100.0);
  std::vector<double> y = sine(t, 1.0);
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.02);
  for (double& v : y) v += noise(rng);
  const Prediction p = predictionOf(t, y, sine(t, 1.0));
  const GapMetrics g = gapMetrics(p, "p");
  EXPECT_DOUBLE_EQ(g.noise_floor, noiseFloor(t, y));
  EXPECT_DOUBLE_EQ(g.rmse, gapMetrics(y, sine(t, 1.0), 0.0).rmse);
  EXPECT_THROW(gapMetrics(p, "q"), std::out_of_range);
}

// ---- noiseFloor ------------------------------------------------------------------------------

TEST(NoiseFloor, RecoversWhiteNoiseOnASmoothSignal) {
  // 1 Hz unit sine plus a ramp, 100 Hz, 30 s. The estimate's relative std is
  // sqrt(2 * C(16,8) / C(8,4)^2 / n) / 2 = 2.1 % at n = 3000 (4th differences are correlated over
  // 4 lags), so 10 % is about 5 sigma.
  const std::vector<double> t = timeAxis(3000, 100.0);
  int seed = 1;
  for (double sigma : {0.001, 0.01, 0.1}) {
    std::mt19937 rng(seed++);
    std::normal_distribution<double> noise(0.0, sigma);
    std::vector<double> y = sine(t, 1.0);
    for (std::size_t i = 0; i < y.size(); ++i) y[i] += 0.5 * t[i] + noise(rng);
    EXPECT_NEAR(noiseFloor(t, y), sigma, 0.10 * sigma) << "sigma " << sigma;
  }
}

TEST(NoiseFloor, ZeroNoiseGivesAlmostZero) {
  // The 4th difference of a 1 Hz unit sine at 100 Hz has amplitude (2 sin(pi/100))^4 = 1.6e-5;
  // its RMS over sqrt(C(8,4)) is 1.3e-6: the smooth part does not leak.
  const std::vector<double> t = timeAxis(3000, 100.0);
  EXPECT_LT(noiseFloor(t, sine(t, 1.0)), 1e-5);
}

TEST(NoiseFloor, HandlesJitteredClockAndNaNGaps) {
  // Time jitter of +-20 % of the step: plain differences would see y' dt as noise (about
  // 2 pi * 0.0012 = 0.007 here, 7 times the noise); divided differences do not.
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> jitter(-0.002, 0.002);
  std::normal_distribution<double> noise(0.0, 0.001);
  std::vector<double> t(3000), y(3000);
  for (std::size_t i = 0; i < t.size(); ++i) {
    t[i] = static_cast<double>(i) / 100.0 + jitter(rng);
    y[i] = std::sin(2 * kPi * t[i]) + noise(rng);
  }
  EXPECT_NEAR(noiseFloor(t, y), 0.001, 0.0001);
  for (std::size_t i = 500; i < 3000; i += 400)  // blocks of NaN and single NaN
    for (std::size_t j = i; j < i + (i % 800 == 100 ? 1 : 30); ++j) y[j] = kNaN;
  EXPECT_NEAR(noiseFloor(t, y), 0.001, 0.0001);
  EXPECT_TRUE(std::isnan(noiseFloor({0.0, 0.01, 0.02}, {1.0, 2.0, 3.0})));
}

TEST(NoiseFloor, QuantisationAddsItsVarianceWhenDitheredByNoise) {
  // Noise std q/2 or more dithers the quantiser: its error is then nearly uniform and
  // independent (Widrow), so the floor is sqrt(sigma^2 + q^2/12).
  const std::vector<double> t = timeAxis(3000, 100.0);
  const double sigma = 0.01, q = 0.02;
  std::mt19937 rng(9);
  std::normal_distribution<double> noise(0.0, sigma);
  std::vector<double> y = sine(t, 1.0);
  for (double& v : y) v = q * std::round((v + noise(rng)) / q);
  const double expected = std::sqrt(sigma * sigma + q * q / 12);
  EXPECT_NEAR(noiseFloor(t, y), expected, 0.10 * expected);
}

TEST(NoiseFloor, CoarseQuantisationOfASlowSignalIsNotFlooredAtQOverSqrt12) {
  // A 0.1 Hz unit sine quantised in steps of 0.1 with no noise moves less than q per sample: its
  // error is a slow sawtooth that 4th differences barely see. As documented, no q / sqrt(12)
  // floor is applied (0.37 q / sqrt(12) is what this gives).
  const std::vector<double> t = timeAxis(3000, 100.0);
  const double q = 0.1;
  std::vector<double> y = sine(t, 0.1);
  for (double& v : y) v = q * std::round(v / q);
  EXPECT_LT(noiseFloor(t, y), q / std::sqrt(12.0));
}

// ---- regimes -----------------------------------------------------------------------------------

namespace {

/// A 10 s flight at 100 Hz: hover 0-2 s, climb 2-4 s (vz -1), descent 4-6 s (vz +1), roll doublet
/// 6-7 s (p +-1), pitch doublet 7-8 s (q +-1), yaw doublet 8-9 s (r +-0.5), hover 9-10 s;
/// vbat falls linearly from 12.6 V to 11.0 V.
std::map<std::string, std::vector<double>> flight(const std::vector<double>& t) {
  std::map<std::string, std::vector<double>> ch;
  for (const char* c : {"vz", "p", "q", "r", "vbat"}) ch[c].assign(t.size(), 0.0);
  for (std::size_t i = 0; i < t.size(); ++i) {
    const double ti = t[i], sgn = std::fmod(ti, 1.0) < 0.5 ? 1.0 : -1.0;
    ch["vz"][i] = ti >= 2 && ti < 4 ? -1.0 : ti >= 4 && ti < 6 ? 1.0 : 0.0;
    if (ti >= 6 && ti < 7) ch["p"][i] = sgn;
    if (ti >= 7 && ti < 8) ch["q"][i] = sgn;
    if (ti >= 8 && ti < 9) ch["r"][i] = 0.5 * sgn;
    ch["vbat"][i] = 12.6 - 1.6 * ti / 10.0;
  }
  return ch;
}

const std::vector<char>& mask(const Regimes& r, const std::string& label) {
  for (const auto& [l, m] : r)
    if (l == label) return m;
  throw std::out_of_range(label);
}

bool has(const Regimes& r, const std::string& label) {
  for (const auto& [l, m] : r)
    if (l == label) return true;
  return false;
}

}  // namespace

// A 100 Hz stream with white noise, stamped 2.3 ms off the rows and interpolated linearly onto a
// jittered 500 Hz clock, as a log import puts rotor-speed telemetry beside the gyro: every row
// next to a sample blends two samples, so the rows alone show a fraction of the noise.
TEST(StreamNoise, RecoversTheNoiseAndRateOfAStreamInterpolatedOntoFasterRows) {
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 4.0);
  std::uniform_real_distribution<double> jitter(-2e-4, 2e-4);
  std::vector<double> ts, ys;
  for (int k = 0; k < 2000; ++k) {
    const double t = 0.0023 + 0.01 * k;
    ts.push_back(t);
    ys.push_back(2000.0 + 150.0 * std::sin(2.0 * 3.14159265358979 * 2.0 * t) + noise(rng));
  }
  std::vector<double> rows, y;
  for (int k = 0; k < 9950; ++k) {
    const double t = 0.01 + 0.002 * k + jitter(rng);
    std::size_t j = 0;
    while (j + 2 < ts.size() && ts[j + 1] < t) ++j;
    rows.push_back(t);
    y.push_back(ys[j] + (ys[j + 1] - ys[j]) * (t - ts[j]) / (ts[j + 1] - ts[j]));
  }
  const StreamNoise sn = streamNoise(rows, y);
  std::printf("stream noise %.3f (true 4), rate %.1f Hz (true 100); the rows' own noise floor %.3f\n", sn.sigma,
              sn.rate_Hz, noiseFloor(rows, y));
  EXPECT_NEAR(sn.sigma, 4.0, 0.4);
  EXPECT_NEAR(sn.rate_Hz, 100.0, 5.0);
  EXPECT_LT(noiseFloor(rows, y), 0.5 * 4.0);  // why the stream's own samples are needed
  // Sampled on every row, a stream is its own noise floor at the row rate.
  const StreamNoise raw = streamNoise(ts, ys);
  EXPECT_NEAR(raw.sigma, noiseFloor(ts, ys), 1e-12);
  EXPECT_NEAR(raw.rate_Hz, 100.0, 0.1);
}

TEST(Regimes, LabelsEachSegmentOfAKnownFlight) {
  const std::vector<double> t = timeAxis(1000, 100.0);
  const Regimes r = classifyRegimes(flight(t), t);
  ASSERT_EQ(r.size(), 8u);
  for (std::size_t i = 0; i < t.size(); ++i) {
    const double ti = t[i];
    EXPECT_EQ(mask(r, "hover")[i], ti < 2 || ti >= 9) << ti;
    EXPECT_EQ(mask(r, "climb")[i], ti >= 2 && ti < 4) << ti;
    EXPECT_EQ(mask(r, "descent")[i], ti >= 4 && ti < 6) << ti;
    EXPECT_EQ(mask(r, "roll excitation")[i], ti >= 6 && ti < 7) << ti;
    EXPECT_EQ(mask(r, "pitch excitation")[i], ti >= 7 && ti < 8) << ti;
    // |r| = 0.5 is above its RMS (0.16) and 0.2 rad/s, and dominates the other axes.
    EXPECT_EQ(mask(r, "yaw excitation")[i], ti >= 8 && ti < 9) << ti;
    // |omega| is 1 on 6-8 s (20 % of the flight), so P90 = 1 rad/s.
    EXPECT_EQ(mask(r, "high rates")[i], ti >= 6 && ti < 8) << ti;
  }
  // The 1 s centred mean of a linear vbat is linear except within 0.5 s of the ends, where it
  // is the value at 0.25 s and 9.75 s; the lowest 20 % of that range starts at
  // 9.75 - 0.2 * 9.5 = 7.85 s.
  for (std::size_t i = 0; i < t.size(); ++i)
    if (std::fabs(t[i] - 7.85) > 0.015) {
      EXPECT_EQ(mask(r, "low battery")[i], t[i] > 7.85) << t[i];
    }
}

TEST(Regimes, GyroNoiseInHoverIsNeitherExcitationNorHighRates) {
  const std::vector<double> t = timeAxis(1000, 100.0);
  std::map<std::string, std::vector<double>> ch;
  std::mt19937 rng(2);
  std::normal_distribution<double> noise(0.0, 0.02);
  for (const char* c : {"vz", "p", "q", "r"})
    for (std::size_t i = 0; i < t.size(); ++i) ch[c].push_back(noise(rng));
  const Regimes r = classifyRegimes(ch, t);
  for (std::size_t i = 0; i < t.size(); ++i) {
    EXPECT_EQ(mask(r, "hover")[i], 1);
    EXPECT_EQ(mask(r, "high rates")[i], 0);
    EXPECT_EQ(mask(r, "roll excitation")[i], 0);
  }
}

TEST(Regimes, MissingChannelsDropTheirRegimes) {
  const std::vector<double> t = timeAxis(1000, 100.0);
  std::map<std::string, std::vector<double>> all = flight(t), ch;
  ch["p_sp"] = all["p"];  // a rate command alone
  ch["vz"] = all["vz"];
  const Regimes r = classifyRegimes(ch, t);
  EXPECT_TRUE(has(r, "hover") && has(r, "climb") && has(r, "descent"));
  EXPECT_TRUE(has(r, "roll excitation"));
  EXPECT_FALSE(has(r, "pitch excitation") || has(r, "yaw excitation"));
  EXPECT_FALSE(has(r, "high rates") || has(r, "low battery"));
  // Without rates, hover is judged by vz alone; the roll command marks its doublet.
  EXPECT_EQ(mask(r, "hover")[650], 1);
  EXPECT_EQ(mask(r, "roll excitation")[650], 1);
  EXPECT_TRUE(classifyRegimes({}, t).empty());
  ch["vz"].pop_back();
  EXPECT_THROW(classifyRegimes(ch, t), std::invalid_argument);
}

TEST(Regimes, GapByRegimeIsTheRmseInsideEachMask) {
  // The model is off by 0.1 rad/s during the roll doublet only; q is measured but not predicted.
  const std::vector<double> t = timeAxis(1000, 100.0);
  const std::map<std::string, std::vector<double>> ch = flight(t);
  std::vector<double> pred = ch.at("p");
  for (std::size_t i = 600; i < 700; ++i) pred[i] += 0.1;
  Prediction p = predictionOf(t, ch.at("p"), pred);
  p.measured["q"] = ch.at("q");
  const std::vector<SliceGap> g = gapByRegime(p, classifyRegimes(ch, t));
  ASSERT_EQ(g.size(), 8u);  // one channel in eight regimes
  for (const SliceGap& s : g) {
    EXPECT_EQ(s.channel, "p");
    if (s.label == "roll excitation") {
      EXPECT_EQ(s.n, 100u);
      EXPECT_NEAR(s.rmse, 0.1, 1e-12);
    } else if (s.label == "high rates") {
      EXPECT_EQ(s.n, 200u);
      EXPECT_NEAR(s.rmse, 0.1 / std::sqrt(2.0), 1e-12);
    } else if (s.label == "hover") {
      EXPECT_EQ(s.n, 300u);
      EXPECT_EQ(s.rmse, 0.0);
    }
  }
}

// ---- worstWindows ------------------------------------------------------------------------------

TEST(WorstWindows, FindsTheBurstsWorstFirstWithoutOverlap) {
  // Residual 3 on [2.0, 2.5) s, 1 on [8.0, 8.5) s, 2 on [5.0, 5.5) s, 0 elsewhere.
  const std::vector<double> t = timeAxis(1000, 100.0);
  std::vector<double> meas(t.size(), 0.0), pred(t.size(), 0.0);
  for (std::size_t i = 200; i < 250; ++i) meas[i] = 3.0;
  for (std::size_t i = 500; i < 550; ++i) meas[i] = 2.0;
  for (std::size_t i = 800; i < 850; ++i) meas[i] = -1.0;
  const Prediction p = predictionOf(t, meas, pred);
  const std::vector<SliceGap> w = worstWindows(p, "p", 0.5, 3);
  ASSERT_EQ(w.size(), 3u);
  EXPECT_EQ(w[0].label, "t 2.00-2.50 s");
  EXPECT_NEAR(w[0].rmse, 3.0, 1e-12);
  EXPECT_EQ(w[0].n, 50u);
  EXPECT_EQ(w[1].label, "t 5.00-5.50 s");
  EXPECT_NEAR(w[1].rmse, 2.0, 1e-12);
  EXPECT_EQ(w[2].label, "t 8.00-8.50 s");
  EXPECT_NEAR(w[2].rmse, 1.0, 1e-12);
  EXPECT_DOUBLE_EQ(w[2].t0_s, 8.0);
  EXPECT_DOUBLE_EQ(w[2].t1_s, 8.5);
  // Asking for many: at most 20 windows of 0.5 s fit in 10 s, none overlaps, worst first.
  const std::vector<SliceGap> all = worstWindows(p, "p", 0.5, 100);
  EXPECT_LE(all.size(), 20u);
  for (std::size_t a = 0; a < all.size(); ++a) {
    if (a > 0) {
      EXPECT_LE(all[a].rmse, all[a - 1].rmse);
    }
    for (std::size_t b = a + 1; b < all.size(); ++b)
      EXPECT_TRUE(all[a].t1_s <= all[b].t0_s + 1e-12 || all[b].t1_s <= all[a].t0_s + 1e-12);
  }
  EXPECT_TRUE(worstWindows(p, "p", 20.0, 3).empty());  // longer than the log
  EXPECT_THROW(worstWindows(p, "vz", 0.5, 3), std::out_of_range);
}

TEST(WorstWindows, WindowsMostlyMissingAreSkipped) {
  // Residual 1 wherever finite; 70 % of the samples of 0-5 s are NaN. A window of 50 samples
  // starting at sample s < 500 holds 0.3 (500 - s) + (s - 450) finite ones, at least half only
  // for s >= 465 (4.65 s): no window inside the sparse part is reported.
  const std::vector<double> t = timeAxis(1000, 100.0);
  std::vector<double> meas(t.size(), 1.0), pred(t.size(), 0.0);
  for (std::size_t i = 0; i < 500; ++i)
    if (i % 10 < 7) meas[i] = kNaN;
  const std::vector<SliceGap> w = worstWindows(predictionOf(t, meas, pred), "p", 0.5, 100);
  ASSERT_FALSE(w.empty());
  for (const SliceGap& s : w) {
    EXPECT_GE(s.t0_s, 4.6) << s.label;
    EXPECT_GE(2 * s.n, 50u) << s.label;
    EXPECT_DOUBLE_EQ(s.rmse, 1.0);
  }
}

// ---- spectrum and bands ------------------------------------------------------------------------

namespace {

double sumSquares(const std::vector<SliceGap>& bands) {
  double s = 0;
  for (const SliceGap& b : bands) s += b.rmse * b.rmse;
  return s;
}

}  // namespace

TEST(Spectrum, WhiteNoiseHasTheFlatOneSidedLevel) {
  // One-sided PSD of white noise: 2 sigma^2 / fs. Its mean over the bins estimates sigma^2 from
  // the 30000 samples with a relative std of about sqrt(2 / 30000) = 0.8 % (0.83 % seen over 300
  // seeds), so 3 % is about 4 sigma.
  const double fs = 500.0, sigma = 0.3;
  const std::vector<double> t = timeAxis(30000, fs);
  std::mt19937 rng(4);
  std::normal_distribution<double> noise(0.0, sigma);
  std::vector<double> x(t.size());
  for (double& v : x) v = noise(rng);
  const Spectrum s = powerSpectrum(t, x);
  EXPECT_EQ(s.segment, 2048u);  // max(256, 30000 / 8) = 3750 -> 2048
  EXPECT_EQ(s.segments, 28u);   // starts 0, 1024, ... with start + 2048 <= 30000
  EXPECT_NEAR(s.df_Hz, fs / 2048, 1e-9);  // fs is 1 / (median step), to rounding
  double mean_psd = 0;
  for (std::size_t k = 1; k + 1 < s.psd.size(); ++k) mean_psd += s.psd[k] / (s.psd.size() - 2);
  EXPECT_NEAR(mean_psd, 2 * sigma * sigma / fs, 0.03 * 2 * sigma * sigma / fs);
  EXPECT_EQ(powerSpectrum(timeAxis(500, 100.0), std::vector<double>(500, 1.0)).segment, 256u);
  EXPECT_THROW(powerSpectrum(t, x, 300), std::invalid_argument);
}

TEST(Bands, SevenHertzResidualLandsInItsBandAndParsevalHolds) {
  // Residual 0.3 sin(2 pi 7 t) + white noise 0.05, 100 Hz, 60 s. Noise power is spread evenly
  // over 0-50 Hz, so the 5-10 Hz band holds 0.045 + 0.0025 * 5/50 of 0.0475.
  const std::vector<double> t = timeAxis(6000, 100.0);
  std::mt19937 rng(8);
  std::normal_distribution<double> noise(0.0, 0.05);
  std::vector<double> meas = sine(t, 7.0, 0.3), pred(t.size(), 0.0);
  for (double& v : meas) v += noise(rng);
  const Prediction p = predictionOf(t, meas, pred);
  const std::vector<SliceGap> b = gapByBand(p, "p", defaultBands(50.0));
  ASSERT_EQ(b.size(), 5u);
  EXPECT_EQ(b[3].label, "5-10 Hz");
  EXPECT_EQ(b[4].label, "10-50 Hz");
  const double total = meanSquare(meas);
  EXPECT_NEAR(sumSquares(b), total, 0.02 * total);
  EXPECT_NEAR(b[3].rmse * b[3].rmse, 0.045 + 0.0025 * 0.1, 0.03 * 0.045);
  EXPECT_NEAR(b[4].rmse * b[4].rmse, 0.0025 * 0.8, 0.1 * 0.0025 * 0.8);
  // The bins add up: 0 .. Nyquist counted once each.
  std::size_t bins = 0;
  for (const SliceGap& s : b) bins += s.n;
  EXPECT_EQ(bins, residualSpectrum(p, "p").psd.size());
  // On this regular clock the bands at the spectrum's own Nyquist are exactly these.
  EXPECT_DOUBLE_EQ(sumSquares(gapByBand(p, "p")), sumSquares(b));
}

TEST(Bands, MeanGoesToTheBandHoldingZeroHertz) {
  // Residual 0.2 + 0.1 sin(2 pi 1 t): 0.04 in 0-0.5 Hz, 0.005 in 0.5-2 Hz (the Hann side lobes of
  // the 1 Hz line beyond 0.5 Hz away are below -31 dB).
  const std::vector<double> t = timeAxis(6000, 100.0);
  std::vector<double> meas = sine(t, 1.0, 0.1), pred(t.size(), 0.0);
  for (double& v : meas) v += 0.2;
  const std::vector<SliceGap> b = gapByBand(predictionOf(t, meas, pred), "p", defaultBands(50.0));
  EXPECT_NEAR(b[0].rmse * b[0].rmse, 0.04, 0.01 * 0.04);
  EXPECT_NEAR(b[1].rmse * b[1].rmse, 0.005, 0.02 * 0.005);
  EXPECT_NEAR(sumSquares(b), 0.045, 0.01 * 0.045);
}

TEST(Bands, JitteredClockAndNaNGapsAreHandled) {
  // +-20 % time jitter (resampled by linear interpolation, which damps 7 Hz at 100 Hz by
  // (w h)^2 / 12 = 1.6 % in amplitude, 3.2 % in power) and a 1 s NaN gap (segments skip it).
  std::mt19937 rng(6);
  std::uniform_real_distribution<double> jitter(-0.002, 0.002);
  std::vector<double> t(6000), meas(6000), pred(6000, 0.0);
  for (std::size_t i = 0; i < t.size(); ++i) {
    t[i] = static_cast<double>(i) / 100.0 + jitter(rng);
    meas[i] = 0.3 * std::sin(2 * kPi * 7.0 * t[i]);
  }
  for (std::size_t i = 3000; i < 3100; ++i) meas[i] = kNaN;
  const Prediction p = predictionOf(t, meas, pred);
  // Default bands at the spectrum's own Nyquist (half of 1 / median step, not exactly 50 Hz here).
  const std::vector<SliceGap> b = gapByBand(p, "p");
  ASSERT_EQ(b.size(), 5u);
  const double total = meanSquare(meas);
  EXPECT_NEAR(sumSquares(b), total, 0.05 * total);
  EXPECT_GT(b[3].rmse * b[3].rmse, 0.99 * sumSquares(b));
  const Spectrum s = residualSpectrum(p, "p");
  std::size_t peak = 0;
  for (std::size_t k = 0; k < s.psd.size(); ++k)
    if (s.psd[k] > s.psd[peak]) peak = k;
  EXPECT_NEAR(s.f_Hz[peak], 7.0, s.df_Hz);
}

TEST(Bands, TooShortRecordGivesNaN) {
  const std::vector<double> t = timeAxis(6, 100.0);
  const std::vector<SliceGap> b =
      gapByBand(predictionOf(t, std::vector<double>(6, 1.0), std::vector<double>(6, 0.0)), "p",
                defaultBands(50.0));
  ASSERT_EQ(b.size(), 5u);
  EXPECT_TRUE(std::isnan(b[0].rmse));
  EXPECT_EQ(residualSpectrum(predictionOf(t, t, t), "p").segments, 0u);
}

TEST(Bands, DefaultBandsAreCutAtNyquist) {
  using B = std::vector<std::pair<double, double>>;
  EXPECT_EQ(defaultBands(50.0), (B{{0, 0.5}, {0.5, 2}, {2, 5}, {5, 10}, {10, 50}}));
  EXPECT_EQ(defaultBands(8.0), (B{{0, 0.5}, {0.5, 2}, {2, 5}, {5, 8}}));
  EXPECT_EQ(defaultBands(0.4), (B{{0, 0.4}}));
  EXPECT_TRUE(defaultBands(0.0).empty());
}
