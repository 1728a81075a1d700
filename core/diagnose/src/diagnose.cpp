// The sim-to-real gap diagnosis (diagnose/diagnose.hpp).
#include "rotorbench/diagnose/diagnose.hpp"

#include "context.hpp"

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

using namespace detail;

namespace {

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

LogSet loadLogSet(const DiagnoseOptions& o) {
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
  return set;
}

DiagnosisResult diagnose(const DiagnoseOptions& o) {
  const Vehicle v = loadVehicle(o.vehicle, {}, o.fragments);
  return diagnoseData(v, loadLogSet(o), o);
}

}  // namespace rb::diag
