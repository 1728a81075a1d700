// Gap and noise-floor helpers of the diagnosis (context.hpp).
#include "context.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "rotorbench/physics/model.hpp"

namespace rb::diag::detail {


// Every `stride`-th row: the fits see the whole flight at a bounded cost.
LogData thin(const LogData& d, std::size_t stride) {
  if (stride <= 1) return d;
  LogData s = sliceRows(d, 0, 0);
  for (const auto& [name, v] : d.data) {
    std::vector<double>& o = s.data[name];
    for (std::size_t k = 0; k < v.size(); k += stride) o.push_back(v[k]);
  }
  s.rows = (d.rows + stride - 1) / stride;
  return s;
}

// The channels a candidate group is judged on.
std::vector<Channel> channelsOf(Needs n, const Prediction& sample, int n_rotors) {
  std::vector<Channel> out;
  if (n == Needs::AirframeAndMotor) {
    out = channelsOf(Needs::Airframe, sample, n_rotors);
    const std::vector<Channel> w = channelsOf(Needs::Motor, sample, n_rotors);
    out.insert(out.end(), w.begin(), w.end());
  } else if (n == Needs::Motor) {
    for (int i = 0; i < n_rotors; ++i) out.push_back(Channel::rotorSpeed(i));
  } else {
    // Equation error predicts the rate derivatives, output error the rates themselves.
    for (const Channel c : {Channel::rateDot(0), Channel::rateDot(1), Channel::rateDot(2), Channel::rate(0),
                            Channel::rate(1), Channel::rate(2), Channel::specificForce(0), Channel::specificForce(1),
                            Channel::specificForce(2)})
      if (sample.measured.count(c) && sample.predicted.count(c)) out.push_back(c);
  }
  return out;
}


namespace {

// Sensitivity of an equation-error channel to each rotor's logged speed and its rate of change
// at the flight's mean speeds: rotor i's thrust kT s_i w^2 along -z_B at r_i and drag torque
// kQ w^2 about z_B, through J^-1 for the angular accelerations and 1 / m for az; the
// rotor-acceleration torque spin_i J_r dw_i/dt when the model has it.
void speedGains(const Vehicle& v, const Channel& c, const std::vector<double>& w_mean, std::vector<double>* value,
                std::vector<double>* rate) {
  value->assign(w_mean.size(), 0.0);
  rate->assign(w_mean.size(), 0.0);
  const bool accel = c.quantity() == Quantity::BodyRateDot, force_z = c.quantity() == Quantity::SpecificForce && c.index() == 2;
  if (!accel && !force_z) return;
  const Eigen::Matrix3d J_inv = v.J_B_kg_m2.inverse();
  for (std::size_t i = 0; i < w_mean.size(); ++i) {
    const RotorGeometry& g = v.rotors[i];
    const double dT = 2.0 * v.prop.kT_N_s2 * g.thrust_scale * w_mean[i];
    if (force_z) {
      (*value)[i] = -dT / v.mass_kg;
      continue;
    }
    const Eigen::Vector3d dtau_B = g.r_B_m.cross(Eigen::Vector3d(0.0, 0.0, -dT)) +
                                   Eigen::Vector3d(0.0, 0.0, g.spin * 2.0 * v.prop.kQ_N_m_s2 * w_mean[i]);
    (*value)[i] = (J_inv * dtau_B)[c.index()];
    if (v.effects.on(Effect::RotorAccel))
      (*rate)[i] = (J_inv.col(2) * (g.spin * v.prop.rotor_inertia_kg_m2))[c.index()];
  }
}

}  // namespace

// Noise floor of an equation-error channel: the raw sensor's noise (high-order differences of
// the logged p, q, r or ax, ay, az) through the replay's local quadratic fit over N = W / h
// samples, and in quadrature the noise the logged rotor speeds carry into the prediction
// (scoring.hpp speedNoiseFloor). Value weights of a centred quadratic fit have sum of squares
// about 9 / (4 N); slope weights k / (h sum k^2) have 12 / (h^2 N (N^2 - 1)).
double equationErrorNoise(const LogData& raw, const Channel& c, double smoothing_s, const Vehicle& v) {
  // A rate derivative's noise comes from the logged rate it is differentiated from.
  const bool deriv = c.quantity() == Quantity::BodyRateDot;
  const std::string col = deriv ? Channel::rate(c.index()).name() : c.name();
  if (!raw.has(col) || !raw.has("t") || raw.rows < 16) return NAN;
  const std::vector<double>& t = raw.col("t");
  const double h = (t.back() - t.front()) / static_cast<double>(raw.rows - 1);
  const double n = std::max(3.0, smoothing_s / h);
  const double gain = deriv ? std::sqrt(12.0 / (h * h * n * (n * n - 1.0))) : std::sqrt(9.0 / (4.0 * n));
  const double sensor = noiseFloor(t, raw.col(col)) * gain;
  std::vector<StreamNoise> speed;
  std::vector<double> w_mean;
  for (int i = 0; i < v.n_rotors; ++i) {
    const std::string w = Channel::rotorSpeed(i).name();
    if (!raw.has(w)) return sensor;
    speed.push_back(streamNoise(t, raw.col(w)));
    double sum = 0.0;
    std::size_t k = 0;
    for (const double x : raw.col(w))
      if (std::isfinite(x)) sum += x, ++k;
    w_mean.push_back(k ? sum / static_cast<double>(k) : 0.0);
  }
  std::vector<double> value_gain, rate_gain;
  speedGains(v, c, w_mean, &value_gain, &rate_gain);
  const double input = speedNoiseFloor(value_gain, rate_gain, deriv ? 6.0 / 5.0 : 9.0 / 4.0, speed, smoothing_s);
  return std::isfinite(sensor) ? std::hypot(sensor, input) : sensor;
}

// Gap of one channel over several logs: samples pooled, noise floor RMS-averaged over the logs.
// `raws` (same order as ps) are the logs of equation-error predictions; empty for output error.
GapMetrics pooledGap(const std::vector<Prediction>& ps, const Channel& c, const std::vector<LogData>* raws,
                     double smoothing_s, const Vehicle* nominal) {
  if (raws && nominal) return pooledGap(ps, c, pooledEquationErrorNoise(*raws, c, smoothing_s, *nominal));
  double noise2 = 0.0;
  int logs = 0;
  for (const Prediction& pr : ps) {
    const auto im = pr.measured.find(c);
    if (im == pr.measured.end() || !pr.predicted.count(c)) continue;
    const double nf = noiseFloor(pr.t_s, im->second);
    if (std::isfinite(nf)) noise2 += nf * nf, ++logs;
  }
  return pooledGap(ps, c, logs ? std::sqrt(noise2 / logs) : 0.0);
}

GapMetrics pooledGap(const std::vector<Prediction>& ps, const Channel& c, double noise_floor) {
  std::vector<double> m, p;
  for (const Prediction& pr : ps) {
    const auto im = pr.measured.find(c);
    const auto ip = pr.predicted.find(c);
    if (im == pr.measured.end() || ip == pr.predicted.end()) continue;
    m.insert(m.end(), im->second.begin(), im->second.end());
    p.insert(p.end(), ip->second.begin(), ip->second.end());
  }
  return gapMetrics(m, p, noise_floor);
}

double pooledEquationErrorNoise(const std::vector<LogData>& raws, const Channel& c, double smoothing_s, const Vehicle& v) {
  double noise2 = 0.0;
  int logs = 0;
  for (const LogData& raw : raws) {
    const double nf = equationErrorNoise(raw, c, smoothing_s, v);
    if (std::isfinite(nf)) noise2 += nf * nf, ++logs;
  }
  return logs ? std::sqrt(noise2 / logs) : 0.0;
}

// The unit a channel's gap is counted in over logs (scoring.hpp channelUnit): the measured
// signal's standard deviation, at least three noise floors.
double signalUnit(const std::vector<Prediction>& ps, const Channel& c, double noise_floor) {
  return channelUnit(pooledGap(ps, c).rmse_mean, noise_floor);  // RMSE of predicting the mean = std
}

// Held-out cost of predictions over channels, weighted as closedShare.
double weightedMeanSquare(const std::vector<Prediction>& ps, const std::vector<Channel>& chans,
                          const std::map<Channel, double>& scale) {
  double s = 0.0;
  for (const Channel& c : chans) {
    const double r = pooledGap(ps, c).rmse;
    if (std::isfinite(r)) s += r * r / (scale.at(c) * scale.at(c));
  }
  return s;
}

ChannelGap channelGap(const Channel& c, const GapMetrics& before, const GapMetrics& after) {
  ChannelGap g;
  g.channel = c;
  g.before = before;
  g.after = after;
  const double reducible = before.rmse - before.noise_floor;
  g.closed_pct = reducible > 0.05 * before.rmse ? 100.0 * (before.rmse - after.rmse) / reducible : NAN;
  return g;
}

// The rotor speeds of a motor replay into the airframe replay's predictions. Only those: the
// motor replay also predicts the body channels (from its own, predicted rotor speeds), and an
// az from there in place of the equation-error az would credit a motor parameter with what is
// the thrust of the rotor speeds it got wrong.
void mergeRotorSpeeds(const std::vector<Prediction>& from, std::vector<Prediction>* to) {
  for (std::size_t i = 0; i < from.size() && i < to->size(); ++i) {
    for (const auto& [ch, v] : from[i].measured)
      if (ch.isRotorSpeed()) (*to)[i].measured[ch] = v;
    for (const auto& [ch, v] : from[i].predicted)
      if (ch.isRotorSpeed()) (*to)[i].predicted[ch] = v;
  }
}

double bic(double cost, std::size_t n, std::size_t k) {
  const double rss = std::max(2.0 * cost, 1e-300);
  return static_cast<double>(n) * std::log(rss / static_cast<double>(n)) + static_cast<double>(k) * std::log(static_cast<double>(n));
}

std::string fmt(const char* f, double x) {
  char b[64];
  std::snprintf(b, sizeof b, f, x);
  return b;
}

}  // namespace rb::diag::detail
