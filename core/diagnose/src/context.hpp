#pragma once
// The diagnosis' working state, private to core/diagnose: the prepared replays of the training
// and held-out logs, the channel units and fit weights, and the predictions of a candidate's
// vehicle by the replay its group needs. diagnose.cpp runs the stages on it, evaluate.cpp judges
// one candidate, context.cpp holds the gap and noise-floor helpers both use.
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "rotorbench/diagnose/candidates.hpp"
#include "rotorbench/diagnose/diagnose.hpp"
#include "rotorbench/diagnose/fit.hpp"
#include "rotorbench/diagnose/metrics.hpp"
#include "rotorbench/diagnose/replay.hpp"
#include "rotorbench/diagnose/scoring.hpp"
#include "rotorbench/io/input_error.hpp"
#include "rotorbench/physics/model.hpp"

namespace rb::diag::detail {

// Every `stride`-th row: the fits see the whole flight at a bounded cost.
LogData thin(const LogData& d, std::size_t stride);

// The channels a candidate group is judged on.
std::vector<Channel> channelsOf(Needs n, const Prediction& sample, int n_rotors);

// Noise floor of an equation-error channel: the raw sensor's noise (high-order differences of
// the logged p, q, r or ax, ay, az) through the replay's local quadratic fit over N = W / h
// samples, and in quadrature the noise the logged rotor speeds carry into the prediction
// (scoring.hpp speedNoiseFloor). Value weights of a centred quadratic fit have sum of squares
// about 9 / (4 N); slope weights k / (h sum k^2) have 12 / (h^2 N (N^2 - 1)).
double equationErrorNoise(const LogData& raw, const Channel& c, double smoothing_s, const Vehicle& v);

// Gap of one channel over several logs: samples pooled, noise floor RMS-averaged over the logs.
// `raws` (same order as ps) are the logs of equation-error predictions; empty for output error.
GapMetrics pooledGap(const std::vector<Prediction>& ps, const Channel& c, const std::vector<LogData>* raws = nullptr,
                     double smoothing_s = 0.0, const Vehicle* nominal = nullptr);
// The same with the noise floor given (samples pooled, noise_floor copied into the result).
GapMetrics pooledGap(const std::vector<Prediction>& ps, const Channel& c, double noise_floor);
// The equation-error noise floor of a channel RMS-averaged over the logs whose floor is known
// (0 if none is).
double pooledEquationErrorNoise(const std::vector<LogData>& raws, const Channel& c, double smoothing_s, const Vehicle& v);

// The unit a channel's gap is counted in over logs (scoring.hpp channelUnit): the measured
// signal's standard deviation, at least three noise floors.
double signalUnit(const std::vector<Prediction>& ps, const Channel& c, double noise_floor);

// Held-out cost of predictions over channels, weighted as closedShare.
double weightedMeanSquare(const std::vector<Prediction>& ps, const std::vector<Channel>& chans,
                          const std::map<Channel, double>& scale);

ChannelGap channelGap(const Channel& c, const GapMetrics& before, const GapMetrics& after);

// The rotor speeds of a motor replay into the airframe replay's predictions. Only those: the
// motor replay also predicts the body channels (from its own, predicted rotor speeds), and an
// az from there in place of the equation-error az would credit a motor parameter with what is
// the thrust of the rotor speeds it got wrong.
void mergeRotorSpeeds(const std::vector<Prediction>& from, std::vector<Prediction>* to);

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
  // The held-out logs' equation-error floors are the same for every candidate: computed once per
  // channel (each is O(rows) per rotor, and every candidate asks for every channel twice).
  GapMetrics gap(const std::vector<Prediction>& ps, const Channel& c) const {
    if (output_mode || c.isRotorSpeed()) return pooledGap(ps, c);
    auto it = hold_eq_noise.find(c);
    if (it == hold_eq_noise.end())
      it = hold_eq_noise.emplace(c, pooledEquationErrorNoise(holdout, c, o.smoothing_s, nominal)).first;
    return pooledGap(ps, c, it->second);
  }
  mutable std::map<Channel, double> hold_eq_noise;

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

double bic(double cost, std::size_t n, std::size_t k);

std::string fmt(const char* f, double x);

// Everything about one candidate: its nominal replays, the fit on the training logs, the
// estimates, the held-out gaps and the verdict (evaluate.cpp).
CandidateResult evaluateCandidate(Context& ctx, const Candidate& candidate);

}  // namespace rb::diag::detail
