#include "rotorbench/diagnose/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <limits>
#include <stdexcept>

namespace rb::diag {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kPi = 3.14159265358979323846;

bool finite(double v) { return std::isfinite(v); }

void requireSize(const std::vector<double>& v, std::size_t n, const std::string& what) {
  if (v.size() != n)
    throw std::invalid_argument("diag: " + what + " has " + std::to_string(v.size()) +
                                " samples, expected " + std::to_string(n));
}

/// Median of the positive time steps (0 if there is none).
double medianStep(const std::vector<double>& t_s) {
  std::vector<double> dt;
  dt.reserve(t_s.size());
  for (std::size_t i = 1; i < t_s.size(); ++i)
    if (t_s[i] > t_s[i - 1]) dt.push_back(t_s[i] - t_s[i - 1]);
  if (dt.empty()) return 0.0;
  std::nth_element(dt.begin(), dt.begin() + dt.size() / 2, dt.end());
  return dt[dt.size() / 2];
}

/// measured - predicted of one channel (NaN where either is missing).
std::vector<double> residual(const Prediction& p, const Channel& channel) {
  const std::vector<double>& m = p.measured.at(channel);
  const std::vector<double>& y = p.predicted.at(channel);
  requireSize(m, p.t_s.size(), "measured " + channel.name());
  requireSize(y, p.t_s.size(), "predicted " + channel.name());
  std::vector<double> e(m.size());
  for (std::size_t i = 0; i < m.size(); ++i) e[i] = m[i] - y[i];
  return e;
}

/// `decimals` decimals; with `trim` trailing zeros dropped (0.5 -> "0.5", 10 -> "10").
std::string fmt(double v, int decimals, bool trim) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  std::string s = buf;
  if (trim && s.find('.') != std::string::npos) {
    s.erase(s.find_last_not_of('0') + 1);
    if (s.back() == '.') s.pop_back();
  }
  return s;
}

/// In-place iterative radix-2 FFT (X_k = sum x_n exp(-2 pi i k n / L)); L a power of two;
/// tw[k] = exp(-2 pi i k / L) for k < L/2.
void fft(std::vector<std::complex<double>>& a, const std::vector<std::complex<double>>& tw) {
  const std::size_t n = a.size();
  for (std::size_t i = 1, j = 0; i < n; ++i) {  // bit-reversal permutation
    std::size_t bit = n >> 1;
    for (; j & bit; bit >>= 1) j ^= bit;
    j ^= bit;
    if (i < j) std::swap(a[i], a[j]);
  }
  for (std::size_t len = 2; len <= n; len <<= 1) {
    const std::size_t stride = n / len;
    for (std::size_t i = 0; i < n; i += len)
      for (std::size_t k = 0; k < len / 2; ++k) {
        const std::complex<double> u = a[i + k], v = a[i + k + len / 2] * tw[k * stride];
        a[i + k] = u + v;
        a[i + k + len / 2] = u - v;
      }
  }
}

bool isPowerOfTwo(std::size_t n) { return n != 0 && (n & (n - 1)) == 0; }

}  // namespace

