// How the diagnosis weighs evidence (diagnose/scoring.hpp).
#include "rotorbench/diagnose/scoring.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace rb::diag {

double noiseSquare(double noise_floor) { return std::isfinite(noise_floor) ? noise_floor * noise_floor : 0.0; }

bool aboveNoise(double rmse, double noise_floor, double share) {
  const double b2 = rmse * rmse, n2 = noiseSquare(noise_floor);
  return b2 - n2 > share * b2;
}

double channelUnit(double std_measured, double noise_floor) {
  const double floor3 = std::isfinite(noise_floor) ? 3.0 * noise_floor : 0.0;
  const double u = std::max(std::isfinite(std_measured) ? std_measured : 0.0, floor3);
  return u > 0.0 ? u : 1.0;
}

double closedShare(const std::vector<ChannelGap>& gaps, const std::map<Channel, double>& unit, double above_noise,
                   bool below_noise) {
  double closed = 0.0, reducible = 0.0;
  for (const ChannelGap& g : gaps) {
    const auto it = unit.find(g.channel);
    if (it == unit.end() || !std::isfinite(g.before.rmse) || !std::isfinite(g.after.rmse)) continue;
    const double w = 1.0 / (it->second * it->second);
    const double b2 = g.before.rmse * g.before.rmse, a2 = g.after.rmse * g.after.rmse;
    if (aboveNoise(g.before.rmse, g.before.noise_floor, above_noise)) {
      const double n2 = noiseSquare(g.before.noise_floor);
      closed += w * (b2 - (below_noise ? a2 : std::max(a2, n2)));
      reducible += w * (b2 - n2);
    } else {
      closed += w * std::min(0.0, b2 - a2);
    }
  }
  return reducible > 0.0 ? closed / reducible : NAN;
}

double speedNoiseFloor(const std::vector<double>& value_gain, const std::vector<double>& rate_gain,
                       double value_weights, const std::vector<StreamNoise>& speed, double smoothing_s) {
  double s2 = 0.0;
  for (std::size_t i = 0; i < speed.size(); ++i) {
    const StreamNoise& w = speed[i];
    if (!std::isfinite(w.sigma) || !(w.rate_Hz > 0.0)) continue;
    const double n = std::max(3.0, smoothing_s * w.rate_Hz), h = 1.0 / w.rate_Hz;
    const double g = i < value_gain.size() ? value_gain[i] : 0.0, gr = i < rate_gain.size() ? rate_gain[i] : 0.0;
    s2 += w.sigma * w.sigma * (g * g * value_weights / n + gr * gr * 12.0 / (h * h * n * (n * n - 1.0)));
  }
  return std::sqrt(s2);
}

AxisGroup axisGroupOf(const Channel& c) {
  switch (c.quantity()) {
    case Quantity::BodyRate:
    case Quantity::BodyRateDot:
    case Quantity::EulerAngle: return AxisGroup::Rotation;
    case Quantity::SpecificForce:
    case Quantity::DownVelocity: return AxisGroup::Translation;
    case Quantity::RotorSpeed: return AxisGroup::Motor;
  }
  return AxisGroup::Rotation;
}

const char* toString(AxisGroup g) {
  switch (g) {
    case AxisGroup::Rotation: return "rotation";
    case AxisGroup::Translation: return "translation";
    case AxisGroup::Motor: return "motor";
  }
  return "?";
}

std::vector<ChannelGap> gapsOfGroup(const std::vector<ChannelGap>& gaps, AxisGroup g) {
  std::vector<ChannelGap> out;
  for (const ChannelGap& x : gaps)
    if (axisGroupOf(x.channel) == g) out.push_back(x);
  return out;
}

GroupEvidence groupEvidence(const std::vector<ChannelGap>& gaps, const std::map<Channel, double>& unit,
                            double above_noise) {
  const AxisGroup groups[3] = {AxisGroup::Rotation, AxisGroup::Translation, AxisGroup::Motor};
  double capped[3], best_credit = NAN;
  GroupEvidence e;
  int best = -1;
  for (int k = 0; k < 3; ++k) {
    const std::vector<ChannelGap> group = gapsOfGroup(gaps, groups[k]);
    const double credit = closedShare(group, unit, above_noise, true);
    capped[k] = closedShare(group, unit, above_noise);
    if (std::isfinite(credit) && !(credit <= best_credit)) best_credit = credit, best = k;
  }
  if (best < 0) return e;
  e.best = groups[best];
  e.share = capped[best];
  e.rank = best_credit;
  for (int k = 0; k < 3; ++k)
    if (k != best && std::isfinite(capped[k])) e.rank += capped[k];
  return e;
}

