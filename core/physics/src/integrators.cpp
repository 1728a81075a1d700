#include "rotorbench/physics/integrators.hpp"

namespace rb {

const char* toString(IntegratorKind k) {
  switch (k) {
    case IntegratorKind::Rk4: return "rk4";
    case IntegratorKind::Euler: return "euler";
    case IntegratorKind::Dopri5: return "dopri5";
  }
  return "?";
}

bool integratorFromString(const std::string& s, IntegratorKind* out) {
  if (s == "rk4") *out = IntegratorKind::Rk4;
  else if (s == "euler") *out = IntegratorKind::Euler;
  else if (s == "dopri5") *out = IntegratorKind::Dopri5;
  else return false;
  return true;
}

void integrate(IntegratorKind kind, const Model& model, State* x, const Input& u, double dt,
               Dopri5Stats* dp_stats, const Dopri5Options& dp_opts) {
  const auto f = [&model, &u](const State::Vec& y, State::Vec* yd) {
    // State is a thin wrapper over its vector; reinterpret without copying.
    model.derivative(reinterpret_cast<const State&>(y), u, reinterpret_cast<State*>(yd));
  };
  switch (kind) {
    case IntegratorKind::Rk4:
      // A quad without motor inductance (the common case) changes only the first 20 elements.
      if (model.liveStateDim() == State::kW + 4) rk4StepHead<State::kW + 4>(f, x->x, dt);
      else rk4Step(f, x->x, dt);
      break;
    case IntegratorKind::Euler: eulerStep(f, x->x, dt); break;
    case IntegratorKind::Dopri5: {
      Dopri5Stats local;
      dopri5Advance(f, x->x, dt, dp_opts, dp_stats ? dp_stats : &local);
      break;
    }
  }
  model.project(x, u);
}

void imposeSpeeds(const SpeedLine& line, int n_rotors, double t, State* x, Input* u) {
  const double fr = (t - line.offset_s - line.t_a_s) / line.span_s;
  for (int i = 0; i < n_rotors; ++i) {
    const double dw = line.w_b[i] - line.w_a[i];
    x->w()[i] = line.w_a[i] + fr * dw;
    u->u[i] = x->w()[i] + line.tau_s * dw / line.span_s;
  }
}

void rk4StepImposedSpeeds(const Model& model, const SpeedLine& line, State* x, double t, double h) {
  const int n = model.nRotors();
  const auto f = [&](double ts, const State::Vec& y, State::Vec* yd) {
    State s;
    s.x = y;
    Input u;
    imposeSpeeds(line, n, ts, &s, &u);
    model.derivative(s, u, reinterpret_cast<State*>(yd));
  };
  State::Vec k1, k2, k3, k4;
  const State::Vec x0 = x->x;
  f(t, x0, &k1);
  f(t + 0.5 * h, x0 + 0.5 * h * k1, &k2);
  f(t + 0.5 * h, x0 + 0.5 * h * k2, &k3);
  f(t + h, x0 + h * k3, &k4);
  x->x = x0 + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  x->q_WB().normalize();
  Input u;
  imposeSpeeds(line, n, t + h, x, &u);
}

}  // namespace rb