GapMetrics gapMetrics(const std::vector<double>& measured, const std::vector<double>& predicted,
                      double noise_floor) {
  requireSize(predicted, measured.size(), "predicted");
  GapMetrics g;
  g.noise_floor = noise_floor;
  double sum_y = 0, sum_yh = 0;
  for (std::size_t i = 0; i < measured.size(); ++i)
    if (finite(measured[i]) && finite(predicted[i])) {
      ++g.n;
      sum_y += measured[i];
      sum_yh += predicted[i];
    }
  if (g.n < 2) {
    g.rmse = g.nrmse = g.fit_pct = g.theil_u = kNaN;
    g.theil_bias = g.theil_variance = g.theil_covariance = g.rmse_zero = g.rmse_mean = kNaN;
    return g;
  }
  const double n = static_cast<double>(g.n);
  const double my = sum_y / n, myh = sum_yh / n;
  // Second pass about the means (no cancellation for signals with a large offset).
  double see = 0, syy = 0, shh = 0, syh = 0, sy2 = 0, sh2 = 0;
  for (std::size_t i = 0; i < measured.size(); ++i)
    if (finite(measured[i]) && finite(predicted[i])) {
      const double y = measured[i], yh = predicted[i];
      see += (y - yh) * (y - yh);
      syy += (y - my) * (y - my);
      shh += (yh - myh) * (yh - myh);
      syh += (y - my) * (yh - myh);
      sy2 += y * y;
      sh2 += yh * yh;
    }
  const double mse = see / n, s_y = std::sqrt(syy / n), s_yh = std::sqrt(shh / n), cov = syh / n;
  g.rmse = std::sqrt(mse);
  g.nrmse = s_y > 0 ? g.rmse / s_y : kNaN;
  g.fit_pct = s_y > 0 ? 100.0 * (1.0 - g.rmse / s_y) : kNaN;
  const double u_den = std::sqrt(sy2 / n) + std::sqrt(sh2 / n);
  g.theil_u = u_den > 0 ? g.rmse / u_den : kNaN;
  if (mse > 0) {
    // Theil's split; 2 (1 - r) s_yh s_y = 2 (s_yh s_y - cov) needs no division by a zero std.
    g.theil_bias = (myh - my) * (myh - my) / mse;
    g.theil_variance = (s_yh - s_y) * (s_yh - s_y) / mse;
    g.theil_covariance = 2.0 * (s_yh * s_y - cov) / mse;
  } else {
    g.theil_bias = g.theil_variance = g.theil_covariance = kNaN;
  }
  g.rmse_zero = std::sqrt(sy2 / n);
  g.rmse_mean = s_y;
  return g;
}

GapMetrics gapMetrics(const Prediction& p, const Channel& channel) {
  const std::vector<double>& m = p.measured.at(channel);
  const std::vector<double>& y = p.predicted.at(channel);
  requireSize(m, p.t_s.size(), "measured " + channel.name());
  return gapMetrics(m, y, noiseFloor(p.t_s, m));
}

double noiseFloor(const std::vector<double>& t_s, const std::vector<double>& y) {
  constexpr std::size_t k = 4;
  requireSize(y, t_s.size(), "signal");
  const double h = medianStep(t_s);
  if (h <= 0) return kNaN;
  // z = D / sqrt(sum w_j^2), D = sum w_j y_j the k-th divided difference over k + 1 consecutive
  // samples, w_j = 1 / prod_{l != j} (t_j - t_l): white noise gives var z = s^2 on any clock.
  std::vector<double> z;
  z.reserve(y.size());
  std::size_t run = 0;  // consecutive usable samples ending at i
  for (std::size_t i = 0; i < y.size(); ++i) {
    const bool joined = i > 0 && t_s[i] > t_s[i - 1] && t_s[i] - t_s[i - 1] <= 10.0 * h;
    run = !finite(y[i]) ? 0 : (run > 0 && joined ? run + 1 : 1);
    if (run < k + 1) continue;
    const std::size_t a = i - k;
    double d = 0, w2 = 0;
    for (std::size_t j = a; j <= i; ++j) {
      double prod = 1;
      for (std::size_t l = a; l <= i; ++l)
        if (l != j) prod *= t_s[j] - t_s[l];
      d += y[j] / prod;
      w2 += 1.0 / (prod * prod);
    }
    z.push_back(d / std::sqrt(w2));
  }
  if (z.size() < 2) return kNaN;
  double mean = 0;
  for (double v : z) mean += v;
  mean /= static_cast<double>(z.size());
  double var = 0;
  for (double v : z) var += (v - mean) * (v - mean);
  return std::sqrt(var / static_cast<double>(z.size() - 1));
}