std::optional<Channel> dominantChannel(const std::vector<ChannelGap>& nominal, double above_noise) {
  std::optional<Channel> best, best_any;
  double worst = -INFINITY, worst_any = -INFINITY;
  for (const ChannelGap& g : nominal) {
    const double r = g.before.rmse;
    if (!std::isfinite(r)) continue;
    const double n2 = noiseSquare(g.before.noise_floor);
    // A channel without a noise estimate is compared by its gap alone, against a unit floor.
    const double ratio = (r * r - n2) / (n2 > 0.0 ? n2 : 1.0);
    if (ratio > worst_any) worst_any = ratio, best_any = g.channel;
    if (aboveNoise(r, g.before.noise_floor, above_noise) && ratio > worst) worst = ratio, best = g.channel;
  }
  return best ? best : best_any;
}

EstimateKind judgeEstimate(const ParamSpec& spec, double value, double sigma, bool at_bound, double sigmas) {
  if (std::isinf(spec.reference)) return at_bound ? EstimateKind::AtBound : EstimateKind::Significant;
  const double ref = std::isnan(spec.reference) ? spec.nominal : spec.reference;
  // A bound at the value without the effect (a damping of zero) says the data want none of it.
  if (at_bound && spec.lower == 0.0 && std::fabs(value) <= 1e-12 * std::max(1.0, std::fabs(spec.upper)) && ref > 0.0)
    return EstimateKind::BeyondPhysical;
  if (at_bound) return std::fabs(value - ref) <= 1e-9 * std::max(1.0, std::fabs(ref)) + 1e-300 ? EstimateKind::WithinUncertainty
                                                                                              : EstimateKind::AtBound;
  return std::fabs(value - ref) > sigmas * sigma ? EstimateKind::Significant : EstimateKind::WithinUncertainty;
}

std::vector<Channel> harmedChannels(const std::vector<ChannelGap>& gaps, double tolerance, double above_noise) {
  std::vector<Channel> out;
  for (const ChannelGap& g : gaps)
    if (std::isfinite(g.before.rmse) && std::isfinite(g.after.rmse) && aboveNoise(g.after.rmse, g.before.noise_floor, above_noise) &&
        g.after.rmse > (1.0 + tolerance) * g.before.rmse)
      out.push_back(g.channel);
  return out;
}

namespace {

// RMS over the held-out logs of (fitted - nominal) prediction of one channel.
double rmsChange(const std::vector<Prediction>& nominal, const std::vector<Prediction>& fitted, const Channel& c) {
  double s = 0.0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < nominal.size() && i < fitted.size(); ++i) {
    const auto a = nominal[i].predicted.find(c), b = fitted[i].predicted.find(c);
    if (a == nominal[i].predicted.end() || b == fitted[i].predicted.end()) continue;
    for (std::size_t k = 0; k < a->second.size() && k < b->second.size(); ++k) {
      const double d = b->second[k] - a->second[k];
      if (std::isfinite(d)) s += d * d, ++n;
    }
  }
  return n ? std::sqrt(s / static_cast<double>(n)) : 0.0;
}

// Mean and RMS about zero of a measured channel over the logs (finite rows).
struct Moments {
  double mean = 0.0, rms = 0.0;
};
Moments measuredMoments(const std::vector<Prediction>& ps, const Channel& c) {
  double s = 0.0, s2 = 0.0;
  std::size_t n = 0;
  for (const Prediction& p : ps) {
    const auto m = p.measured.find(c);
    if (m == p.measured.end()) continue;
    for (const double x : m->second)
      if (std::isfinite(x)) s += x, s2 += x * x, ++n;
  }
  if (n == 0) return {};
  return {s / static_cast<double>(n), std::sqrt(s2 / static_cast<double>(n))};
}

}  // namespace

