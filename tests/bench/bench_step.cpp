// Speed of the model (Google Benchmark): ns per RK4 step at dt 1e-4 s, nominal and with every
// effect on, and whole doublet runs. Real-time factor = 1e-4 s / (time per step), doublet runs
// per second = 1 s / (time per run); derived from the times rather than reported as rate
// counters, whose minimum over repetitions would be the slowest repetition's.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <exception>
#include <string>
#include <vector>

#include "rotorbench/batch/batch_sim.hpp"
#include "rotorbench/diagnose/replay.hpp"
#include "rotorbench/io/log_import.hpp"
#include "rotorbench/io/vehicle_file.hpp"
#include "rotorbench/physics/integrators.hpp"
#include "rotorbench/physics/motor.hpp"
#include "rotorbench/sim/simulation.hpp"
#include "rotorbench/sim/trim.hpp"
#include "physics/minimal_quad.hpp"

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

// The hand-written yardstick (physics/minimal_quad.hpp): the same nominal vehicle as one straight
// function. Timed beside the model in the same run (machine speed varies between runs); the
// test physics/test_model checks that its derivative is the model's.
void BM_Rk4StepMinimalReference(benchmark::State& st) {
  const Vehicle v = benchVehicle(false);
  Model m;
  if (!m.init(v).empty()) st.SkipWithError("init");
  const TrimResult t = trim(m, 0.0, 10.0);
  const rbtest::MinimalQuad f = rbtest::MinimalQuad::of(v, t.u.head<4>());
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

// Batched RK4 (batch/batch_sim.hpp): n vehicles of one preset, masses spread by 1 % steps so that
// every lane has its own constants, 100 steps per call at their hover trims. The counter
// vehicle_step is the time per vehicle-step (an inverted rate: its minimum over repetitions is
// the fastest one), beside BM_Rk4StepNominal's time per scalar step in the same run.
void batchBench(benchmark::State& st, const char* preset, double dt, int n, int threads, rb::batch::Isa isa) {
  if (!rb::batch::cpuRuns(isa)) {
    st.SkipWithError("this CPU does not run the kernel");
    return;
  }
  const Vehicle v0 = loadVehicle(preset);
  std::vector<Vehicle> vs;
  for (int i = 0; i < n; ++i) {
    Vehicle v = v0;
    v.mass_kg *= 1.0 + 0.001 * (i % 100);
    vs.push_back(v);
  }
  rb::batch::BatchOptions o;
  o.dt_s = dt;
  o.threads = threads;
  o.auto_isa = false;
  o.isa = isa;
  rb::batch::BatchSim b;
  if (!b.init(vs, o).empty() || b.vectorisedCount() != n) st.SkipWithError("init");
  std::vector<double> u(static_cast<std::size_t>(n) * 4);
  for (int i = 0; i < n; ++i)
    for (int r = 0; r < 4; ++r) u[static_cast<std::size_t>(i) * 4 + static_cast<std::size_t>(r)] = b.trimInputs(i)[r];
  std::vector<State> x0;
  for (int i = 0; i < n; ++i) x0.push_back(b.stateOf(i));
  constexpr long kSteps = 100;
  long calls = 0;
  for (auto _ : st) {
    if (++calls % 100 == 0)  // back to trim every 10^4 steps, as the scalar benchmark restarts
      for (int i = 0; i < n; ++i) b.setStateOf(i, x0[static_cast<std::size_t>(i)]);
    b.step(u.data(), 4, kSteps);
    benchmark::DoNotOptimize(b.state());
    benchmark::ClobberMemory();
  }
  st.counters["vehicle_step"] = benchmark::Counter(double(n) * kSteps, benchmark::Counter::kIsIterationInvariantRate |
                                                                           benchmark::Counter::kInvert);
}
void BM_BatchRk4StepNominal_1024_1thread(benchmark::State& st) {
  batchBench(st, "enroute_qc730", 1e-4, 1024, 1, rb::batch::bestIsa());
}
void BM_BatchRk4StepNominal_1024_1thread_Avx2(benchmark::State& st) {
  batchBench(st, "enroute_qc730", 1e-4, 1024, 1, rb::batch::Isa::Avx2);
}
void BM_BatchRk4StepNominal_1024_1thread_Baseline(benchmark::State& st) {
  batchBench(st, "enroute_qc730", 1e-4, 1024, 1, rb::batch::Isa::Baseline);
}
void BM_BatchRk4StepNominal_1024_2threads(benchmark::State& st) {
  batchBench(st, "enroute_qc730", 1e-4, 1024, 2, rb::batch::bestIsa());
}
// RotorPy's batched mode is quoted at 1000 drones, RK4 at 100 Hz: the same here with a
// first-order-lag vehicle (iris, tau 0.05 s, stable at dt = 0.01 s).
void BM_BatchRk4Step100Hz_1000_1thread(benchmark::State& st) {
  batchBench(st, "iris", 1e-2, 1000, 1, rb::batch::bestIsa());
}

// The diagnosis's multiple-shooting replay (diagnose/replay.hpp) of a real Crazyflie flight,
// driven by its measured rotor speeds: its 0.5 s windows as the vehicles of one batch, vectorised
// or each through the scalar engine (the same bits). Time per replay of the whole log.
void windowsBench(benchmark::State& st, bool vectorise) {
  const std::string file = std::string(ROTORBENCH_DATA_DIR) + "/crazyflie/brushed_jana00.csv";
  ImportedLog cf;
  try {
    cf = importLog(file, "crazyflie");
  } catch (const std::exception& e) {
    st.SkipWithError((std::string("needs ../shared/data: ") + e.what()).c_str());
    return;
  }
  const Vehicle v = loadVehicle("crazyflie21_brushed");
  rb::diag::OutputErrorOptions o;
  o.vectorise = vectorise;
  rb::diag::ReplayReport rep;
  for (auto _ : st) {
    const rb::diag::Prediction p = rb::diag::outputError(v, cf.log, o, &rep);
    benchmark::DoNotOptimize(p.predicted.size());
  }
  st.counters["windows"] = rep.windows_run;
  st.counters["vectorised"] = rep.windows_vectorised;
  st.counters["rows"] = double(rep.rows);
}
void BM_OutputErrorWindows_Vectorised(benchmark::State& st) { windowsBench(st, true); }
void BM_OutputErrorWindows_Scalar(benchmark::State& st) { windowsBench(st, false); }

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
ROTORBENCH_BENCH(BM_BatchRk4StepNominal_1024_1thread)->Unit(benchmark::kMicrosecond);
ROTORBENCH_BENCH(BM_BatchRk4StepNominal_1024_1thread_Avx2)->Unit(benchmark::kMicrosecond);
ROTORBENCH_BENCH(BM_BatchRk4StepNominal_1024_1thread_Baseline)->Unit(benchmark::kMicrosecond);
ROTORBENCH_BENCH(BM_BatchRk4StepNominal_1024_2threads)->Unit(benchmark::kMicrosecond);
ROTORBENCH_BENCH(BM_BatchRk4Step100Hz_1000_1thread)->Unit(benchmark::kMicrosecond);
ROTORBENCH_BENCH(BM_OutputErrorWindows_Vectorised)->Unit(benchmark::kMillisecond);
ROTORBENCH_BENCH(BM_OutputErrorWindows_Scalar)->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