StreamNoise streamNoise(const std::vector<double>& t_s, const std::vector<double>& y) {
  requireSize(y, t_s.size(), "signal");
  StreamNoise out{kNaN, kNaN};
  const std::size_t N = y.size();
  double scale = 0.0, span = 0.0;
  std::size_t rows = 0;
  for (std::size_t i = 0; i < N; ++i) {
    if (!finite(y[i])) continue;
    scale = std::max(scale, std::fabs(y[i]));
    ++rows;
    if (i > 0 && finite(y[i - 1])) span += t_s[i] - t_s[i - 1];
  }
  if (rows < 6 || !(span > 0.0)) return out;
  // Straight runs: two or more consecutive row intervals on one line (a slower stream
  // interpolated onto the rows). Each is kept as its first row and slope.
  struct Line {
    double t0, y0, slope;
    std::size_t first, last;  // rows
  };
  std::vector<Line> lines;
  const double tol = 1e-9 * std::max(scale, 1e-300);
  std::size_t in_lines = 0, intervals = 0;
  std::size_t a = 0;  // first row of the current run
  double run_slope = kNaN;
  const auto close_run = [&](std::size_t last) {
    if (last >= a + 2 && finite(run_slope)) {
      lines.push_back({t_s[a], y[a], run_slope, a, last});
      in_lines += last - a;
    }
  };
  for (std::size_t i = 0; i + 1 < N; ++i) {
    if (!finite(y[i]) || !finite(y[i + 1]) || !(t_s[i + 1] > t_s[i])) {
      close_run(i);
      a = i + 1;
      run_slope = kNaN;
      continue;
    }
    ++intervals;
    const double sl = (y[i + 1] - y[i]) / (t_s[i + 1] - t_s[i]);
    if (finite(run_slope) && std::fabs(sl - run_slope) * (t_s[i + 1] - t_s[i]) <= tol) continue;
    close_run(i);
    a = i;
    run_slope = sl;
  }
  close_run(N - 1);
  // A stream logged on every row: its own noise floor at the row rate.
  if (intervals == 0 || static_cast<double>(in_lines) < 0.5 * static_cast<double>(intervals)) {
    out.sigma = noiseFloor(t_s, y);
    out.rate_Hz = static_cast<double>(rows) / span;
    return out;
  }
  // The stream's samples are where neighbouring lines meet (its knots may fall between rows, so
  // no row holds them; a row next to one is a blend of two samples with less noise than either).
  std::vector<double> tk, yk;
  for (std::size_t k = 0; k + 1 < lines.size(); ++k) {
    const Line& A = lines[k];
    const Line& B = lines[k + 1];
    const double ds = A.slope - B.slope;
    if (std::fabs(ds) * (t_s[B.first] - t_s[A.last] + 1e-300) <= tol || B.first > A.last + 2) continue;  // parallel or a gap
    const double tx = (B.y0 - A.y0 + A.slope * A.t0 - B.slope * B.t0) / ds;
    if (tx < t_s[A.first] || tx > t_s[B.last]) continue;
    tk.push_back(tx);
    yk.push_back(A.y0 + A.slope * (tx - A.t0));
  }
  if (yk.size() < 6) return out;
  out.sigma = noiseFloor(tk, yk);
  out.rate_Hz = static_cast<double>(yk.size()) / span;
  return out;
}

