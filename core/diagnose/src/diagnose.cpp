// The sim-to-real gap diagnosis (diagnose/diagnose.hpp).
#include "rotorbench/diagnose/diagnose.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>

#include "rotorbench/diagnose/candidates.hpp"
#include "rotorbench/diagnose/fit.hpp"
#include "rotorbench/diagnose/metrics.hpp"
#include "rotorbench/diagnose/replay.hpp"
#include "rotorbench/diagnose/scoring.hpp"
#include "rotorbench/io/input_error.hpp"
#include "rotorbench/io/log_import.hpp"
#include "rotorbench/io/vehicle_file.hpp"
#include "rotorbench/logs/channel_map.hpp"
#include "rotorbench/physics/model.hpp"

namespace rb::diag {

LogData sliceRows(const LogData& d, std::size_t first, std::size_t last) {
  LogData s;
  s.file = d.file;
  s.meta = d.meta;
  s.columns = d.columns;
  s.ignored_columns = d.ignored_columns;
  last = std::min(last, d.rows);
  first = std::min(first, last);
  for (const auto& [name, v] : d.data)
    s.data[name] = std::vector<double>(v.begin() + static_cast<long>(first), v.begin() + static_cast<long>(last));
  s.rows = last - first;
  return s;
}

namespace {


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
GapMetrics pooledGap(const std::vector<Prediction>& ps, const Channel& c, const std::vector<LogData>* raws = nullptr,
                     double smoothing_s = 0.0, const Vehicle* nominal = nullptr) {
  std::vector<double> m, p;
  double noise2 = 0.0;
  int logs = 0;
  for (std::size_t i = 0; i < ps.size(); ++i) {
    const Prediction& pr = ps[i];
    const auto im = pr.measured.find(c);
    const auto ip = pr.predicted.find(c);
    if (im == pr.measured.end() || ip == pr.predicted.end()) continue;
    m.insert(m.end(), im->second.begin(), im->second.end());
    p.insert(p.end(), ip->second.begin(), ip->second.end());
    const double nf = raws && nominal ? equationErrorNoise((*raws)[i], c, smoothing_s, *nominal) : noiseFloor(pr.t_s, im->second);
    if (std::isfinite(nf)) noise2 += nf * nf, ++logs;
  }
  return gapMetrics(m, p, logs ? std::sqrt(noise2 / logs) : 0.0);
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

// The channels of `from` added to `to`, log by log (the rotor speeds of an output-error replay
// beside the body channels of an equation-error one; both are on the logs' rows).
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

// Replays of a set of logs, prepared once for a vehicle's rotor count.
struct EqSet {
  std::vector<std::unique_ptr<EquationErrorReplay>> replays;
  EqSet(const std::vector<LogData>& logs, int n_rotors, double smoothing_s) {
    EquationErrorOptions o;
    o.smoothing_s = smoothing_s;
    for (const LogData& d : logs) replays.push_back(std::make_unique<EquationErrorReplay>(d, n_rotors, o));
  }
  bool evaluate(const Vehicle& v, std::vector<Prediction>* out) {
    Model m;
    if (!m.init(v).empty() || !validate(v).empty()) return false;
    out->resize(replays.size());
    for (std::size_t i = 0; i < replays.size(); ++i) {
      replays[i]->evaluate(m, &(*out)[i]);
      removeHorizontalAccelBias(&(*out)[i]);
    }
    return true;
  }
};

struct Context {
  const Vehicle& nominal;
  const DiagnoseOptions& o;
  std::vector<LogData> train_fit;  // thinned
  const std::vector<LogData>& holdout;
  int n_rotors;
  EqSet train_eq, hold_eq;
  std::vector<Prediction> train_nominal, hold_nominal;
  // Per channel, the fits' residual unit: the channel's noise floor, so that a fit is weighted
  // least squares by the measurement noise (a 0.05 m/s^2 body-drag force in az counts as what
  // it is against the accelerometer's noise, not against the 9.8 m/s^2 of gravity).
  std::map<Channel, double> fit_sigma;
  std::map<Channel, double> scale;  // per channel: the unit its gap is counted in (signalUnit)
  std::optional<Channel> dominant;  // none only if no channel could be compared
  double rate_rms = 0.0, speed_rms = 0.0;  // of the held-out flights: the conditions effect sizes hold at
  // The airframe's candidates are fitted and judged in output error (multiple shooting) rather
  // than equation error: the log is too slow for its differentiated rates (see chooseReplay).
  bool output_mode = false;

  // Gap of held-out predictions on one channel, with the noise floor of the replay that made it.
  GapMetrics gap(const std::vector<Prediction>& ps, const Channel& c) const {
    const bool eq = !output_mode && !c.isRotorSpeed();
    return pooledGap(ps, c, eq ? &holdout : nullptr, o.smoothing_s, &nominal);
  }

  // Output error of a vehicle on the training or held-out logs, driven by the measured speeds.
  bool outputPredict(const Vehicle& v, bool on_holdout, double time_offset_s, std::vector<Prediction>* out) const {
    Model m;
    if (!m.init(v).empty() || !validate(v).empty()) return false;
    OutputErrorOptions oe;
    oe.window_s = o.window_s;
    oe.time_offset_s = time_offset_s;
    out->clear();
    try {
      for (const LogData& d : on_holdout ? holdout : train_fit) {
        out->push_back(outputError(v, d, oe));
        removeHorizontalAccelBias(&out->back());
      }
    } catch (const InputError&) {
      return false;
    }
    return true;
  }
  Context(const Vehicle& v, const DiagnoseOptions& opt, std::vector<LogData> tf, const std::vector<LogData>& h)
      : nominal(v), o(opt), train_fit(std::move(tf)), holdout(h), n_rotors(v.n_rotors),
        train_eq(train_fit, v.n_rotors, opt.smoothing_s), hold_eq(h, v.n_rotors, opt.smoothing_s) {}

  // A channel's unit (signalUnit, from the training predictions) and, where its noise floor is
  // known, its fit weight: each channel counts against its own measurement noise.
  void weigh(const Channel& c, const std::vector<Prediction>& train, double noise_floor) {
    scale[c] = signalUnit(train, c, noise_floor);
    if (std::isfinite(noise_floor) && noise_floor > 1e-6 * scale[c]) fit_sigma[c] = noise_floor;
  }

  // Whether the logs can feed a motor replay (inputs and rotor speeds), tried once.
  std::optional<bool> motor_ok;
  bool motorReplayable() {
    if (!motor_ok) {
      Candidate plain;
      plain.needs = Needs::Motor;
      plain.apply = [](const double*, Vehicle*) {};
      std::vector<Prediction> p;
      motor_ok = predict(plain, {}, false, &p);
    }
    return *motor_ok;
  }

  void say(const std::string& s) const {
    if (o.progress) o.progress(s);
  }

  // Normalised residuals of predictions on `channels`, appended.
  void residuals(const std::vector<Prediction>& ps, const std::vector<Channel>& channels,
                 std::vector<double>* r) const {
    for (const Prediction& p : ps)
      for (const Channel& c : channels) {
        const auto im = p.measured.find(c);
        const auto ip = p.predicted.find(c);
        if (im == p.measured.end() || ip == p.predicted.end()) continue;
        const auto f = fit_sigma.find(c);
        const double s = f != fit_sigma.end() ? f->second : scale.at(c);
        for (std::size_t k = 0; k < im->second.size(); ++k) r->push_back((ip->second[k] - im->second[k]) / s);
      }
  }

  // The normalised training residuals of candidate c (which must outlive the function).
  ResidualFn trainingResiduals(const Candidate& c, const std::vector<Channel>& channels) {
    return [this, &c, channels](const std::vector<double>& value, std::vector<double>* r) {
      std::vector<Prediction> ps;
      if (!predict(c, value, false, &ps)) return false;
      r->clear();
      residuals(ps, channels, r);
      return true;
    };
  }

  // Predictions of a candidate's vehicle on a set of logs (by the replay its group needs).
  bool predict(const Candidate& c, const std::vector<double>& value, bool on_holdout, std::vector<Prediction>* out) {
    if (c.needs == Needs::AirframeAndMotor) {
      Candidate part = c;
      part.needs = Needs::Motor;
      std::vector<Prediction> motor;
      if (!predict(part, value, on_holdout, &motor)) return false;
      part.needs = Needs::Airframe;
      if (!predict(part, value, on_holdout, out)) return false;
      mergeRotorSpeeds(motor, out);
      return true;
    }
    Vehicle v = nominal;
    c.apply(value.data(), &v);
    if (c.needs == Needs::Motor) {
      Model m;
      if (!m.init(v).empty()) return false;
      OutputErrorOptions oe;
      oe.window_s = o.window_s;
      oe.drive = Drive::Inputs;
      const std::vector<LogData>& logs = on_holdout ? holdout : train_fit;
      out->clear();
      try {
        for (const LogData& d : logs) out->push_back(outputError(v, d, oe));
      } catch (const InputError&) {
        return false;
      }
      return true;
    }
    if (output_mode) {
      // A latency shifts the drive; the sensor's filter is the vehicle's own (the replay applies it).
      if (c.needs == Needs::Timing) return outputPredict(nominal, on_holdout, v.effects.sensor_latency_s, out);
      return outputPredict(v, on_holdout, 0.0, out);
    }
    if (c.needs == Needs::Timing) {
      // The prepared replays re-interpolate the rotor speeds in O(rows); back to 0 afterwards.
      EqSet& set = on_holdout ? hold_eq : train_eq;
      for (const std::unique_ptr<EquationErrorReplay>& r : set.replays) r->setTimeOffset(v.effects.sensor_latency_s);
      const bool ok = set.evaluate(nominal, out);
      for (const std::unique_ptr<EquationErrorReplay>& r : set.replays) r->setTimeOffset(0.0);
      return ok;
    }
    return (on_holdout ? hold_eq : train_eq).evaluate(v, out);
  }
};

double bic(double cost, std::size_t n, std::size_t k) {
  const double rss = std::max(2.0 * cost, 1e-300);
  return static_cast<double>(n) * std::log(rss / static_cast<double>(n)) + static_cast<double>(k) * std::log(static_cast<double>(n));
}

std::string fmt(const char* f, double x) {
  char b[64];
  std::snprintf(b, sizeof b, f, x);
  return b;
}

// --- one candidate: fit on training data, judge on held-out data ---

// Stage 1: the nominal predictions of the candidate's own replay (for Motor: output error, whose
// channels also get their signal scales here; otherwise the shared equation-error ones). False,
// with the verdict set, if the logs cannot feed a motor replay.
bool candidateNominal(Context& ctx, const Candidate& c, const std::vector<Channel>& chans,
                      std::vector<Prediction>* nominal_train, std::vector<Prediction>* nominal_hold,
                      CandidateResult* cr) {
  const std::vector<double> x0 = nominalValues(c);
  if (c.needs == Needs::Motor) {
    Candidate plain = c;
    plain.apply = [](const double*, Vehicle*) {};
    if (!ctx.predict(plain, x0, false, nominal_train) || !ctx.predict(plain, x0, true, nominal_hold)) {
      cr->verdict = Verdict::NotIdentifiable;
      cr->reason = "the logs lack the inputs or rotor speeds a motor replay needs; " + c.experiment;
      return false;
    }
    // Rotor speeds weigh in the fits against their own noise, as the body channels do, so that
    // a candidate fitted on both replays weighs each by its measurement noise.
    for (const Channel& ch : chans) ctx.weigh(ch, *nominal_train, pooledGap(*nominal_train, ch).noise_floor);
  } else if (c.needs == Needs::AirframeAndMotor) {
    Candidate motor = c;
    motor.needs = Needs::Motor;
    if (!candidateNominal(ctx, motor, channelsOf(Needs::Motor, Prediction{}, ctx.n_rotors), nominal_train, nominal_hold, cr))
      return false;
    std::vector<Prediction> train = ctx.train_nominal, hold = ctx.hold_nominal;
    mergeRotorSpeeds(*nominal_train, &train);
    mergeRotorSpeeds(*nominal_hold, &hold);
    *nominal_train = std::move(train);
    *nominal_hold = std::move(hold);
  } else {
    *nominal_hold = ctx.hold_nominal;
  }
  return true;
}

// Stage 2: the training cost without the candidate. A switch-only candidate has nothing to fit,
// so its "nominal" cost is already the cost with the switch on; the nominal model's own training
// cost is the one to compare with.
double costWithout(const Context& ctx, const Candidate& c, const std::vector<Channel>& chans,
                   const std::vector<Prediction>& nominal_train, const FitOutcome& fit) {
  double cost_off = fit.cost_nominal;
  if (c.params.empty()) {
    std::vector<double> r;
    ctx.residuals(c.needs == Needs::Motor || c.needs == Needs::AirframeAndMotor ? nominal_train : ctx.train_nominal, chans, &r);
    cost_off = 0.0;
    for (const double x : r)
      if (std::isfinite(x)) cost_off += 0.5 * x * x;
  }
  return cost_off;
}

// What the parameter estimates say about the fit as a whole.
struct EstimateSummary {
  bool significant;        // some parameter moved more than 3 sigma from its reference (scoring.hpp)
  std::string at_bound;    // "name = value" of the parameters stopped at a bound ("" if none)
  std::string beyond;      // "name" of the parameters pinned at zero below the preset's value
  double worst_rel_sigma;  // the largest sigma relative to its parameter's scale
};

// Stage 3: the fitted parameters with their 95 % intervals, and the pairs correlated beyond 0.9.
EstimateSummary recordEstimates(const Candidate& c, const FitOutcome& fit, double sigmas, CandidateResult* cr) {
  EstimateSummary e{c.params.empty(), "", "", 0.0};
  for (std::size_t i = 0; i < c.params.size(); ++i) {
    const ParamSpec& s = c.params[i];
    ParamEstimate pe;
    pe.name = s.name;
    pe.unit = s.unit;
    pe.nominal = s.nominal;
    pe.value = fit.value[i];
    pe.sigma = fit.sigma[i];
    pe.ci_lo = pe.value - 1.96 * pe.sigma;
    pe.ci_hi = pe.value + 1.96 * pe.sigma;
    pe.lower = s.lower;
    pe.upper = s.upper;
    pe.at_bound = fit.at_bound[i];
    const EstimateKind k = judgeEstimate(s, pe.value, pe.sigma, pe.at_bound, sigmas);
    if (k == EstimateKind::Significant) e.significant = true;
    if (k == EstimateKind::BeyondPhysical) e.beyond += (e.beyond.empty() ? "" : ", ") + s.name;
    if (k == EstimateKind::AtBound) e.at_bound += (e.at_bound.empty() ? "" : ", ") + s.name + " = " + fmt("%.4g", pe.value);
    // Searched in ratio, a parameter's sigma is compared with its step in value, nominal times scale.
    e.worst_rel_sigma = std::max(e.worst_rel_sigma, pe.sigma / (s.log ? s.scale * std::fabs(s.nominal) : s.scale));
    cr->params.push_back(pe);
    for (std::size_t j = 0; j < i; ++j)
      if (std::fabs(fit.correlation(static_cast<long>(i), static_cast<long>(j))) > 0.9)
        cr->correlated.push_back(c.params[j].name + " ~ " + s.name + " (rho " +
                                 fmt("%.2f", fit.correlation(static_cast<long>(i), static_cast<long>(j))) + ")");
  }
  return e;
}

// Stage 4: held out, nominal against fitted: the gap per channel, the share of the gap above the
// noise floor closed, and the reduction on the dominant channel (w1 for the motor's). False,
// with the verdict set, if the fitted model cannot replay the held-out logs.
bool judgeHeldout(Context& ctx, const Candidate& c, const std::vector<Channel>& chans,
                  const std::vector<Prediction>& nominal_hold, const FitOutcome& fit, CandidateResult* cr) {
  std::vector<Prediction> fitted_hold;
  if (!ctx.predict(c, fit.value, true, &fitted_hold)) {
    cr->verdict = Verdict::NotSupported;
    cr->reason = "the fitted model cannot replay the held-out logs";
    return false;
  }
  for (const Channel& ch : chans) {
    const ChannelGap g = channelGap(ch, ctx.gap(nominal_hold, ch), ctx.gap(fitted_hold, ch));
    cr->heldout.push_back(g);
  }
  const Thresholds& th = ctx.o.thresholds;
  // The share closed in the axis group where the candidate does most (scoring.hpp AxisGroup):
  // rotation, translation and motor channels are independent evidence, and a channel that no
  // candidate can predict (hover vibration in ax) must not dilute an inertia's rotation share.
  double share = NAN, rank = NAN;
  std::optional<AxisGroup> best_group;
  for (const AxisGroup g : {AxisGroup::Rotation, AxisGroup::Translation, AxisGroup::Motor}) {
    const std::vector<ChannelGap> group = gapsOfGroup(cr->heldout, g);
    const double r = closedShare(group, ctx.scale, th.above_noise, true);
    if (std::isfinite(r) && !(r <= rank)) rank = r, share = closedShare(group, ctx.scale, th.above_noise), best_group = g;
  }
  cr->heldout_closed_pct = 100.0 * share;
  cr->heldout_rank_pct = 100.0 * rank;
  cr->harmed = harmedChannels(cr->heldout, th.harm, th.above_noise);
  const double J[3] = {ctx.nominal.J_B_kg_m2(0, 0), ctx.nominal.J_B_kg_m2(1, 1), ctx.nominal.J_B_kg_m2(2, 2)};
  const EffectSize size = effectSize(nominal_hold, fitted_hold, J, ctx.nominal.mass_kg, ctx.rate_rms, ctx.speed_rms);
  cr->effect_pct = c.needs == Needs::Motor ? size.speed_pct : size.relative_pct;
  if (c.needs != Needs::Motor) cr->effect_size = size.text();
  // The reduction is reported on the dominant channel of that group (gap over noise).
  const std::optional<Channel> dom = c.needs == Needs::Motor ? std::optional<Channel>(Channel::rotorSpeed(0))
                                     : best_group ? dominantChannel(gapsOfGroup(cr->heldout, *best_group), th.above_noise)
                                                  : ctx.dominant;
  const ChannelGap* d = nullptr;
  for (const ChannelGap& g : cr->heldout)
    if (dom && g.channel == *dom) d = &g;
  if (!d && !cr->heldout.empty()) d = &cr->heldout[0];
  if (d) cr->heldout_reduction_pct = 100.0 * (d->before.rmse - d->after.rmse) / d->before.rmse;
  return true;
}

std::string channelNames(const std::vector<Channel>& cs) {
  std::string names;
  for (const Channel& c : cs) names += (names.empty() ? "" : ", ") + c.name();
  return names;
}

// Stage 5: the verdict and its reason. Not identifiable: parameters undetermined (ill
// conditioned, or a sigma over ten scales) or a switch that changes nothing; supported: closes
// at least 15 % of the held-out gap above the noise floor with a significant change.
void judge(const Candidate& c, const FitOutcome& fit, double cost_off, const EstimateSummary& e, const Thresholds& th,
           CandidateResult* cr) {
  // How much the candidate moves the prediction at all (identifiability of a switch or a fit
  // that stayed at nominal): training cost change relative to the residual count.
  const double moved = std::fabs(cost_off - fit.cost) / std::max<double>(1.0, static_cast<double>(fit.residuals));
  // The reduction that counts: the share of the whole held-out gap above the noise floor, over
  // all the channels the candidate is judged on (a kT error shows in pdot, qdot and az; an arm
  // length error in pdot and qdot only; an inertia error in one axis).
  const double closed = std::isfinite(cr->heldout_closed_pct) ? cr->heldout_closed_pct / 100.0 : 0.0;
  const bool conditioned = std::isfinite(fit.condition) && fit.condition < 1e12;
  if (!c.params.empty() && (!conditioned || e.worst_rel_sigma > 10.0)) {
    cr->verdict = Verdict::NotIdentifiable;
    cr->reason = "its parameters are not determined by this log (condition " + fmt("%.2g", fit.condition) +
                 "); " + c.experiment;
  } else if (c.params.empty() && moved < 1e-6) {
    cr->verdict = Verdict::NotIdentifiable;
    cr->reason = "switching it on changes nothing in this log; " + c.experiment;
  } else if (!e.beyond.empty()) {
    cr->verdict = Verdict::NotSupported;
    cr->reason = "closes " + fmt("%.0f", 100.0 * closed) + " % of the held-out gap above the noise floor, but only with " +
                 e.beyond + " at zero, below the preset's value: the data want less than none of it, so another effect is at work";
  } else if (!std::isfinite(cr->heldout_closed_pct)) {
    cr->verdict = Verdict::NotSupported;
    cr->reason = "the held-out gap is at the noise floor: nothing to explain";
  } else if (closed >= th.supported_share && (e.significant || !e.at_bound.empty()) &&
             cr->effect_pct < (c.needs == Needs::Motor ? th.min_speed_pct : th.min_effect_pct)) {
    // Real but small: below what the preset's own measurements are good to.
    cr->verdict = Verdict::NotSupported;
    cr->reason = "closes " + fmt("%.0f", 100.0 * closed) + " % of the held-out gap above the noise floor, but it is small: " +
                 fmt("%.2g", cr->effect_pct) +
                 (c.needs == Needs::Motor ? " % of the rotor speeds (below " + fmt("%.2g", th.min_speed_pct)
                                          : " % of the flight's torque or of the weight (below " + fmt("%.2g", th.min_effect_pct)) +
                 " %)";
  } else if (closed >= th.supported_share && (e.significant || !e.at_bound.empty()) && !cr->harmed.empty()) {
    // The right effect brings every channel it acts on closer; one that helps some channels and
    // makes another with a real gap of its own worse is a compromise between unlike errors (a
    // common motor scale fitted to motors that differ from each other, a yaw-torque change that
    // the rotor speeds want and the yaw rate does not).
    cr->verdict = Verdict::NotSupported;
    cr->reason = "closes " + fmt("%.0f", 100.0 * closed) + " % of the held-out gap above the noise floor, but makes " +
                 channelNames(cr->harmed) + " worse: the channels disagree on the change, so it is not this effect";
  } else if (closed >= th.supported_share && (e.significant || !e.at_bound.empty())) {
    cr->verdict = Verdict::Supported;
    cr->reason = "closes " + fmt("%.0f", 100.0 * closed) + " % of the held-out gap above the noise floor";
  } else {
    cr->verdict = Verdict::NotSupported;
    cr->reason = "closes " + fmt("%.0f", 100.0 * closed) + " % of the held-out gap above the noise floor" +
                 (e.significant || !e.at_bound.empty() ? "" : "; the fitted change is within its own uncertainty");
  }
  // A bound is not an uncertainty: there the data want more than the library allows.
  if (!e.at_bound.empty() && cr->verdict != Verdict::NotIdentifiable)
    cr->reason += "; fitted at its bound (" + e.at_bound + "): the data want more than the library allows";
  if (!cr->harmed.empty() && cr->reason.find(" worse") == std::string::npos)
    cr->reason += "; makes " + channelNames(cr->harmed) + " worse";
}

// One candidate through the stages above: nominal replays, fit on training data, estimates,
// held-out gaps, verdict.
CandidateResult evaluateCandidate(Context& ctx, const Candidate& candidate) {
  // Without a motor replay, a candidate of both replays is judged on the airframe alone.
  Candidate airframe_only;
  if (candidate.needs == Needs::AirframeAndMotor && !ctx.motorReplayable()) {
    airframe_only = candidate;
    airframe_only.needs = Needs::Airframe;
  }
  const Candidate& c = airframe_only.apply ? airframe_only : candidate;
  CandidateResult cr;
  cr.name = c.name;
  cr.description = c.description;
  const std::vector<Channel> chans = channelsOf(c.needs, ctx.hold_nominal.empty() ? Prediction{} : ctx.hold_nominal[0], ctx.n_rotors);
  std::vector<Prediction> nominal_train, nominal_hold;
  if (!candidateNominal(ctx, c, chans, &nominal_train, &nominal_hold, &cr)) return cr;
  const ResidualFn f = ctx.trainingResiduals(c, chans);
  FitOptions fo;
  fo.max_iterations = 15;
  fo.reweight_passes = 1;
  const FitOutcome fit = fitParameters(c.params, f, fo);
  if (!fit.ok) {
    cr.verdict = Verdict::NotIdentifiable;
    cr.reason = "fit failed: " + fit.message;
    return cr;
  }
  const double cost_off = costWithout(ctx, c, chans, nominal_train, fit);
  cr.train_cost_before = cost_off;
  cr.train_cost_after = fit.cost;
  cr.bic = bic(fit.cost, fit.residuals, c.params.size());
  const EstimateSummary e = recordEstimates(c, fit, ctx.o.thresholds.sigmas, &cr);
  if (!judgeHeldout(ctx, c, chans, nominal_hold, fit, &cr)) return cr;
  judge(c, fit, cost_off, e, ctx.o.thresholds, &cr);
  return cr;
}

// --- the diagnosis: where the gap is, which candidate explains it, how far ---

// RMS over the logs of the norm of the columns `cols` (finite rows only): the body rate of
// p, q, r, the speed of vx, vy, vz; 0 if a log lacks them.
double rmsNorm(const std::vector<LogData>& logs, const char* const cols[3]) {
  double s = 0.0;
  std::size_t n = 0;
  for (const LogData& d : logs) {
    if (!d.has(cols[0]) || !d.has(cols[1]) || !d.has(cols[2])) continue;
    for (std::size_t k = 0; k < d.rows; ++k) {
      const double x = d.col(cols[0])[k], y = d.col(cols[1])[k], z = d.col(cols[2])[k];
      if (std::isfinite(x) && std::isfinite(y) && std::isfinite(z)) s += x * x + y * y + z * z, ++n;
    }
  }
  return n ? std::sqrt(s / static_cast<double>(n)) : 0.0;
}

// The row stride that keeps the fits' training rows within max_fit_rows.
std::size_t fitStride(const LogSet& data, const DiagnoseOptions& o) {
  std::size_t train_rows = 0;
  for (const LogData& d : data.train) train_rows += d.rows;
  return std::max<std::size_t>(1, (train_rows + o.max_fit_rows - 1) / o.max_fit_rows);
}

// 3. Where, equation error: the nominal held-out gap per airframe channel; sets each channel's
// normalisation and fit weight and the dominant channel.
void nominalEquationGap(Context& ctx, const LogSet& data, DiagnosisResult* res) {
  for (const Channel& c : channelsOf(Needs::Airframe, ctx.hold_nominal[0], ctx.n_rotors)) {
    const GapMetrics g = pooledGap(ctx.hold_nominal, c, &data.holdout, ctx.o.smoothing_s, &ctx.nominal);
    res->nominal.push_back(channelGap(c, g, g));
    ctx.weigh(c, ctx.train_nominal, g.noise_floor);
  }
  ctx.dominant = dominantChannel(res->nominal, ctx.o.thresholds.above_noise);
  res->dominant_channel = ctx.dominant;
}

// 3. Where, output error: the nominal held-out gap of the rates, attitude and climb rate
// simulated over windows, for the channels the held-out logs have.
void nominalOutputGap(const Context& ctx, const LogSet& data, DiagnosisResult* res) {
  OutputErrorOptions oe;
  oe.window_s = ctx.o.window_s;
  std::vector<Prediction> oe_hold;
  for (const LogData& d : data.holdout) oe_hold.push_back(outputError(ctx.nominal, d, oe));
  for (const Channel c : {Channel::rate(0), Channel::rate(1), Channel::rate(2), Channel::angle(0), Channel::angle(1),
                          Channel::angle(2), Channel::downVelocity()}) {
    bool any = false;
    for (const Prediction& p : oe_hold) any = any || (p.measured.count(c) && p.predicted.count(c));
    if (!any) continue;
    const GapMetrics g = pooledGap(oe_hold, c);
    res->nominal.push_back(channelGap(c, g, g));
  }
}

// Which replay decides. Equation error differentiates the logged rates; on a slow log (100 Hz,
// say) that derivative's noise floor can exceed the whole equation-error gap while the rates
// themselves, integrated over the output-error windows, stand many noise floors off the model.
// Then the airframe's candidates are fitted and judged in output error: the training and
// held-out predictions, the channels' units and fit weights, and the dominant channel become the
// output-error ones (p, q, r and the specific force), and the method says so.
void chooseReplay(Context& ctx, DiagnosisResult* res) {
  const double above = ctx.o.thresholds.above_noise;
  bool eq_gap = false, oe_gap = false;
  for (const ChannelGap& g : res->nominal) {
    if (g.channel.quantity() == Quantity::BodyRateDot || g.channel.quantity() == Quantity::SpecificForce)
      eq_gap = eq_gap || aboveNoise(g.before.rmse, g.before.noise_floor, above);
    // Output error re-anchors each window at a noisy logged state and integrates the noisy
    // speeds, so a right model already stands a little above the rates' sensor noise: it
    // decides only where its gap is many (three) times that noise.
    if (g.channel.quantity() == Quantity::BodyRate)
      oe_gap = oe_gap || (std::isfinite(g.before.noise_floor) && g.before.rmse > 3.0 * g.before.noise_floor);
  }
  res->decided_by = "equation error";
  if (eq_gap || !oe_gap) return;
  std::vector<Prediction> train, hold;
  if (!ctx.outputPredict(ctx.nominal, false, 0.0, &train) || !ctx.outputPredict(ctx.nominal, true, 0.0, &hold)) return;
  ctx.output_mode = true;
  ctx.train_nominal = std::move(train);
  ctx.hold_nominal = std::move(hold);
  std::vector<ChannelGap> oe;
  for (const Channel& c : channelsOf(Needs::Airframe, ctx.hold_nominal[0], ctx.n_rotors)) {
    const GapMetrics g = ctx.gap(ctx.hold_nominal, c);
    oe.push_back(channelGap(c, g, g));
    ctx.weigh(c, ctx.train_nominal, g.noise_floor);
  }
  ctx.dominant = dominantChannel(oe, above);
  res->dominant_channel = ctx.dominant;
  res->decided_by = "output error";
  res->method += "; the equation-error gap is at its noise floor while the output-error gap in the rates is not, so the "
                 "candidates are fitted and judged in output error";
  ctx.say("equation-error gap at its noise floor: candidates fitted and judged in output error");
}

// 3. Where, in detail: by regime, window and band on the first held-out log's dominant channel.
void locateGap(const Context& ctx, const LogSet& data, DiagnosisResult* res) {
  const Prediction& h0 = ctx.hold_nominal[0];
  std::map<std::string, std::vector<double>> ch = data.holdout[0].data;
  for (const SliceGap& s : gapByRegime(h0, classifyRegimes(ch, h0.t_s)))
    if (s.channel == ctx.dominant) res->by_regime.push_back(s);
  res->worst_windows = worstWindows(h0, ctx.dominant.value(), ctx.o.window_s, 3);
  res->by_band = gapByBand(h0, ctx.dominant.value());  // bands at the spectrum's own Nyquist
}

// 4. Which: every candidate fitted on training data, judged on held-out data, ranked supported
// first, then by the share of the gap closed, then by the dominant channel's reduction.
// Returns the candidates by name.
std::map<std::string, const Candidate*> rankCandidates(Context& ctx, const std::vector<Candidate>& lib,
                                                       DiagnosisResult* res) {
  std::map<std::string, const Candidate*> by_name;
  for (const Candidate& c : lib) {
    ctx.say("candidate " + c.name);
    res->ranked.push_back(evaluateCandidate(ctx, c));
    by_name[c.name] = &c;
  }
  std::stable_sort(res->ranked.begin(), res->ranked.end(), [](const CandidateResult& a, const CandidateResult& b) {
    const bool sa = a.verdict == Verdict::Supported, sb = b.verdict == Verdict::Supported;
    if (sa != sb) return sa;
    const double ka = std::isfinite(a.heldout_rank_pct) ? a.heldout_rank_pct : -INFINITY;
    const double kb = std::isfinite(b.heldout_rank_pct) ? b.heldout_rank_pct : -INFINITY;
    if (ka != kb) return ka > kb;
    return a.heldout_reduction_pct > b.heldout_reduction_pct;
  });
  return by_name;
}

// The candidates of `trial` as one: their parameters concatenated, applied in turn.
Candidate jointCandidate(const std::vector<const Candidate*>& trial) {
  Candidate joint;
  joint.name = "combination";
  std::vector<std::size_t> offsets;
  for (const Candidate* t : trial) {
    offsets.push_back(joint.params.size());
    joint.params.insert(joint.params.end(), t->params.begin(), t->params.end());
  }
  joint.apply = [trial, offsets](const double* x, Vehicle* v) {
    for (std::size_t i = 0; i < trial.size(); ++i) trial[i]->apply(x + offsets[i], v);
  };
  return joint;
}

// Forward-stepwise combination of supported candidates (all but the motor's), each step kept only if the
// weighted held-out RMS gap over all airframe channels (closedShare's weights) drops by at least
// 5 % more and BIC improves. Sets res->combination; returns the held-out predictions of the
// combination (empty if none).
std::vector<Prediction> combineSupported(Context& ctx, const std::map<std::string, const Candidate*>& by_name,
                                         DiagnosisResult* res) {
  std::vector<const Candidate*> chosen;
  double best_rmse = INFINITY, best_bic = INFINITY;
  std::vector<Prediction> best_pred;
  for (const CandidateResult& cr : res->ranked) {
    if (cr.verdict != Verdict::Supported || static_cast<int>(chosen.size()) >= ctx.o.max_combination) continue;
    const Candidate* c = by_name.at(cr.name);
    // Timing and sensor candidates join as the vehicle's sensor effect (latency, low-pass),
    // which the equation-error replay applies to its predicted rates.
    if (c->needs == Needs::Motor) continue;
    std::vector<const Candidate*> trial = chosen;
    trial.push_back(c);
    const Candidate joint = jointCandidate(trial);
    const std::vector<Channel> chans = channelsOf(Needs::Airframe, ctx.hold_nominal[0], ctx.n_rotors);
    const FitOutcome fit = fitParameters(joint.params, ctx.trainingResiduals(joint, chans));
    std::vector<Prediction> hold;
    if (!fit.ok || !ctx.predict(joint, fit.value, true, &hold)) continue;
    const double rmse = std::sqrt(weightedMeanSquare(hold, chans, ctx.scale));
    const double b = bic(fit.cost, fit.residuals, joint.params.size());
    // A step that makes a channel with a real gap worse than the nominal model is not kept,
    // however much it closes elsewhere.
    std::vector<ChannelGap> vs_nominal;
    for (const Channel& ch : chans)
      vs_nominal.push_back(channelGap(ch, ctx.gap(ctx.hold_nominal, ch), ctx.gap(hold, ch)));
    if (!harmedChannels(vs_nominal, ctx.o.thresholds.harm, ctx.o.thresholds.above_noise).empty()) {
      ctx.say("combination: " + c->name + " not added: it makes a channel with a real gap worse");
      continue;
    }
    if (chosen.empty() || (rmse < (1.0 - ctx.o.thresholds.combination_gain) * best_rmse && b < best_bic)) {
      chosen = trial;
      best_rmse = rmse;
      best_bic = b;
      best_pred = hold;
    }
  }
  for (const Candidate* c : chosen) res->combination.push_back(c->name);
  return best_pred;
}

// The top effect: the best-ranked supported candidate of the airframe, sensor and timing
// groups; motor candidates are judged on the rotor speeds and reported beside it. Returns the
// motor's finding as a clause of the summary ("" if none).
std::string pickTopEffects(const std::map<std::string, const Candidate*>& by_name, DiagnosisResult* res) {
  for (const CandidateResult& cr : res->ranked)
    if (res->top_effect.empty() && cr.verdict == Verdict::Supported && by_name.at(cr.name)->needs != Needs::Motor)
      res->top_effect = cr.name;
  std::string motor_finding;
  for (const CandidateResult& cr : res->ranked)
    if (motor_finding.empty() && cr.verdict == Verdict::Supported &&
        (by_name.at(cr.name)->needs == Needs::Motor || by_name.at(cr.name)->needs == Needs::AirframeAndMotor)) {
      motor_finding = "; in the motor model, " + cr.name + " " + cr.reason + " of the rotor speeds";
      res->motor_effect = cr.name;
    }
  return motor_finding;
}

// One finding per independent axis group of the airframe: the supported candidate that closes
// the largest share (at least 15 %) of that group's held-out gap. A group whose gap the top
// effect already closes by 15 % or more names the top effect; the motor group names the motor's
// finding. Returns the clauses for the groups whose finding is not the top effect.
std::string groupFindings(const Context& ctx, const std::map<std::string, const Candidate*>& by_name,
                          DiagnosisResult* res) {
  std::string clauses;
  for (const AxisGroup g : {AxisGroup::Rotation, AxisGroup::Translation}) {
    const CandidateResult* best = nullptr;
    const double min_share = ctx.o.thresholds.supported_share;
    double best_share = min_share;
    for (const CandidateResult& cr : res->ranked) {
      if (cr.verdict != Verdict::Supported || by_name.at(cr.name)->needs == Needs::Motor) continue;
      const double share = closedShare(gapsOfGroup(cr.heldout, g), ctx.scale, ctx.o.thresholds.above_noise);
      if (!std::isfinite(share)) continue;
      // The top effect is preferred wherever it explains enough: one cause, not two.
      if (cr.name == res->top_effect && share >= min_share) {
        best = &cr;
        break;
      }
      if (share > best_share) best_share = share, best = &cr;
    }
    if (!best) continue;
    res->findings.emplace_back(toString(g), best->name);
    if (best->name != res->top_effect)
      clauses += std::string("; in the ") + toString(g) + " channels, " + best->name + " closes " +
                 fmt("%.0f", 100.0 * best_share) + " % of their held-out gap (" + best->effect_size + ")";
  }
  if (!res->motor_effect.empty()) res->findings.emplace_back(toString(AxisGroup::Motor), res->motor_effect);
  return clauses;
}

// 5. How far, in words: the dominant channel, the top effect and what it closes, the
// alternatives within 10 points of it, the combination, and the motor's finding.
void summarise(const Thresholds& th, const std::map<std::string, const Candidate*>& by_name,
               const std::string& motor_finding, DiagnosisResult* res) {
  if (res->top_effect.empty()) {
    res->summary = "no candidate explains the gap: the largest held-out gap is in " + res->dominantName() +
                   " and no candidate closes a significant share of it above the noise floor" + motor_finding;
    return;
  }
  const CandidateResult* top = nullptr;
  for (const CandidateResult& cr : res->ranked)
    if (cr.name == res->top_effect) top = &cr;
  res->summary = "the gap lies mostly in " + res->dominantName() + "; " + res->top_effect + " explains it: " + top->reason +
                 " (size: " + top->effect_size + ")";
  for (const CandidateResult& cr : res->ranked)
    if (cr.name != res->top_effect && cr.verdict == Verdict::Supported && by_name.at(cr.name)->needs != Needs::Motor &&
        cr.heldout_closed_pct >= top->heldout_closed_pct - th.alternatives_points)
      res->alternatives.push_back(cr.name);
  if (!res->alternatives.empty()) {
    std::string names;
    for (const std::string& n : res->alternatives) names += (names.empty() ? "" : ", ") + n;
    res->summary += "; " + names + " explain" + (res->alternatives.size() == 1 ? "s" : "") +
                    " nearly as much: this log cannot tell " + (res->alternatives.size() == 1 ? "it" : "them") +
                    " from " + res->top_effect;
  }
  if (res->combination.size() > 1) {
    std::string names;
    for (const std::string& n : res->combination) names += (names.empty() ? "" : " + ") + n;
    res->summary += "; combined " + names;
  }
  res->summary += motor_finding;
}

// 5. The overlays: measured, nominal and augmented (`aug`) prediction per held-out log and
// airframe channel.
void addOverlays(const Context& ctx, const LogSet& data, const std::vector<Prediction>& aug, DiagnosisResult* res) {
  for (std::size_t i = 0; i < data.holdout.size(); ++i)
    for (const Channel& c : channelsOf(Needs::Airframe, ctx.hold_nominal[i], ctx.n_rotors)) {
      Overlay ov;
      ov.log = data.holdout[i].file;
      ov.channel = c;
      ov.t_s = ctx.hold_nominal[i].t_s;
      ov.measured = ctx.hold_nominal[i].measured.at(c);
      ov.nominal = ctx.hold_nominal[i].predicted.at(c);
      ov.augmented = aug[i].predicted.at(c);
      res->overlays.push_back(std::move(ov));
    }
}

}  // namespace

// The stages in turn: the nominal model's gap (where), the candidates (which), the combination
// and the summary (how far).
DiagnosisResult diagnoseData(const Vehicle& nominal, const LogSet& data, const DiagnoseOptions& o) {
  const auto t_start = std::chrono::steady_clock::now();
  DiagnosisResult res;
  res.vehicle = nominal.name;
  res.split = data.split;
  for (const LogData& d : data.train) res.train_logs.push_back(d.file);
  for (const LogData& d : data.holdout) res.holdout_logs.push_back(d.file);
  if (data.train.empty() || data.holdout.empty())
    throw InputError("", 0, "--log", "the diagnosis needs training and held-out data");
  const std::size_t stride = fitStride(data, o);
  std::vector<LogData> thinned;
  for (const LogData& d : data.train) thinned.push_back(thin(d, stride));
  Context ctx(nominal, o, std::move(thinned), data.holdout);
  res.method = "equation error (smoothing " + fmt("%.3g", o.smoothing_s) + " s, fits on every " +
               std::to_string(stride) + ". training row), output error over " + fmt("%.2g", o.window_s) +
               " s windows for the held-out gap";
  ctx.say("nominal model: equation error on " + std::to_string(data.train.size()) + " training and " +
          std::to_string(data.holdout.size()) + " held-out log(s)");
  if (!ctx.train_eq.evaluate(nominal, &ctx.train_nominal) || !ctx.hold_eq.evaluate(nominal, &ctx.hold_nominal))
    throw InputError(nominal.source_file, 0, "vehicle", "the nominal model cannot be evaluated");
  static const char* const kRates[3] = {"p", "q", "r"};
  static const char* const kVelocities[3] = {"vx", "vy", "vz"};
  ctx.rate_rms = rmsNorm(data.holdout, kRates);
  ctx.speed_rms = rmsNorm(data.holdout, kVelocities);
  nominalEquationGap(ctx, data, &res);
  nominalOutputGap(ctx, data, &res);
  chooseReplay(ctx, &res);
  locateGap(ctx, data, &res);
  const std::vector<Candidate> lib = candidateLibrary(nominal);
  const std::map<std::string, const Candidate*> by_name = rankCandidates(ctx, lib, &res);
  const std::vector<Prediction> best_pred = combineSupported(ctx, by_name, &res);
  const std::vector<Prediction>& aug = res.combination.empty() ? ctx.hold_nominal : best_pred;
  for (const ChannelGap& n : res.nominal)
    if (ctx.scale.count(n.channel) && aug[0].predicted.count(n.channel))
      res.combined.push_back(channelGap(n.channel, n.before, ctx.gap(aug, n.channel)));
  const std::string motor_finding = pickTopEffects(by_name, &res);
  const std::string group_clauses = groupFindings(ctx, by_name, &res);
  summarise(o.thresholds, by_name, group_clauses + motor_finding, &res);
  addOverlays(ctx, data, aug, &res);
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  return res;
}

DiagnosisResult diagnose(const DiagnoseOptions& o) {
  const Vehicle v = loadVehicle(o.vehicle, {}, o.fragments);
  const auto load = [&](const std::string& f) {
    alog::MapOptions mo;
    mo.mapping = o.mapping;
    mo.vehicle = o.vehicle;
    return alog::importAnyLog(f, mo).log;
  };
  if (o.logs.empty()) throw InputError("", 0, "--log", "give at least one log");
  if (!(o.split > 0.05 && o.split < 0.95)) throw InputError("", 0, "--split", "must be between 0.05 and 0.95");
  LogSet set;
  if (!o.holdout.empty()) {
    for (const std::string& f : o.logs) set.train.push_back(load(f));
    for (const std::string& f : o.holdout) set.holdout.push_back(load(f));
    set.split = "by flight: held out " + std::to_string(o.holdout.size()) + " log(s)";
  } else {
    for (const std::string& f : o.logs) {
      const LogData d = load(f);
      const std::size_t cut = static_cast<std::size_t>(o.split * static_cast<double>(d.rows));
      set.train.push_back(sliceRows(d, 0, cut));
      set.holdout.push_back(sliceRows(d, cut, d.rows));
    }
    set.split = "by time: the first " + fmt("%.0f", 100.0 * o.split) + " % of each log trains, the rest is held out";
  }
  return diagnoseData(v, set, o);
}

}  // namespace rb::diag
