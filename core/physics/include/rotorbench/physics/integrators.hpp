#pragma once
// Fixed-step RK4 (thesis 000 §3.4 eqs. 3.3-3.9), explicit Euler (seed 003 §2.4.2) and adaptive
// Dormand-Prince 5(4) as a reference. Generic over any fixed-size Eigen vector and derivative
// functor f(x, &xdot); the model wrappers renormalise q_WB after every step.
#include <algorithm>
#include <cmath>
#include <string>

#include "rotorbench/physics/model.hpp"

namespace rb {

enum class IntegratorKind { Rk4, Euler, Dopri5 };
const char* toString(IntegratorKind k);
bool integratorFromString(const std::string& s, IntegratorKind* out);

template <class Vec, class F>
void eulerStep(F&& f, Vec& x, double h) {
  Vec k;
  f(x, &k);
  x += h * k;
}

template <class Vec, class F>
void rk4Step(F&& f, Vec& x, double h) {
  Vec k1, k2, k3, k4, y;
  f(x, &k1);
  y = x + 0.5 * h * k1;
  f(y, &k2);
  y = x + 0.5 * h * k2;
  f(y, &k3);
  y = x + h * k3;
  f(y, &k4);
  x += (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

/// rk4Step on the first D elements of x only. When every element past D has zero derivative at
/// every state (the model's unused rotor slots, PMSM currents without inductance, padding; see
/// Model::liveStateDim) the result is the same bit for bit, with less arithmetic per stage.
template <int D, class Vec, class F>
void rk4StepHead(F&& f, Vec& x, double h) {
  Vec k1, k2, k3, k4, y;
  static_assert(Vec::SizeAtCompileTime != Eigen::Dynamic, "fixed-size state vectors only");
  constexpr int kTail = int(Vec::SizeAtCompileTime) - D;
  if constexpr (kTail > 0) y.template tail<kTail>() = x.template tail<kTail>();  // x's constant tail
  f(x, &k1);
  y.template head<D>() = x.template head<D>() + 0.5 * h * k1.template head<D>();
  f(y, &k2);
  y.template head<D>() = x.template head<D>() + 0.5 * h * k2.template head<D>();
  f(y, &k3);
  y.template head<D>() = x.template head<D>() + h * k3.template head<D>();
  f(y, &k4);
  x.template head<D>() += (h / 6.0) * (k1.template head<D>() + 2.0 * k2.template head<D>() +
                                       2.0 * k3.template head<D>() + k4.template head<D>());
}

struct Dopri5Options {
  double rtol = 1e-10;
  double atol = 1e-12;
  double h_min = 1e-12;
};

struct Dopri5Stats {
  long accepted = 0;
  long rejected = 0;
  double h_next = 0.0;  ///< step size carried to the next call (0: start from the span)
  bool failed = false;
};

/// Advance x by `span` with adaptive Dormand-Prince 5(4) substeps (Hairer, Norsett, Wanner,
/// Solving ODEs I, Table 5.2). stats->h_next carries the step size between calls.
template <class Vec, class F>
void dopri5Advance(F&& f, Vec& x, double span, const Dopri5Options& o, Dopri5Stats* stats) {
  // The model is autonomous within a step (zero-order-held input), so the nodes c_i are not needed.
  static constexpr double a21 = 1.0 / 5;
  static constexpr double a31 = 3.0 / 40, a32 = 9.0 / 40;
  static constexpr double a41 = 44.0 / 45, a42 = -56.0 / 15, a43 = 32.0 / 9;
  static constexpr double a51 = 19372.0 / 6561, a52 = -25360.0 / 2187, a53 = 64448.0 / 6561,
                          a54 = -212.0 / 729;
  static constexpr double a61 = 9017.0 / 3168, a62 = -355.0 / 33, a63 = 46732.0 / 5247,
                          a64 = 49.0 / 176, a65 = -5103.0 / 18656;
  static constexpr double b1 = 35.0 / 384, b3 = 500.0 / 1113, b4 = 125.0 / 192,
                          b5 = -2187.0 / 6784, b6 = 11.0 / 84;
  static constexpr double e1 = 71.0 / 57600, e3 = -71.0 / 16695, e4 = 71.0 / 1920,
                          e5 = -17253.0 / 339200, e6 = 22.0 / 525, e7 = -1.0 / 40;
  double t = 0.0;
  double h = stats->h_next > 0.0 ? std::min(stats->h_next, span) : span;
  Vec k1, k2, k3, k4, k5, k6, k7, y, y5, err;
  f(x, &k1);
  while (t < span) {
    const bool last = t + h >= span * (1.0 - 1e-12);
    const double hs = last ? span - t : h;
    y = x + hs * (a21 * k1);
    f(y, &k2);
    y = x + hs * (a31 * k1 + a32 * k2);
    f(y, &k3);
    y = x + hs * (a41 * k1 + a42 * k2 + a43 * k3);
    f(y, &k4);
    y = x + hs * (a51 * k1 + a52 * k2 + a53 * k3 + a54 * k4);
    f(y, &k5);
    y = x + hs * (a61 * k1 + a62 * k2 + a63 * k3 + a64 * k4 + a65 * k5);
    f(y, &k6);
    y5 = x + hs * (b1 * k1 + b3 * k3 + b4 * k4 + b5 * k5 + b6 * k6);
    f(y5, &k7);
    err = hs * (e1 * k1 + e3 * k3 + e4 * k4 + e5 * k5 + e6 * k6 + e7 * k7);
    double en = 0.0;
    for (int i = 0; i < x.size(); ++i) {
      const double sc = o.atol + o.rtol * std::max(std::fabs(x[i]), std::fabs(y5[i]));
      en += (err[i] / sc) * (err[i] / sc);
    }
    en = std::sqrt(en / double(x.size()));
    if (!std::isfinite(en)) {
      stats->failed = true;
      return;
    }
    if (en <= 1.0) {
      t += hs;
      x = y5;
      k1 = k7;  // first-same-as-last
      ++stats->accepted;
      const double fac = en > 0.0 ? std::min(5.0, 0.9 * std::pow(en, -0.2)) : 5.0;
      if (!last) h = hs * fac;
      else stats->h_next = std::max(h, hs);
    } else {
      ++stats->rejected;
      h = hs * std::max(0.2, 0.9 * std::pow(en, -0.2));
      if (h < o.h_min) {
        stats->failed = true;
        return;
      }
    }
  }
}

/// One fixed step of the model with the zero-order-held input u. Renormalises q_WB.
/// For Dopri5 the step is covered by adaptive substeps; stats may be null for RK4/Euler.
void integrate(IntegratorKind kind, const Model& model, State* x, const Input& u, double dt,
               Dopri5Stats* dp_stats = nullptr, const Dopri5Options& dp_opts = {});

/// Rotor speeds imposed from a measurement: the straight line through (t_a, w_a) and
/// (t_a + span, w_b), read at t - offset, with the input u = w + tau dw/dt, under which a
/// first-order motor of lag tau (both ways) has exactly the line's acceleration. How a replay
/// drives the airframe with logged rotor speeds, the motor model playing no part.
struct SpeedLine {
  RotorArray w_a = RotorArray::Zero(), w_b = RotorArray::Zero();  ///< [rad/s]
  double t_a_s = 0.0, span_s = 1.0, offset_s = 0.0, tau_s = 1.0;
};

/// The line's speeds at time t written into x->w() (rotors 0..n_rotors-1) and their inputs into u.
void imposeSpeeds(const SpeedLine& line, int n_rotors, double t, State* x, Input* u);

/// One RK4 step (thesis 000 eqs. 3.3-3.9) of size h from time t with the rotor speeds of every
/// stage imposed at the stage's own time, and at t + h after it; q_WB renormalised. The rotor
/// acceleration is the line's slope at every stage, so the rotor-acceleration torque integrates
/// to J_r dw exactly.
void rk4StepImposedSpeeds(const Model& model, const SpeedLine& line, State* x, double t, double h);

}  // namespace rb