namespace {

constexpr double kHoverVz_m_s = 0.3, kClimbVz_m_s = 0.5;
constexpr double kSmallRate_rad_s = 0.3;   // below: hovering; never "high rates"
constexpr double kExciteRate_rad_s = 0.2;  // an axis below this is not being excited
constexpr double kHighRate_rad_s = 1.0;

// |omega| per sample (NaN throughout unless p, q and r are all logged).
std::vector<double> rateMagnitude(const std::vector<double>* const rate[3], bool has_omega, std::size_t n) {
  std::vector<double> omega(n, kNaN);
  if (has_omega)
    for (std::size_t i = 0; i < n; ++i)
      omega[i] = std::sqrt((*rate[0])[i] * (*rate[0])[i] + (*rate[1])[i] * (*rate[1])[i] +
                           (*rate[2])[i] * (*rate[2])[i]);
  return omega;
}

// Hover, climb and descent from vz (NED: climbing is vz < 0).
void verticalRegimes(const std::vector<double>& vz, const std::vector<double>& omega, bool has_omega,
                     std::size_t n, Regimes& out) {
  std::vector<char> hover(n, 0), climb(n, 0), descent(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const double v = vz[i];
    if (!finite(v)) continue;
    // NaN omega compares false: a hover sample needs its rates finite when they are logged.
    hover[i] = std::fabs(v) < kHoverVz_m_s && (!has_omega || omega[i] < kSmallRate_rad_s);
    climb[i] = v < -kClimbVz_m_s;
    descent[i] = v > kClimbVz_m_s;
  }
  out.emplace_back("hover", std::move(hover));
  out.emplace_back("climb", std::move(climb));
  out.emplace_back("descent", std::move(descent));
}

// Marks the samples where sig[axis] is large for itself (above its RMS and the excitation
// threshold) and beats the other axes' signals.
void markDominant(const std::vector<double>* const sig[3], int axis, std::size_t n, std::vector<char>& mask) {
  const std::vector<double>& x = *sig[axis];
  double ss = 0;
  std::size_t m = 0;
  for (double v : x)
    if (finite(v)) ss += v * v, ++m;
  if (m == 0) return;
  const double rms = std::sqrt(ss / static_cast<double>(m));
  for (std::size_t i = 0; i < n; ++i) {
    const double a = std::fabs(x[i]);
    if (!(a >= kExciteRate_rad_s && a > rms)) continue;
    bool top = true;
    for (int b = 0; b < 3; ++b)
      if (b != axis && sig[b] && std::fabs((*sig[b])[i]) > a) top = false;
    if (top) mask[i] = 1;
  }
}

// Axis excitation: the axis' rate (or its command) is large for itself and beats the others.
void excitationRegimes(const std::vector<double>* const rate[3], const std::vector<double>* const cmd[3],
                       std::size_t n, Regimes& out) {
  const char* axis_label[3] = {"roll excitation", "pitch excitation", "yaw excitation"};
  for (int a = 0; a < 3; ++a) {
    if (!rate[a] && !cmd[a]) continue;
    std::vector<char> mask(n, 0);
    if (rate[a]) markDominant(rate, a, n, mask);
    if (cmd[a]) markDominant(cmd, a, n, mask);
    out.emplace_back(axis_label[a], std::move(mask));
  }
}

// High rates: |omega| at or above its 90th percentile, clamped to [small, high] rate.
std::vector<char> highRateMask(const std::vector<double>& omega, std::size_t n) {
  std::vector<double> fin;
  for (double w : omega)
    if (finite(w)) fin.push_back(w);
  std::vector<char> high(n, 0);
  if (!fin.empty()) {
    const std::size_t i90 = static_cast<std::size_t>(0.9 * static_cast<double>(fin.size() - 1));
    std::nth_element(fin.begin(), fin.begin() + i90, fin.end());
    const double thr = std::max(kSmallRate_rad_s, std::min(fin[i90], kHighRate_rad_s));
    for (std::size_t i = 0; i < n; ++i) high[i] = omega[i] >= thr;
  }
  return high;
}

// Low battery: the smoothed vbat in the lowest 20 % of its range.
std::vector<char> lowBatteryMask(const std::vector<double>& vbat, const std::vector<double>& t_s, std::size_t n) {
  // Centred 1 s moving mean (two pointers over prefix sums of the finite samples).
  std::vector<double> sum(n + 1, 0.0), cnt(n + 1, 0.0), smooth(n, kNaN);
  for (std::size_t i = 0; i < n; ++i) {
    const bool f = finite(vbat[i]);
    sum[i + 1] = sum[i] + (f ? vbat[i] : 0.0);
    cnt[i + 1] = cnt[i] + (f ? 1.0 : 0.0);
  }
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (std::size_t i = 0, a = 0, b = 0; i < n; ++i) {
    while (t_s[a] < t_s[i] - 0.5) ++a;
    while (b < n && t_s[b] <= t_s[i] + 0.5) ++b;
    if (!finite(vbat[i]) || cnt[b] == cnt[a]) continue;
    smooth[i] = (sum[b] - sum[a]) / (cnt[b] - cnt[a]);
    lo = std::min(lo, smooth[i]);
    hi = std::max(hi, smooth[i]);
  }
  std::vector<char> low(n, 0);
  if (hi > lo)
    for (std::size_t i = 0; i < n; ++i) low[i] = smooth[i] <= lo + 0.2 * (hi - lo);
  return low;
}

}  // namespace