void removeHorizontalAccelBias(Prediction* p) {
  for (const Channel c : {Channel::specificForce(0), Channel::specificForce(1)}) {
    const auto m = p->measured.find(c);
    const auto q = p->predicted.find(c);
    if (m == p->measured.end() || q == p->predicted.end()) continue;
    double s = 0.0;
    std::size_t n = 0;
    for (std::size_t k = 0; k < m->second.size() && k < q->second.size(); ++k) {
      const double d = m->second[k] - q->second[k];
      if (std::isfinite(d)) s += d, ++n;
    }
    if (n == 0) continue;
    const double bias = s / static_cast<double>(n);
    for (double& x : q->second) x += bias;
  }
}

EffectSize effectSize(const std::vector<Prediction>& nominal, const std::vector<Prediction>& fitted,
                      const double inertia_diag_kg_m2[3], double mass_kg, double rate_rms_rad_s,
                      double speed_rms_m_s) {
  EffectSize e;
  double f2 = 0.0;
  for (int a = 0; a < 3; ++a) {
    e.torque_N_m[a] = inertia_diag_kg_m2[a] * rmsChange(nominal, fitted, Channel::rateDot(a));
    e.force_N[a] = mass_kg * rmsChange(nominal, fitted, Channel::specificForce(a));
    f2 += e.force_N[a] * e.force_N[a];
    const double flight = inertia_diag_kg_m2[a] * measuredMoments(nominal, Channel::rateDot(a)).rms;
    if (flight > 0.0) e.relative_pct = std::max(e.relative_pct, 100.0 * e.torque_N_m[a] / flight);
    // Output error predicts the rates, not their derivatives: there the change of the rates in
    // percent of their RMS stands for the change of the torque.
    const double rate = measuredMoments(nominal, Channel::rate(a)).rms;
    if (flight == 0.0 && rate > 0.0)
      e.relative_pct = std::max(e.relative_pct, 100.0 * rmsChange(nominal, fitted, Channel::rate(a)) / rate);
  }
  constexpr double g_m_s2 = 9.80665;
  e.force_pct_of_weight = mass_kg > 0.0 ? 100.0 * std::sqrt(f2) / (mass_kg * g_m_s2) : 0.0;
  for (int i = 0; i < 8; ++i) {
    const double mean = measuredMoments(nominal, Channel::rotorSpeed(i)).mean;
    if (std::fabs(mean) > 0.0) e.speed_pct = std::max(e.speed_pct, 100.0 * rmsChange(nominal, fitted, Channel::rotorSpeed(i)) / std::fabs(mean));
  }
  e.relative_pct = std::max({e.relative_pct, e.force_pct_of_weight, e.speed_pct});
  e.rate_rms_rad_s = rate_rms_rad_s;
  e.speed_rms_m_s = speed_rms_m_s;
  return e;
}

std::string EffectSize::text() const {
  std::string s;
  char b[160];
  static const char* axes[3] = {"x", "y", "z"};
  const double t_max = std::max({torque_N_m[0], torque_N_m[1], torque_N_m[2]});
  for (int a = 0; a < 3; ++a)
    if (torque_N_m[a] > 0.0 && torque_N_m[a] >= 0.1 * t_max) {
      std::snprintf(b, sizeof b, "%s%.3g N m about %s", s.empty() ? "" : ", ", torque_N_m[a], axes[a]);
      s += b;
    }
  if (!s.empty()) {
    std::snprintf(b, sizeof b, " RMS at %.2g rad/s RMS body rate", rate_rms_rad_s);
    s += b;
  }
  const double f = std::sqrt(force_N[0] * force_N[0] + force_N[1] * force_N[1] + force_N[2] * force_N[2]);
  if (f > 0.0) {
    std::snprintf(b, sizeof b, "%s%.3g N RMS (%.2g %% of the weight) at %.2g m/s RMS speed", s.empty() ? "" : "; ", f,
                  force_pct_of_weight, speed_rms_m_s);
    s += b;
  }
  return s.empty() ? "no change of the predicted torques or forces" : s;
}

}  // namespace rb::diag
