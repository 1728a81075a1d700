// The vectorised RK4 kernel, included once per instruction-set variant inside its own namespace
// (ROTORBENCH_BATCH_NS) so that no inline function is shared between variants compiled with
// different -march flags (the linker would keep one copy for all of them).
//
// VL vehicles are one GCC vector per state element: every arithmetic operation below advances
// them all at once, and the compiler lowers it to AVX-512, AVX2 or SSE
// instructions. The block's state stays in registers and L1 for all n_steps steps of a call.
//
// The arithmetic is Model::derivative's lean path (physics/model.cpp) in the same order of
// operations, including the order in which Eigen sums four rotors ((a0 + a2) + (a1 + a3), its
// two-wide packet reduction), and rk4StepHead (physics/integrators.hpp) with the quaternion
// renormalisation of Model::project: the same IEEE operations on the same values give the same
// bits (built with -ffp-contract=off, so no fused multiply-add in any variant).
#include <cstring>

#include "kernel.hpp"

#if !defined(ROTORBENCH_BATCH_NS) || !defined(ROTORBENCH_BATCH_VL)
#error "define ROTORBENCH_BATCH_NS and ROTORBENCH_BATCH_VL before including kernel_impl.hpp"
#endif

namespace rb::batch::ROTORBENCH_BATCH_NS {
namespace {

// One register's worth of lanes (8 for AVX-512, 4 for AVX2, 2 for SSE): a block of L vehicles is
// stepped as L / VL sub-blocks, each kept in registers (wider vectors spill the 17-element state
// and its RK4 stages to the stack).
constexpr int VL = ROTORBENCH_BATCH_VL;
static_assert(L % VL == 0, "a block is a whole number of registers");
using V = double __attribute__((vector_size(VL * sizeof(double))));
using M = long __attribute__((vector_size(VL * sizeof(long))));

#define RB_INLINE inline __attribute__((always_inline))

RB_INLINE V load(const double* p) {
  V v;
  std::memcpy(&v, p, sizeof(V));
  return v;
}
RB_INLINE void store(double* p, const V& v) { std::memcpy(p, &v, sizeof(V)); }
RB_INLINE V splat(double s) { return V{} + s; }
// Lane-wise |a| and sqrt(a): loops the vectoriser turns into one and/sqrt instruction per
// register (-fno-math-errno), exact as their scalar versions.
RB_INLINE V vabs(const V& a) {
  V r;
  for (int l = 0; l < VL; ++l) r[l] = __builtin_fabs(a[l]);
  return r;
}
RB_INLINE V vsqrt(const V& a) {
  V r;
  for (int l = 0; l < VL; ++l) r[l] = __builtin_sqrt(a[l]);
  return r;
}
// m ? a : b lane-wise, as bit operations: GCC lowers a vector ?: lane by lane.
RB_INLINE V sel(const M& m, const V& a, const V& b) { return (V)(((M)a & m) | ((M)b & ~m)); }
// Eigen's sum of a four-element array with two-wide packets.
RB_INLINE V sum4(const V& a0, const V& a1, const V& a2, const V& a3) { return (a0 + a2) + (a1 + a3); }

// The 17 elements of the state that change (State layout: p_W, v_W, q_WB, omega_B, w).
struct Live {
  V p[3], v[3], q[4], om[3], w[4];
};
inline constexpr int kLiveIndex[17] = {State::kP,         State::kP + 1,     State::kP + 2,     State::kV,
                                       State::kV + 1,     State::kV + 2,     State::kQ,         State::kQ + 1,
                                       State::kQ + 2,     State::kQ + 3,     State::kOmega,     State::kOmega + 1,
                                       State::kOmega + 2, State::kW,         State::kW + 1,     State::kW + 2,
                                       State::kW + 3};
RB_INLINE V* at(Live& s, int k) { return &s.p[0] + k; }  // Live is 17 contiguous V
RB_INLINE const V* at(const Live& s, int k) { return &s.p[0] + k; }

// A block's constants as vectors.
struct Consts {
  V kT[4], x[4], y[4], spin[4];
  V kQ, neg_Jr, accel_Jr, inv_Jr, gyro, D[3], J[3], J_inv[3], inv_m;
  V i_per_V, i_per_w, tau_per_A, inv_tau_up, inv_tau_down;
  V max_w, max_rate_sq;
};

// The constants of lanes [o, o + VL) of the block.
RB_INLINE void loadConsts(const BatchSim::Block& b, int o, Consts* c) {
  for (int i = 0; i < 4; ++i) {
    c->kT[i] = load(b.kT[i] + o);
    c->x[i] = load(b.x[i] + o);
    c->y[i] = load(b.y[i] + o);
    c->spin[i] = load(b.spin[i] + o);
  }
  for (int a = 0; a < 3; ++a) {
    c->D[a] = load(b.D[a] + o);
    c->J[a] = load(b.J[a] + o);
    c->J_inv[a] = load(b.J_inv[a] + o);
  }
  c->kQ = load(b.kQ + o);
  c->neg_Jr = load(b.neg_Jr + o);
  c->accel_Jr = load(b.accel_Jr + o);
  c->inv_Jr = load(b.inv_Jr + o);
  c->gyro = load(b.gyro + o);
  c->inv_m = load(b.inv_m + o);
  c->i_per_V = load(b.i_per_V + o);
  c->i_per_w = load(b.i_per_w + o);
  c->tau_per_A = load(b.tau_per_A + o);
  c->inv_tau_up = load(b.inv_tau_up + o);
  c->inv_tau_down = load(b.inv_tau_down + o);
  c->max_w = load(b.max_w + o);
  c->max_rate_sq = load(b.max_rate_sq + o);
}

// Model::Stages::rotorLoads, motorRates, bodyLoads and newtonEuler of the lean path, four rotors.
// u: the held inputs (PMSM voltages); w_cmd: the commanded speeds (other motor models).
template <MotorModel kMotor>
RB_INLINE void derivative(const Consts& c, const Live& s, const V (&u)[4], const V (&w_cmd)[4], Live* d) {
  const V qw = s.q[0], qx = s.q[1], qy = s.q[2], qz = s.q[3];
  const V p = s.om[0], q = s.om[1], r = s.om[2];
  // bodyZInWorld (physics/conventions.hpp): z_B in W, the thrust direction.
  const V zx = 2 * (qx * qz + qw * qy), zy = 2 * (qy * qz - qw * qx), zz = 1 - 2 * (qx * qx + qy * qy);
  V w[4], T[4], Q[4], w_dot[4];
  for (int i = 0; i < 4; ++i) {
    w[i] = kMotor == MotorModel::Instant ? w_cmd[i] : s.w[i];
    const V w_abs_w = w[i] * vabs(w[i]);  // signed w^2
    T[i] = c.kT[i] * w_abs_w;             // thesis 000 eq. 1.6
    Q[i] = c.kQ * w_abs_w;
  }
  const V h_z = c.neg_Jr * sum4(c.spin[0] * w[0], c.spin[1] * w[1], c.spin[2] * w[2], c.spin[3] * w[3]);
  for (int i = 0; i < 4; ++i) {
    if constexpr (kMotor == MotorModel::Pmsm) {
      // Algebraic q-axis current and the rotor's torque balance (thesis 000 eqs. 1.2-1.5).
      const V I = c.i_per_V * u[i] - c.i_per_w * w[i];
      w_dot[i] = (c.tau_per_A * I - Q[i]) * c.inv_Jr;
    } else if constexpr (kMotor == MotorModel::FirstOrder) {
      const V dw = w_cmd[i] - w[i];  // seed 001 §3.5: separate spin-up and spin-down lags
      w_dot[i] = sel(dw > 0, dw, splat(0.0)) * c.inv_tau_up + sel(dw < 0, dw, splat(0.0)) * c.inv_tau_down;
    } else {
      w_dot[i] = splat(0.0);
    }
  }
  V Qz[4];
  for (int i = 0; i < 4; ++i) Qz[i] = Q[i] + c.accel_Jr * w_dot[i];  // drag plus rotor-acceleration reaction
  const V Fz = -sum4(T[0], T[1], T[2], T[3]);
  V tx = -sum4(c.y[0] * T[0], c.y[1] * T[1], c.y[2] * T[2], c.y[3] * T[3]);
  V ty = sum4(c.x[0] * T[0], c.x[1] * T[1], c.x[2] * T[2], c.x[3] * T[3]);
  V tz = sum4(c.spin[0] * Qz[0], c.spin[1] * Qz[1], c.spin[2] * Qz[2], c.spin[3] * Qz[3]);
  tx += (-q * h_z) * c.gyro;  // gyroscopic -omega x (0, 0, h_z)
  ty += (p * h_z) * c.gyro;
  tx += -(c.D[0] * p);  // rate damping -D omega
  ty += -(c.D[1] * q);
  tz += -(c.D[2] * r);
  for (int a = 0; a < 3; ++a) d->p[a] = s.v[a];
  d->v[0] = zx * Fz * c.inv_m;
  d->v[1] = zy * Fz * c.inv_m;
  d->v[2] = zz * Fz * c.inv_m + kGravity_m_s2;  // NED: gravity along +z_W
  // quatDerivative (physics/conventions.hpp): 0.5 q (x) (0, omega).
  d->q[0] = -0.5 * (qx * p + qy * q + qz * r);
  d->q[1] = 0.5 * (qw * p + qy * r - qz * q);
  d->q[2] = 0.5 * (qw * q - qx * r + qz * p);
  d->q[3] = 0.5 * (qw * r + qx * q - qy * p);
  // Euler's equations on principal axes: J^-1 (tau - omega x J omega).
  const V Jw0 = c.J[0] * p, Jw1 = c.J[1] * q, Jw2 = c.J[2] * r;
  d->om[0] = c.J_inv[0] * (tx - (q * Jw2 - r * Jw1));
  d->om[1] = c.J_inv[1] * (ty - (r * Jw0 - p * Jw2));
  d->om[2] = c.J_inv[2] * (tz - (p * Jw1 - q * Jw0));
  for (int i = 0; i < 4; ++i) d->w[i] = w_dot[i];
}

// Bit l set when lane l's state holds a NaN or an infinity.
RB_INLINE M notFinite(const Live& s) {
  V nonfinite = splat(0.0);  // 0 * x is NaN exactly when x is NaN or infinite
  for (int k = 0; k < 17; ++k) nonfinite += *at(s, k) * 0.0;
  return nonfinite != 0;
}

// Simulation::checkState's tests on the whole block; bit l set when lane l fails one.
RB_INLINE M failing(const Consts& c, const Live& s) {
  const V rate_sq = s.om[0] * s.om[0] + s.om[1] * s.om[1] + s.om[2] * s.om[2];
  const V speed_sq = s.v[0] * s.v[0] + s.v[1] * s.v[1] + s.v[2] * s.v[2];
  M bad = notFinite(s) | (rate_sq > c.max_rate_sq) | (s.p[2] > 0) | (speed_sq > 300.0 * 300.0);
  for (int i = 0; i < 4; ++i) bad |= vabs(s.w[i]) > c.max_w;
  return bad;
}

// Imposed speeds (rk4StepImposedSpeeds, physics/integrators.cpp): a lane's line in vectors.
struct Line {
  V w_a[4], dw[4], u_slope[4], t_a, span, offset;
};

RB_INLINE void loadLine(const double* each, std::size_t stride, int o, Line* l) {
  const auto row = [&](int k) { return load(each + static_cast<std::size_t>(k) * stride + o); };
  l->t_a = row(each_row::kTa);
  l->span = row(each_row::kSpan);
  l->offset = row(each_row::kOffset);
  const V tau = row(each_row::kTau);
  for (int i = 0; i < 4; ++i) {
    l->w_a[i] = row(each_row::kWa + i);
    l->dw[i] = row(each_row::kWb + i) - l->w_a[i];
    l->u_slope[i] = tau * l->dw[i] / l->span;
  }
}

// imposeSpeeds: the speeds at time ts into s->w and their first-order inputs into w_cmd.
RB_INLINE void impose(const Line& l, const V& ts, Live* s, V (&w_cmd)[4]) {
  const V fr = (ts - l.offset - l.t_a) / l.span;
  for (int i = 0; i < 4; ++i) {
    s->w[i] = l.w_a[i] + fr * l.dw[i];
    w_cmd[i] = s->w[i] + l.u_slope[i];
  }
}

// Lanes [o, o + VL) of the block through all n_steps.
template <MotorModel kMotor, InputKind kInput, KernelDrive kDrive>
void run(KernelArgs& a, int o) {
  constexpr bool kImposed = kDrive == KernelDrive::Imposed;
  static_assert(!kImposed || (kMotor == MotorModel::FirstOrder && kInput == InputKind::Speed),
                "imposed speeds drive first-order speed-input motors");
  const BatchSim::Block& b = *a.block;
  Consts c;
  loadConsts(b, o, &c);
  V u[4] = {}, w_cmd[4] = {};
  Line line;
  if constexpr (kImposed) loadLine(a.each, a.stride, o, &line);
  for (int i = 0; i < 4 && !kImposed; ++i) {
    u[i] = load(a.u + static_cast<std::size_t>(i) * a.stride + o);
    // Model::commandedSpeedsOf; constant over the call, as the inputs are held.
    if constexpr (kInput == InputKind::Thrust) w_cmd[i] = vsqrt(sel(u[i] > 0, u[i], splat(0.0)) * load(b.inv_kT + o));
    else if constexpr (kInput == InputKind::Throttle) w_cmd[i] = load(b.thr_gain + o) * u[i] + load(b.thr_off + o);
    else if constexpr (kInput == InputKind::Speed) w_cmd[i] = u[i];
    else w_cmd[i] = splat(0.0);
  }
  Live X;
  for (int k = 0; k < 17; ++k) *at(X, k) = load(a.x + static_cast<std::size_t>(kLiveIndex[k]) * a.stride + o);
  M active{};
  bool all_active = true;
  for (int l = 0; l < VL; ++l) {
    active[l] = a.active[o + l] ? -1 : 0;
    all_active = all_active && a.active[o + l];
  }
  if (!all_active) {
    bool any = false;
    for (int l = 0; l < VL; ++l) any = any || a.active[o + l];
    if (!any) return;
  }
  // One step size per lane for stepEach (the same IEEE operations as the scalar h / 6.0 per lane).
  const V h = kDrive == KernelDrive::Held ? splat(a.dt) : load(a.each + each_row::kH * a.stride + o);
  const V h2 = 0.5 * h, h6 = h / 6.0;
  V t0 = splat(0.0);
  if constexpr (kImposed) t0 = load(a.each + each_row::kT * a.stride + o);
  for (long n = 0; n < a.n_steps; ++n) {
    // rk4StepHead on the live elements (rk4StepImposedSpeeds's stages when speeds are imposed:
    // each stage's speeds from the line at its own time).
    Live k, y, acc, Xn;
    if constexpr (kImposed) {
      y = X;
      impose(line, t0, &y, w_cmd);
      derivative<kMotor>(c, y, u, w_cmd, &k);
    } else {
      derivative<kMotor>(c, X, u, w_cmd, &k);
    }
    for (int j = 0; j < 17; ++j) *at(acc, j) = *at(k, j), *at(y, j) = *at(X, j) + h2 * *at(k, j);
    if constexpr (kImposed) impose(line, t0 + h2, &y, w_cmd);
    derivative<kMotor>(c, y, u, w_cmd, &k);
    for (int j = 0; j < 17; ++j) *at(acc, j) = *at(acc, j) + 2.0 * *at(k, j), *at(y, j) = *at(X, j) + h2 * *at(k, j);
    if constexpr (kImposed) impose(line, t0 + h2, &y, w_cmd);
    derivative<kMotor>(c, y, u, w_cmd, &k);
    for (int j = 0; j < 17; ++j) *at(acc, j) = *at(acc, j) + 2.0 * *at(k, j), *at(y, j) = *at(X, j) + h * *at(k, j);
    if constexpr (kImposed) impose(line, t0 + h, &y, w_cmd);
    derivative<kMotor>(c, y, u, w_cmd, &k);
    for (int j = 0; j < 17; ++j) *at(Xn, j) = *at(X, j) + h6 * (*at(acc, j) + *at(k, j));
    // Model::project: Eigen's normalize() (squared norm by two-wide packets, then divide).
    const V z = (Xn.q[0] * Xn.q[0] + Xn.q[2] * Xn.q[2]) + (Xn.q[1] * Xn.q[1] + Xn.q[3] * Xn.q[3]);
    const V norm = vsqrt(z);
    for (int i = 0; i < 4; ++i) Xn.q[i] = sel(z > 0, Xn.q[i] / norm, Xn.q[i]);
    if constexpr (kMotor == MotorModel::Instant)
      for (int i = 0; i < 4; ++i) Xn.w[i] = w_cmd[i];
    if constexpr (kImposed) impose(line, t0 + h, &Xn, w_cmd);
    // stepEach's caller judges divergence by its own limits: only a non-finite state stops a lane.
    const M bad = (kDrive == KernelDrive::Held ? failing(c, Xn) : notFinite(Xn)) & active;
    bool any_bad = false;
    for (int l = 0; l < VL; ++l) any_bad = any_bad || bad[l] != 0;
    if (!any_bad && all_active) {
      X = Xn;  // the common case: every lane goes on, no blend
      continue;
    }
    if (any_bad) {
      // The lanes that fail stop here: a non-finite state is not kept (the step does not
      // count), a finite one that crossed a limit is (Simulation keeps it for its message).
      for (int l = 0; l < VL; ++l) {
        if (bad[l] == 0) continue;
        bool finite = true;
        for (int j = 0; j < 17; ++j) finite = finite && __builtin_isfinite((*at(Xn, j))[l]);
        a.fail[o + l] = finite ? Fail::Limit : Fail::NotFinite;
        a.fail_step[o + l] = finite ? n + 1 : n;
        if (!finite)
          for (int j = 0; j < 17; ++j) (*at(Xn, j))[l] = (*at(X, j))[l];
      }
    }
    for (int j = 0; j < 17; ++j) *at(X, j) = sel(active, *at(Xn, j), *at(X, j));
    active &= ~bad;
    all_active = false;
  }
  for (int k = 0; k < 17; ++k) store(a.x + static_cast<std::size_t>(kLiveIndex[k]) * a.stride + o, *at(X, k));
  for (int l = 0; l < VL; ++l) {
    if (a.active[o + l] && active[l] != 0) a.fail_step[o + l] = a.n_steps;
    a.active[o + l] = active[l] != 0;
  }
}

#undef RB_INLINE

}  // namespace

template <MotorModel kMotor, InputKind kInput, KernelDrive kDrive>
void runBlock(KernelArgs& a) {
  for (int o = 0; o < L; o += VL) run<kMotor, kInput, kDrive>(a, o);
}

template <KernelDrive kDrive>
void stepHeld(KernelArgs& a) {
  using MM = MotorModel;
  using IK = InputKind;
  const MM m = a.block->motor;
  const IK in = a.block->input;
  if (m == MM::Pmsm) runBlock<MM::Pmsm, IK::Voltage, kDrive>(a);
  else if (m == MM::FirstOrder && in == IK::Speed) runBlock<MM::FirstOrder, IK::Speed, kDrive>(a);
  else if (m == MM::FirstOrder && in == IK::Thrust) runBlock<MM::FirstOrder, IK::Thrust, kDrive>(a);
  else if (m == MM::FirstOrder && in == IK::Throttle) runBlock<MM::FirstOrder, IK::Throttle, kDrive>(a);
  else if (m == MM::Instant && in == IK::Speed) runBlock<MM::Instant, IK::Speed, kDrive>(a);
  else if (m == MM::Instant && in == IK::Thrust) runBlock<MM::Instant, IK::Thrust, kDrive>(a);
  else runBlock<MM::Instant, IK::Throttle, kDrive>(a);
}

void stepBlock(KernelArgs& a) {
  switch (a.drive) {
    case KernelDrive::Held: stepHeld<KernelDrive::Held>(a); break;
    case KernelDrive::HeldEach: stepHeld<KernelDrive::HeldEach>(a); break;
    case KernelDrive::Imposed: runBlock<MotorModel::FirstOrder, InputKind::Speed, KernelDrive::Imposed>(a); break;
  }
}

}  // namespace rb::batch::ROTORBENCH_BATCH_NS