// The regimes in report order; a channel is looked up (and its length checked) in this order:
// p q r, vz, p_sp q_sp r_sp, vbat.
Regimes classifyRegimes(const std::map<std::string, std::vector<double>>& ch,
                        const std::vector<double>& t_s) {
  const std::size_t n = t_s.size();
  auto get = [&](const std::string& name) -> const std::vector<double>* {
    const auto it = ch.find(name);
    if (it == ch.end()) return nullptr;
    requireSize(it->second, n, name);
    return &it->second;
  };
  Regimes out;

  const std::vector<double>* rate[3] = {get("p"), get("q"), get("r")};
  const bool has_omega = rate[0] && rate[1] && rate[2];
  const std::vector<double> omega = rateMagnitude(rate, has_omega, n);

  if (const std::vector<double>* vz = get("vz")) verticalRegimes(*vz, omega, has_omega, n, out);

  const std::vector<double>* cmd[3] = {get("p_sp"), get("q_sp"), get("r_sp")};
  excitationRegimes(rate, cmd, n, out);

  if (has_omega) out.emplace_back("high rates", highRateMask(omega, n));

  if (const std::vector<double>* vbat = get("vbat")) out.emplace_back("low battery", lowBatteryMask(*vbat, t_s, n));
  return out;
}

std::vector<SliceGap> gapByRegime(const Prediction& p, const Regimes& regimes) {
  std::map<Channel, std::vector<double>> res;
  for (const auto& [channel, m] : p.measured)
    if (p.predicted.count(channel)) res[channel] = residual(p, channel);
  std::vector<SliceGap> out;
  for (const auto& [label, mask] : regimes) {
    if (mask.size() != p.t_s.size())
      throw std::invalid_argument("diag: regime " + label + " has " + std::to_string(mask.size()) +
                                  " samples, expected " + std::to_string(p.t_s.size()));
    for (const auto& [channel, e] : res) {
      SliceGap s;
      s.label = label;
      s.channel = channel;
      double ss = 0;
      for (std::size_t i = 0; i < e.size(); ++i)
        if (mask[i] && finite(e[i])) ss += e[i] * e[i], ++s.n;
      s.rmse = s.n > 0 ? std::sqrt(ss / static_cast<double>(s.n)) : kNaN;
      out.push_back(s);
    }
  }
  return out;
}

std::vector<SliceGap> worstWindows(const Prediction& p, const Channel& channel, double window_s,
                                   int k) {
  const std::vector<double> e = residual(p, channel);
  const std::vector<double>& t = p.t_s;
  const std::size_t n = t.size();
  std::vector<SliceGap> out;
  if (n < 2 || window_s <= 0 || k <= 0) return out;
  const double h = medianStep(t);
  std::vector<double> ss(n + 1, 0.0);
  std::vector<std::size_t> cnt(n + 1, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const bool f = finite(e[i]);
    ss[i + 1] = ss[i] + (f ? e[i] * e[i] : 0.0);
    cnt[i + 1] = cnt[i] + (f ? 1 : 0);
  }
  // Candidate windows [t_i, t_i + window_s): samples i .. j-1; only windows inside the record
  // (the last sample stands for [t_last, t_last + h)).
  struct Cand {
    double t0, rmse;
    std::size_t n;
  };
  std::vector<Cand> cand;
  for (std::size_t i = 0, j = 0; i < n && t[i] + window_s <= t[n - 1] + h * (1 + 1e-9); ++i) {
    j = std::max(j, i);
    while (j < n && t[j] < t[i] + window_s) ++j;
    const std::size_t c = cnt[j] - cnt[i];
    if (c >= 2 && 2 * c >= j - i) cand.push_back({t[i], std::sqrt((ss[j] - ss[i]) / c), c});
  }
  const int decimals = std::clamp(static_cast<int>(std::ceil(-std::log10(window_s))) + 1, 1, 4);
  std::vector<char> taken(cand.size(), 0);
  for (int pick = 0; pick < k; ++pick) {
    std::size_t best = cand.size();
    for (std::size_t c = 0; c < cand.size(); ++c)
      if (!taken[c] && (best == cand.size() || cand[c].rmse > cand[best].rmse)) best = c;
    if (best == cand.size()) break;
    const double t0 = cand[best].t0, t1 = t0 + window_s;
    for (std::size_t c = 0; c < cand.size(); ++c)  // drop windows overlapping the pick
      if (cand[c].t0 < t1 && t0 < cand[c].t0 + window_s) taken[c] = 1;
    SliceGap s;
    s.label = "t " + fmt(t0, decimals, false) + "-" + fmt(t1, decimals, false) + " s";
    s.channel = channel;
    s.t0_s = t0;
    s.t1_s = t1;
    s.rmse = cand[best].rmse;
    s.n = cand[best].n;
    out.push_back(s);
  }
  return out;
}

