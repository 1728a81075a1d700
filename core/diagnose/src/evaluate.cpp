// One candidate of the diagnosis: fit on the training logs, judged on the held-out logs
// (context.hpp).
#include <algorithm>
#include <cmath>
#include <string>

#include "context.hpp"

namespace rb::diag::detail {

namespace {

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
  const GroupEvidence ev = groupEvidence(cr->heldout, ctx.scale, th.above_noise);
  const std::optional<AxisGroup> best_group = ev.best;
  cr->heldout_closed_pct = 100.0 * ev.share;
  cr->heldout_rank_pct = 100.0 * ev.rank;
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
  const bool credible = closed >= th.supported_share && (e.significant || !e.at_bound.empty());
  bool harm_said = false;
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
  } else if (credible && cr->effect_pct < (c.needs == Needs::Motor ? th.min_speed_pct : th.min_effect_pct)) {
    // Real but small: below what the preset's own measurements are good to.
    cr->verdict = Verdict::NotSupported;
    cr->reason = "closes " + fmt("%.0f", 100.0 * closed) + " % of the held-out gap above the noise floor, but it is small: " +
                 fmt("%.2g", cr->effect_pct) +
                 (c.needs == Needs::Motor ? " % of the rotor speeds (below " + fmt("%.2g", th.min_speed_pct)
                                          : " % of the flight's torque or of the weight (below " + fmt("%.2g", th.min_effect_pct)) +
                 " %)";
  } else if (credible && !cr->harmed.empty()) {
    // The right effect brings every channel it acts on closer; one that helps some channels and
    // makes another with a real gap of its own worse is a compromise between unlike errors (a
    // common motor scale fitted to motors that differ from each other, a yaw-torque change that
    // the rotor speeds want and the yaw rate does not).
    cr->verdict = Verdict::NotSupported;
    cr->reason = "closes " + fmt("%.0f", 100.0 * closed) + " % of the held-out gap above the noise floor, but makes " +
                 channelNames(cr->harmed) + " worse: the channels disagree on the change, so it is not this effect";
    harm_said = true;
  } else if (credible) {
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
  if (!cr->harmed.empty() && !harm_said)
    cr->reason += "; makes " + channelNames(cr->harmed) + " worse";
}

}  // namespace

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

}  // namespace rb::diag::detail
