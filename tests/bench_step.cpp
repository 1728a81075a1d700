// Speed of the model (Google Benchmark): ns per RK4 step at dt 1e-4 s, nominal and with every
// effect on, and whole doublet runs. Real-time factor = 1e-4 s / (time per step), doublet runs
// per second = 1 s / (time per run); derived from the times rather than reported as rate
// counters, whose minimum over repetitions would be the slowest repetition's.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "rotorbench/integrators.hpp"
#include "rotorbench/motor.hpp"
#include "rotorbench/sim.hpp"
#include "rotorbench/trim.hpp"
#include "rotorbench/vehicle_io.hpp"

using namespace rb;

namespace {
Vehicle benchVehicle(bool all_effects) {
  Vehicle v = loadVehicle("enroute_qc730");
  if (all_effects) {
    for (Effect e : {Effect::Gyroscopic, Effect::RotorAccel, Effect::RateDamping, Effect::BodyDrag,
                     Effect::RotorDrag, Effect::ClimbInflow, Effect::GroundEffect})
      setEffect(&v, e, true);
  }
  return v;
}

void stepBench(benchmark::State& st, bool all_effects, IntegratorKind k) {
  Model m;
  if (!m.init(benchVehicle(all_effects)).empty()) st.SkipWithError("init");
  const TrimResult t = trim(m, 0.0, 10.0);
  State x = t.state;
  x.v_W() = Eigen::Vector3d(2.0, 0.5, -0.5);  // some airspeed so drag terms are exercised
  x.omega_B() = Eigen::Vector3d(0.1, -0.1, 0.05);
  Input u;
  u.u = t.u;
  const State x0 = x;
  long n = 0;
  for (auto _ : st) {
    // Restart from the same flight state every simulated second so the benchmark measures that
    // regime, not wherever 10^6 open-loop steps drift to.
    if (++n % 10000 == 0) x = x0;
    integrate(k, m, &x, u, 1e-4);
    benchmark::DoNotOptimize(x.x.data());
    benchmark::ClobberMemory();
  }
}

// A hand-written yardstick for the nominal model: the same vehicle (four rotors, algebraic PMSM
// current, gyroscopic and rotor-acceleration torques, diagonal inertia) written as one straight
// function with every constant folded, integrated by the same RK4 on the same state (its first
// 20 elements, as integrate() does for a quad without motor inductance). It has none of the
// model's switches, named terms or general geometry. Written as the floor of "ns per RK4 step";
// it executes fewer instructions than the model but, measured, now runs slower than it, so it
// is a same-run yardstick (machine speed varies between runs) and a check that the derivative
// it times is the model's. Not a product path: nothing else uses it.
struct MinimalQuad {
  double kT, kQ, J_r, inv_J_r, inv_m, m_g, i_per_V, i_per_w, tau_per_A;
  double x[4], y[4], spin[4];
  Eigen::Vector3d J, inv_J;
  double V[4];
  void operator()(const State::Vec& s, State::Vec* d) const {
    constexpr int iq = State::kQ, io = State::kOmega, iw = State::kW, iv = State::kV;  // block offsets
    const double qw = s[iq], qx = s[iq + 1], qy = s[iq + 2], qz = s[iq + 3];
    const double p = s[io], q = s[io + 1], r = s[io + 2];
    double Fz = 0, tx = 0, ty = 0, tz = 0, hz = 0, w_dot_i[4];
    for (int i = 0; i < 4; ++i) {
      const double w = s[iw + i], w2 = w * std::fabs(w);
      const double T = kT * w2, Q = kQ * w2;
      const double w_dot = (tau_per_A * (i_per_V * V[i] - i_per_w * w) - Q) * inv_J_r;
      Fz -= T;
      tx -= y[i] * T;
      ty += x[i] * T;
      tz += spin[i] * (Q + J_r * w_dot);
      hz -= spin[i] * J_r * w;
      w_dot_i[i] = w_dot;
    }
    // v_dot_W = g e3 + R_WB (0, 0, Fz) / m: only the third column of R_WB is needed.
    d->segment<3>(State::kP) = s.segment<3>(iv);
    (*d)[State::kCharge] = (*d)[State::kUnused0] = (*d)[State::kUnused1] = 0.0;
    (*d)[iv] = 2 * (qx * qz + qw * qy) * Fz * inv_m;
    (*d)[iv + 1] = 2 * (qy * qz - qw * qx) * Fz * inv_m;
    (*d)[iv + 2] = m_g * inv_m + (1 - 2 * (qx * qx + qy * qy)) * Fz * inv_m;
    (*d)[iq] = 0.5 * (-qx * p - qy * q - qz * r);
    (*d)[iq + 1] = 0.5 * (qw * p + qy * r - qz * q);
    (*d)[iq + 2] = 0.5 * (qw * q - qx * r + qz * p);
    (*d)[iq + 3] = 0.5 * (qw * r + qx * q - qy * p);
    (*d)[io] = (tx - q * hz - (J[2] - J[1]) * q * r) * inv_J[0];
    (*d)[io + 1] = (ty + p * hz - (J[0] - J[2]) * r * p) * inv_J[1];
    (*d)[io + 2] = tz * inv_J[2] - (J[1] - J[0]) * p * q * inv_J[2];
    for (int i = 0; i < 4; ++i) (*d)[iw + i] = w_dot_i[i];
    d->tail<State::kDim - State::kW - 4>().setZero();  // four unused rotor slots, the currents
  }
};

void BM_Rk4StepMinimalReference(benchmark::State& st) {
  const Vehicle v = benchVehicle(false);
  Model m;
  if (!m.init(v).empty()) st.SkipWithError("init");
  const TrimResult t = trim(m, 0.0, 10.0);
  const PmsmCoefficients c = PmsmCoefficients::of(v.motor);
  MinimalQuad f{v.prop.kT_N_s2, v.prop.kQ_N_m_s2, v.prop.rotor_inertia_kg_m2, 1.0 / v.prop.rotor_inertia_kg_m2,
                1.0 / v.mass_kg, v.mass_kg * kGravity_m_s2, c.i_per_V, c.i_per_w, c.tau_per_A, {}, {}, {},
                v.J_B_kg_m2.diagonal(), v.J_B_kg_m2.diagonal().cwiseInverse(), {}};
  for (int i = 0; i < 4; ++i) {
    f.x[i] = v.rotors[static_cast<std::size_t>(i)].r_B_m[0];
    f.y[i] = v.rotors[static_cast<std::size_t>(i)].r_B_m[1];
    f.spin[i] = v.rotors[static_cast<std::size_t>(i)].spin;
    f.V[i] = t.u[i];
  }
  State x = t.state;
  x.v_W() = Eigen::Vector3d(2.0, 0.5, -0.5);
  x.omega_B() = Eigen::Vector3d(0.1, -0.1, 0.05);
  // A floor only counts if it computes the same thing: its derivative must be the model's.
  State d_model, d_ref;
  Input u;
  u.u = t.u;
  m.derivative(x, u, &d_model);
  f(x.x, &d_ref.x);
  if ((d_model.x - d_ref.x).norm() > 1e-9 * d_model.x.norm()) st.SkipWithError("reference differs from the model");
  const State x0 = x;
  long n = 0;
  for (auto _ : st) {
    if (++n % 10000 == 0) x = x0;
    rk4StepHead<State::kW + 4>(f, x.x, 1e-4);  // as integrate() does for this vehicle
    x.q_WB().normalize();
    benchmark::DoNotOptimize(x.x.data());
    benchmark::ClobberMemory();
  }
}

void BM_Rk4StepNominal(benchmark::State& st) { stepBench(st, false, IntegratorKind::Rk4); }
void BM_Rk4StepAllEffects(benchmark::State& st) { stepBench(st, true, IntegratorKind::Rk4); }
void BM_EulerStepNominal(benchmark::State& st) { stepBench(st, false, IntegratorKind::Euler); }

void BM_RollDoubletRun(benchmark::State& st) {
  const Vehicle v = benchVehicle(false);
  const Maneuver man = loadManeuver("roll_doublet");
  for (auto _ : st) {
    Simulation sim;
    sim.init(v, man, RunOptions{});
    while (sim.step()) {
    }
    benchmark::DoNotOptimize(sim.state().x.data());
  }
}
}  // namespace

// The machine is shared: a neighbour's load slows single runs by up to 2x. Five repetitions
// report their median (the typical time) and their minimum (the least disturbed one, the best
// estimate of the code's own cost); compare cases within one run, as ratios.
static double minimumOf(const std::vector<double>& v) { return *std::min_element(v.begin(), v.end()); }
#define ROTORBENCH_BENCH(fn) BENCHMARK(fn)->Repetitions(5)->ReportAggregatesOnly(true)->ComputeStatistics("min", minimumOf)
ROTORBENCH_BENCH(BM_Rk4StepMinimalReference);
ROTORBENCH_BENCH(BM_Rk4StepNominal);
ROTORBENCH_BENCH(BM_Rk4StepAllEffects);
ROTORBENCH_BENCH(BM_EulerStepNominal);
ROTORBENCH_BENCH(BM_RollDoubletRun)->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