namespace {

// Uniform samples g at step h: the log's own if its clock is regular (every step within 1 % of
// h), else linear interpolation (NaN across gaps over 3 h or next to a NaN).
std::vector<double> uniformSamples(const std::vector<double>& t_s, const std::vector<double>& x, double h) {
  bool regular = true;
  for (std::size_t i = 1; i < t_s.size() && regular; ++i)
    regular = std::fabs(t_s[i] - t_s[i - 1] - h) <= 0.01 * h;
  std::vector<double> g;
  if (regular) {
    g = x;
  } else {
    const double t0 = t_s.front();
    const std::size_t m = static_cast<std::size_t>(std::floor((t_s.back() - t0) / h + 1e-9)) + 1;
    g.assign(m, kNaN);
    std::size_t j = 0;
    for (std::size_t i = 0; i < m; ++i) {
      const double tg = t0 + static_cast<double>(i) * h;
      while (j + 2 < t_s.size() && t_s[j + 1] <= tg) ++j;
      const double a = t_s[j], b = t_s[j + 1];
      if (std::fabs(tg - a) <= 1e-9 * h) {
        g[i] = x[j];
      } else if (std::fabs(tg - b) <= 1e-9 * h) {
        g[i] = x[j + 1];
      } else if (b - a <= 3.0 * h && finite(x[j]) && finite(x[j + 1])) {
        g[i] = x[j] + (x[j + 1] - x[j]) * (tg - a) / (b - a);
      }
    }
  }
  return g;
}

// Runs of finite samples, [begin, end), with the sum and count over all of them.
struct FiniteRuns {
  std::vector<std::pair<std::size_t, std::size_t>> runs;  // [begin, end)
  double sum = 0;
  std::size_t count = 0, longest = 0;
};

FiniteRuns finiteRuns(const std::vector<double>& g) {
  FiniteRuns r;
  for (std::size_t i = 0; i < g.size();) {
    if (!finite(g[i])) {
      ++i;
      continue;
    }
    std::size_t j = i;
    for (; j < g.size() && finite(g[j]); ++j) r.sum += g[j];
    r.count += j - i;
    r.longest = std::max(r.longest, j - i);
    r.runs.emplace_back(i, j);
    i = j;
  }
  return r;
}

// Welch average: Hann-windowed segments of L samples, half overlapping, inside each run; the
// summed |X_k|^2 in acc, sum w^2 in *w2, the segment count in s.segments.
std::vector<double> welchSum(const std::vector<double>& g, const FiniteRuns& fr, std::size_t L, Spectrum& s,
                             double* w2_out) {
  std::vector<double> w(L);
  double w2 = 0;
  for (std::size_t i = 0; i < L; ++i) {
    w[i] = 0.5 - 0.5 * std::cos(2.0 * kPi * static_cast<double>(i) / static_cast<double>(L));
    w2 += w[i] * w[i];
  }
  std::vector<std::complex<double>> tw(L / 2), buf(L);
  for (std::size_t k = 0; k < L / 2; ++k)
    tw[k] = std::polar(1.0, -2.0 * kPi * static_cast<double>(k) / static_cast<double>(L));
  std::vector<double> acc(L / 2 + 1, 0.0);
  for (const auto& [a, b] : fr.runs)
    for (std::size_t st = a; st + L <= b; st += L / 2) {
      for (std::size_t i = 0; i < L; ++i) buf[i] = (g[st + i] - s.mean) * w[i];
      fft(buf, tw);
      for (std::size_t k = 0; k <= L / 2; ++k) acc[k] += std::norm(buf[k]);
      ++s.segments;
    }
  *w2_out = w2;
  return acc;
}

}  // namespace

