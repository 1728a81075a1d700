// Time offsets between the channels of a log (io/log_import.hpp, estimateTimeOffsets): motor
// input against rotor speed and rotor torque proxies against angular acceleration, by
// cross-correlation on a uniform grid.
#include <algorithm>
#include <cmath>
#include <limits>

#include "rotorbench/io/log_import.hpp"

namespace rb {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Pearson correlation of x[i] with y[i + k] over the overlap, for k = -L..L.
std::vector<double> crossCorrelation(const std::vector<double>& x, const std::vector<double>& y, int L) {
  const int n = static_cast<int>(x.size());
  std::vector<double> r(static_cast<std::size_t>(2 * L + 1), kNaN);
  for (int k = -L; k <= L; ++k) {
    const int a = std::max(0, -k), b = std::min(n, n - k);
    if (b - a < 3) continue;
    double mx = 0, my = 0;
    for (int i = a; i < b; ++i) {
      mx += x[i];
      my += y[i + k];
    }
    mx /= (b - a);
    my /= (b - a);
    double sxy = 0, sxx = 0, syy = 0;
    for (int i = a; i < b; ++i) {
      const double dx = x[i] - mx, dy = y[i + k] - my;
      sxy += dx * dy;
      sxx += dx * dx;
      syy += dy * dy;
    }
    if (sxx > 0 && syy > 0) r[static_cast<std::size_t>(k + L)] = sxy / std::sqrt(sxx * syy);
  }
  return r;
}

struct Grid {
  double t0 = 0, dt = 0;
  std::size_t n = 0;
};

// The column on the uniform grid by linear interpolation; empty if absent or with a NaN.
std::vector<double> onGrid(const LogData& d, const std::string& c, const Grid& g) {
  if (!d.has(c)) return {};
  const std::vector<double>& t = d.col("t");
  const std::vector<double>& v = d.col(c);
  for (const double x : v)
    if (std::isnan(x)) return {};
  std::vector<double> o(g.n);
  std::size_t k = 0;
  for (std::size_t i = 0; i < g.n; ++i) {
    const double ti = g.t0 + static_cast<double>(i) * g.dt;
    while (k + 2 < t.size() && t[k + 1] < ti) ++k;
    const double f = std::clamp((ti - t[k]) / (t[k + 1] - t[k]), 0.0, 1.0);
    o[i] = v[k] + f * (v[k + 1] - v[k]);
  }
  return o;
}

std::vector<double> diff(const std::vector<double>& v) {
  std::vector<double> o(v.size() - 1);
  for (std::size_t i = 1; i < v.size(); ++i) o[i - 1] = v[i] - v[i - 1];
  return o;
}

// Central difference (zero phase) in 1/s.
std::vector<double> centralRate(const std::vector<double>& v, double dt) {
  std::vector<double> o(v.size(), 0.0);
  for (std::size_t i = 1; i + 1 < v.size(); ++i) o[i] = (v[i + 1] - v[i - 1]) / (2 * dt);
  o.front() = o[1];
  o.back() = o[o.size() - 2];
  return o;
}

// Centred moving average of 2h+1 samples (zero phase, so it shifts no lag), by prefix sums.
std::vector<double> smooth(const std::vector<double>& v, int h) {
  const int n = static_cast<int>(v.size());
  std::vector<double> c(v.size() + 1, 0.0), o(v.size());
  for (int i = 0; i < n; ++i) c[i + 1] = c[i] + v[i];
  for (int i = 0; i < n; ++i) {
    const int a = std::max(0, i - h), b = std::min(n - 1, i + h);
    o[static_cast<std::size_t>(i)] = (c[b + 1] - c[a]) / (b - a + 1);
  }
  return o;
}

// Zero-phase band pass: the h_lo moving average minus its h_hi moving average.
std::vector<double> bandPass(const std::vector<double>& v, int h_lo, int h_hi) {
  std::vector<double> lo = smooth(v, h_lo);
  const std::vector<double> trend = smooth(lo, h_hi);
  for (std::size_t i = 0; i < lo.size(); ++i) lo[i] -= trend[i];
  return lo;
}

// The lag of the largest correlation; `refine`: a parabola through the peak and its neighbours
// (for symmetric peaks; a causal response's one-sided peak is reported to the nearest sample).
TimeOffset peakOf(const std::vector<double>& r, int L, double dt, bool refine) {
  TimeOffset o;
  int best = -1;
  for (int i = 0; i < static_cast<int>(r.size()); ++i)
    if (!std::isnan(r[i]) && (best < 0 || r[i] > r[best])) best = i;
  o.correlation_at_zero = r[static_cast<std::size_t>(L)];
  if (best < 0) return o;
  double delta = 0.0, peak = r[best];
  if (refine && best > 0 && best + 1 < static_cast<int>(r.size()) && !std::isnan(r[best - 1]) &&
      !std::isnan(r[best + 1])) {
    const double den = r[best - 1] - 2 * r[best] + r[best + 1];
    if (den < 0) {
      delta = 0.5 * (r[best - 1] - r[best + 1]) / den;
      peak = r[best] - 0.25 * (r[best - 1] - r[best + 1]) * delta;
    }
  }
  o.lag_s = (best - L + delta) * dt;
  o.correlation = peak;
  o.at_search_limit = best == 0 || best + 1 == static_cast<int>(r.size());
  return o;
}

// Stage 1: autopilot logs put slow channels (ESC telemetry) on the gyro's clock with missing rows
// before and after their span. The longest run of rows where every channel used here is present,
// copied into `part`; false when that is the whole log or under 10 rows (then use the log as is).
bool longestCompleteRun(const LogData& d, LogData* part) {
  std::vector<const std::vector<double>*> used;
  for (const std::string& c : d.columns)
    if (c == "p" || c == "q" || c == "r" || c.rfind("w", 0) == 0 || c.rfind("u", 0) == 0 || c.rfind("thr", 0) == 0 ||
        c.rfind("duty", 0) == 0)
      used.push_back(&d.col(c));
  std::size_t best_a = 0, best_n = 0, a = 0;
  for (std::size_t k = 0; k <= d.rows; ++k) {
    bool ok = k < d.rows;
    for (std::size_t j = 0; ok && j < used.size(); ++j) ok = !std::isnan((*used[j])[k]);
    if (ok) continue;
    if (k - a > best_n) best_n = k - a, best_a = a;
    a = k + 1;
  }
  if (!(best_n < d.rows && best_n >= 10)) return false;
  part->columns = d.columns;
  part->rows = best_n;
  for (const auto& [name, v] : d.data)
    part->data[name].assign(v.begin() + static_cast<long>(best_a), v.begin() + static_cast<long>(best_a + best_n));
  return true;
}

// Stage 2: the uniform grid at the median step and the lag search half-width L in samples;
// false when the log is too short or irregular to search.
bool offsetGrid(const LogData& d, double max_lag_s, Grid* g, int* L) {
  const LogTiming tm = logTiming(d);
  if (!(tm.median_dt_s > 0) || d.rows < 10) return false;
  g->t0 = d.col("t").front();
  g->dt = tm.median_dt_s;
  g->n = static_cast<std::size_t>(std::floor(tm.duration_s / g->dt)) + 1;
  *L = std::max(1, static_cast<int>(std::lround(max_lag_s / g->dt)));
  return static_cast<int>(g->n) >= 4 * *L;
}

// Stage 3: motor input -> rotor speed, pooled over the rotors that have both; one offset per
// input family present.
void motorInputOffsets(const LogData& d, const Grid& g, int L, std::vector<TimeOffset>& out) {
  for (const char* fam : {"u", "thr", "duty", "wcmd"}) {
    std::vector<double> pooled(static_cast<std::size_t>(2 * L + 1), 0.0);
    int n = 0, last = 0;
    for (int i = 1; i <= kMaxRotors; ++i) {
      const std::vector<double> x = onGrid(d, fam + std::to_string(i), g);
      const std::vector<double> y = onGrid(d, "w" + std::to_string(i), g);
      if (x.empty() || y.empty()) continue;
      const std::vector<double> r = crossCorrelation(diff(x), diff(y), L);
      if (std::isnan(r[static_cast<std::size_t>(L)])) continue;  // a constant input
      for (std::size_t k = 0; k < r.size(); ++k) pooled[k] += std::isnan(r[k]) ? 0.0 : r[k];
      ++n;
      last = i;
    }
    if (n == 0) continue;
    for (double& v : pooled) v /= n;
    TimeOffset o = peakOf(pooled, L, g.dt, false);
    o.input = std::string(fam) + "1.." + fam + std::to_string(last);
    o.output = "w1..w" + std::to_string(last);
    o.samples = g.n - 1;
    out.push_back(o);
  }
}

// Stage 4a: the squared rotor speeds w_i^2 on the grid, for rotors 1..nr while present.
std::vector<std::vector<double>> squaredSpeeds(const LogData& d, const Grid& g, int nr) {
  std::vector<std::vector<double>> w2;
  for (int i = 1; i <= nr; ++i) {
    std::vector<double> w = onGrid(d, "w" + std::to_string(i), g);
    if (w.empty()) break;
    for (double& x : w) x *= x;
    w2.push_back(std::move(w));
  }
  return w2;
}

// Stage 4: torque proxies from the rotor speeds against the measured angular acceleration.
void torqueProxyOffsets(const LogData& d, const std::vector<Eigen::Vector3d>& r_B, const Grid& g, int L,
                        std::vector<TimeOffset>& out) {
  const int nr = static_cast<int>(r_B.size());
  const std::vector<std::vector<double>> w2 = squaredSpeeds(d, g, nr);
  if (nr == 0 || static_cast<int>(w2.size()) != nr) return;
  // Band 0.02 s .. 0.6 s moving-average windows: the low end removes sensor noise amplified by
  // the differentiation, the high end the slowly varying trim torque (centre-of-gravity offset,
  // rotor imbalance, both scaled by the collective) that the attitude loop balances and that
  // accelerates nothing; on the Crazyflie logs it raises the peak correlation from 0.2 to 0.8.
  const int h_lo = std::max(1, static_cast<int>(std::lround(0.01 / g.dt)));
  const int h_hi = std::max(h_lo + 1, static_cast<int>(std::lround(0.3 / g.dt)));
  const struct {
    const char* rate;
    const char* in;
    const char* out;
    int axis;
  } axes[] = {{"p", "roll torque proxy -sum y_i w_i^2", "dp/dt", 0},
              {"q", "pitch torque proxy sum x_i w_i^2", "dq/dt", 1}};
  for (const auto& a : axes) {
    const std::vector<double> rate = onGrid(d, a.rate, g);
    if (rate.empty()) continue;
    std::vector<double> tau(g.n, 0.0);
    for (int i = 0; i < nr; ++i) {
      // Thrust along -z_B at r_i: torque r x F = (-y T, x T, 0) (seed 000 eq. 1.7 mixing).
      const double arm = a.axis == 0 ? -r_B[static_cast<std::size_t>(i)].y() : r_B[static_cast<std::size_t>(i)].x();
      for (std::size_t k = 0; k < g.n; ++k) tau[k] += arm * w2[static_cast<std::size_t>(i)][k];
    }
    const std::vector<double> r =
        crossCorrelation(bandPass(tau, h_lo, h_hi), bandPass(centralRate(rate, g.dt), h_lo, h_hi), L);
    TimeOffset o = peakOf(r, L, g.dt, true);
    o.input = a.in;
    o.output = a.out;
    o.samples = g.n;
    out.push_back(o);
  }
}

}  // namespace

std::vector<TimeOffset> estimateTimeOffsets(const LogData& d, const std::vector<Eigen::Vector3d>& r_B,
                                            double max_lag_s) {
  std::vector<TimeOffset> out;
  {
    LogData part;
    if (longestCompleteRun(d, &part)) return estimateTimeOffsets(part, r_B, max_lag_s);
  }
  Grid g;
  int L = 0;
  if (!offsetGrid(d, max_lag_s, &g, &L)) return out;
  motorInputOffsets(d, g, L, out);
  torqueProxyOffsets(d, r_B, g, L, out);
  return out;
}

}  // namespace rb