Spectrum powerSpectrum(const std::vector<double>& t_s, const std::vector<double>& x,
                       std::size_t segment) {
  requireSize(x, t_s.size(), "signal");
  if (segment != 0 && (!isPowerOfTwo(segment) || segment < 8))
    throw std::invalid_argument("diag: Welch segment " + std::to_string(segment) +
                                " is not a power of two >= 8");
  Spectrum s;
  const double h = medianStep(t_s);
  if (h <= 0) return s;
  s.fs_Hz = 1.0 / h;

  const std::vector<double> g = uniformSamples(t_s, x, h);

  // Runs of finite samples, the mean over all of them, the segment length.
  const FiniteRuns fr = finiteRuns(g);
  if (fr.count == 0) return s;
  s.mean = fr.sum / static_cast<double>(fr.count);
  std::size_t L = segment;
  if (L == 0) {
    const std::size_t cap = std::min(fr.longest, std::max<std::size_t>(256, g.size() / 8));
    L = 1;
    while (2 * L <= cap) L *= 2;
  }
  if (L < 8 || L > fr.longest) return s;
  s.segment = L;
  s.df_Hz = s.fs_Hz / static_cast<double>(L);

  double w2 = 0;
  const std::vector<double> acc = welchSum(g, fr, L, s, &w2);
  // One-sided PSD: |X_k|^2 / (fs sum w^2), doubled except at 0 and Nyquist, so that
  // sum psd df = mean of sum (x w)^2 / sum w^2 over segments (Parseval).
  s.f_Hz.resize(L / 2 + 1);
  s.psd.resize(L / 2 + 1);
  for (std::size_t k = 0; k <= L / 2; ++k) {
    s.f_Hz[k] = static_cast<double>(k) * s.df_Hz;
    const double one_sided = (k == 0 || k == L / 2) ? 1.0 : 2.0;
    s.psd[k] = one_sided * acc[k] / (static_cast<double>(s.segments) * s.fs_Hz * w2);
  }
  return s;
}

Spectrum residualSpectrum(const Prediction& p, const Channel& channel, std::size_t segment) {
  return powerSpectrum(p.t_s, residual(p, channel), segment);
}

namespace {

std::vector<SliceGap> bandPowers(const Spectrum& s, const Channel& channel,
                                 const std::vector<std::pair<double, double>>& bands_Hz) {
  std::vector<SliceGap> out;
  for (const auto& [lo, hi] : bands_Hz) {
    SliceGap g;
    g.label = fmt(lo, 2, true) + "-" + fmt(hi, 2, true) + " Hz";
    g.channel = channel;
    if (s.segments == 0) {
      g.rmse = kNaN;
      out.push_back(g);
      continue;
    }
    const double nyquist = s.f_Hz.back();
    double power = (lo <= 0 && 0 < hi) ? s.mean * s.mean : 0.0;
    for (std::size_t k = 0; k < s.f_Hz.size(); ++k) {
      const double f = s.f_Hz[k];
      const bool last = k + 1 == s.f_Hz.size() && hi >= nyquist * (1 - 1e-9);
      if (f >= lo && (f < hi || last)) {
        power += s.psd[k] * s.df_Hz;
        ++g.n;
      }
    }
    g.rmse = std::sqrt(power);
    out.push_back(g);
  }
  return out;
}

}  // namespace

std::vector<SliceGap> gapByBand(const Prediction& p, const Channel& channel,
                                const std::vector<std::pair<double, double>>& bands_Hz) {
  return bandPowers(residualSpectrum(p, channel), channel, bands_Hz);
}

std::vector<SliceGap> gapByBand(const Prediction& p, const Channel& channel) {
  const Spectrum s = residualSpectrum(p, channel);
  return bandPowers(s, channel, defaultBands(0.5 * s.fs_Hz));
}

std::vector<std::pair<double, double>> defaultBands(double nyquist_Hz) {
  const double edges[] = {0.0, 0.5, 2.0, 5.0, 10.0};
  const std::size_t m = sizeof edges / sizeof edges[0];
  std::vector<std::pair<double, double>> out;
  for (std::size_t i = 0; i < m && edges[i] < nyquist_Hz; ++i)
    out.emplace_back(edges[i], i + 1 < m ? std::min(edges[i + 1], nyquist_Hz) : nyquist_Hz);
  return out;
}

}  // namespace rb::diag
