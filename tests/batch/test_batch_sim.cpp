// BatchSim against the scalar engine it batches: N vehicles stepped together must end where N
// separate rb::integrate loops end (bit for bit on the vectorised lean path, whose kernel repeats
// the scalar arithmetic in the same order), whatever their parameters, motor models, threads or
// block layout; and against physics the engine does not share (a constant-thrust climb).
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>

#include "rotorbench/batch/batch_sim.hpp"
#include "rotorbench/io/vehicle_file.hpp"
#include "rotorbench/physics/integrators.hpp"
#include "rotorbench/sim/simulation.hpp"
#include "rotorbench/sim/trim.hpp"

using namespace rb;
using namespace rb::batch;

namespace {

// A preset with its mass, inertia and propeller scaled by up to 20 % (so that every lane of a
// block has its own constants), optionally with rate damping on.
Vehicle perturbed(const std::string& preset, std::mt19937* rng, bool damping) {
  Vehicle v = loadVehicle(preset);
  std::uniform_real_distribution<double> s(0.8, 1.2), e(1.0, 1.1);
  v.mass_kg *= s(*rng);
  // One scale for the inertia, and the roll and pitch moments up to 10 % more: still a rigid
  // body (J_z <= J_x + J_y, as a flat quad's nearly is equal).
  v.J_B_kg_m2 *= s(*rng);
  v.J_B_kg_m2(0, 0) *= e(*rng);
  v.J_B_kg_m2(1, 1) *= e(*rng);
  v.prop.kT_N_s2 *= s(*rng);
  v.prop.kQ_N_m_s2 *= s(*rng);
  v.rotors[1].thrust_scale = s(*rng);
  if (damping) {
    v.effects.rate_damping_N_m_s = Eigen::Vector3d(0.01, 0.012, 0.004) * s(*rng);
    v.effects.set(Effect::RateDamping, true);
  }
  return v;
}

// Inputs near each vehicle's trim, different per rotor, so that the vehicles roll, pitch and yaw.
std::vector<double> inputsNearTrim(const BatchSim& b, std::mt19937* rng, double spread) {
  std::uniform_real_distribution<double> s(1.0 - spread, 1.0 + spread);
  std::vector<double> u(static_cast<std::size_t>(b.size() * b.inputDim()), 0.0);
  for (int i = 0; i < b.size(); ++i)
    for (int r = 0; r < b.model(i).nRotors(); ++r)
      u[static_cast<std::size_t>(i * b.inputDim() + r)] = b.trimInputs(i)[r] * s(*rng);
  return u;
}

// The scalar reference: what rb::integrate does to vehicle i's state over n steps.
State scalarRun(const Model& m, State x, const std::vector<double>& u, int i, int k, long n, double dt) {
  Input in;
  for (int r = 0; r < m.nRotors(); ++r) in.u[r] = u[static_cast<std::size_t>(i * k + r)];
  for (long s = 0; s < n; ++s) integrate(IntegratorKind::Rk4, m, &x, in, dt);
  return x;
}

double maxAbsDiff(const State& a, const State& b) { return (a.x - b.x).cwiseAbs().maxCoeff(); }

// Steps a batch three times with fresh inputs and checks every vehicle against its scalar run.
void expectEqualsScalarRuns(const std::vector<Vehicle>& vs, const BatchOptions& o, double tol) {
  BatchSim b;
  ASSERT_EQ(b.init(vs, o), "");
  std::mt19937 rng(7);
  for (int call = 0; call < 3; ++call) {
    const std::vector<double> u = inputsNearTrim(b, &rng, 0.03);
    std::vector<State> want;
    for (int i = 0; i < b.size(); ++i)
      want.push_back(scalarRun(b.model(i), b.stateOf(i), u, i, b.inputDim(), 300, o.dt_s));
    ASSERT_EQ(b.step(u.data(), static_cast<std::size_t>(b.inputDim()), 300), 0);
    for (int i = 0; i < b.size(); ++i) {
      ASSERT_FALSE(b.diverged(i)) << b.reason(i);
      EXPECT_LE(maxAbsDiff(b.stateOf(i), want[static_cast<std::size_t>(i)]), tol)
          << "vehicle " << i << " (" << vs[static_cast<std::size_t>(i)].name << "), call " << call
          << (b.scalarReason(i).empty() ? ", vectorised" : ", scalar: " + b.scalarReason(i));
      EXPECT_EQ(b.steps(i), 300L * (call + 1));
    }
  }
}

}  // namespace

TEST(BatchSim, PmsmVehiclesEqualTheirScalarRunsBitForBit) {
  // 37 vehicles: two full blocks and a partial one (padding lanes must not disturb anything).
  std::mt19937 rng(1);
  std::vector<Vehicle> vs;
  for (int i = 0; i < 37; ++i) vs.push_back(perturbed("enroute_qc730", &rng, i % 3 == 0));
  BatchOptions o;
  BatchSim probe;
  ASSERT_EQ(probe.init(vs, o), "");
  EXPECT_EQ(probe.vectorisedCount(), 37) << probe.scalarReason(0);
  expectEqualsScalarRuns(vs, o, 0.0);
}

TEST(BatchSim, EveryMotorModelAndInputKindEqualsItsScalarRun) {
  std::mt19937 rng(2);
  struct Case {
    const char* preset;
    MotorModel model;
  };
  // Speed, throttle and thrust inputs; first-order and instant motors (fpv5 without its gimbal).
  for (const Case c : {Case{"crazyflie21_brushed", MotorModel::FirstOrder}, Case{"f450", MotorModel::FirstOrder},
                       Case{"fpv5_gimbal", MotorModel::FirstOrder}, Case{"iris", MotorModel::Instant},
                       Case{"f450", MotorModel::Instant}, Case{"fpv5_gimbal", MotorModel::Instant}}) {
    SCOPED_TRACE(std::string(c.preset) + " " + toString(c.model));
    std::vector<Vehicle> vs;
    for (int i = 0; i < 20; ++i) {
      Vehicle v = perturbed(c.preset, &rng, i % 2 == 0);
      v.effects.set(Effect::Gimbal, false);
      v.motor.model = c.model;
      vs.push_back(v);
    }
    BatchOptions o;
    o.dt_s = 2e-4;
    BatchSim probe;
    ASSERT_EQ(probe.init(vs, o), "");
    EXPECT_EQ(probe.vectorisedCount(), 20) << probe.scalarReason(0);
    expectEqualsScalarRuns(vs, o, 0.0);
  }
}

TEST(BatchSim, VehiclesOutsideTheKernelGoThroughTheEngineInTheSameCall) {
  // Body drag (not on the lean path) on vehicles 3 and 20: their two blocks step vehicle by
  // vehicle through rb::integrate, the other blocks stay vectorised.
  std::mt19937 rng(3);
  std::vector<Vehicle> vs;
  for (int i = 0; i < 40; ++i) {
    Vehicle v = perturbed("iris", &rng, false);
    if (i == 3 || i == 20) {
      v.effects.body_cda_m2 = Eigen::Vector3d(0.01, 0.01, 0.02);
      v.effects.set(Effect::BodyDrag, true);
    }
    vs.push_back(v);
  }
  BatchOptions o;
  BatchSim probe;
  ASSERT_EQ(probe.init(vs, o), "");
  static_assert(3 / kBlockLanes != 20 / kBlockLanes, "vehicles 3 and 20 are in two blocks");
  EXPECT_EQ(probe.vectorisedCount(), 40 - 2 * kBlockLanes);
  EXPECT_NE(probe.scalarReason(3).find("lean path"), std::string::npos) << probe.scalarReason(3);
  EXPECT_NE(probe.scalarReason(4).find("shares its block"), std::string::npos) << probe.scalarReason(4);
  EXPECT_EQ(probe.scalarReason(35), "");
  expectEqualsScalarRuns(vs, o, 0.0);
}

TEST(BatchSim, OneOrTwoThreadsGiveTheSameBits) {
  std::mt19937 rng(4);
  std::vector<Vehicle> vs;
  for (int i = 0; i < 70; ++i) vs.push_back(perturbed(i < 35 ? "enroute_qc730" : "crazyflie21_brushed", &rng, false));
  std::vector<State> end[2];
  for (int t = 0; t < 2; ++t) {
    BatchOptions o;
    o.threads = t + 1;
    BatchSim b;
    ASSERT_EQ(b.init(vs, o), "");
    EXPECT_EQ(b.threads(), t + 1);
    std::mt19937 urng(5);
    const std::vector<double> u = inputsNearTrim(b, &urng, 0.02);
    b.step(u.data(), static_cast<std::size_t>(b.inputDim()), 500);
    for (int i = 0; i < b.size(); ++i) end[t].push_back(b.stateOf(i));
  }
  for (std::size_t i = 0; i < end[0].size(); ++i) EXPECT_EQ(maxAbsDiff(end[0][i], end[1][i]), 0.0) << i;
}

TEST(BatchSim, AConstantThrustClimbIsTheAnalyticParabola) {
  // Instant motors at 1.1x hover speed on a level, non-rotating vehicle: thrust 1.21 m g along
  // -z_W, so z(t) = z0 - 0.21 g t^2 / 2 exactly (RK4 integrates a constant acceleration
  // exactly); the vehicles at hover speed stay put.
  Vehicle v = loadVehicle("iris");
  v.motor.model = MotorModel::Instant;
  v.effects.set(Effect::Gyroscopic, false);
  std::vector<Vehicle> vs(16, v);
  BatchOptions o;
  o.dt_s = 1e-3;
  BatchSim b;
  ASSERT_EQ(b.init(vs, o), "");
  std::vector<double> u(static_cast<std::size_t>(16 * b.inputDim()));
  for (int i = 0; i < 16; ++i)
    for (int r = 0; r < 4; ++r) u[static_cast<std::size_t>(i * 4 + r)] = b.trimInputs(i)[r] * (i % 2 ? 1.1 : 1.0);
  const double z0 = b.stateOf(0).p_W()[2];
  ASSERT_EQ(b.step(u.data(), 4, 1000), 0);
  const double t = 1.0, a = 0.21 * kGravity_m_s2;
  for (int i = 0; i < 16; ++i) {
    const State s = b.stateOf(i);
    const double want = i % 2 ? z0 - 0.5 * a * t * t : z0;
    EXPECT_NEAR(s.p_W()[2], want, 1e-9) << i;
    EXPECT_NEAR(s.v_W()[2], i % 2 ? -a * t : 0.0, 1e-9) << i;
    EXPECT_NEAR(s.omega_B().norm(), 0.0, 1e-12) << i;
  }
}

TEST(BatchSim, ADivergingVehicleStopsWithTheEnginesReasonAndTheOthersGoOn) {
  // Vehicle 5's rotors at full voltage spin past propeller.max_speed; the others fly on and
  // still equal their scalar runs.
  std::mt19937 rng(6);
  std::vector<Vehicle> vs;
  for (int i = 0; i < 16; ++i) vs.push_back(perturbed("enroute_qc730", &rng, false));
  BatchOptions o;
  BatchSim b;
  ASSERT_EQ(b.init(vs, o), "");
  std::vector<double> u(16 * 4);
  for (int i = 0; i < 16; ++i)
    for (int r = 0; r < 4; ++r) u[static_cast<std::size_t>(i * 4 + r)] = b.trimInputs(i)[r];
  for (int r = 0; r < 4; ++r) u[5 * 4 + r] = b.model(5).vehicle().motor.max_voltage_V;
  // The scalar engine's verdict on vehicle 5, stepped as Simulation steps.
  State x = b.stateOf(5);
  Input in;
  for (int r = 0; r < 4; ++r) in.u[r] = u[5 * 4 + r];
  long steps = 0;
  std::string why;
  for (;;) {
    integrate(IntegratorKind::Rk4, b.model(5), &x, in, o.dt_s);
    ++steps;
    if (!stateWithinLimits(b.model(5), x, double(steps) * o.dt_s, o.max_body_rate_rad_s, &why)) break;
    ASSERT_LT(steps, 100000) << "the reference never diverged";
  }
  const State other = scalarRun(b.model(6), b.stateOf(6), u, 6, 4, 20000, o.dt_s);
  EXPECT_EQ(b.step(u.data(), 4, 20000), 1);
  EXPECT_TRUE(b.diverged(5));
  EXPECT_EQ(b.reason(5), why);
  EXPECT_NE(why.find("exceeds propeller.max_speed"), std::string::npos) << why;
  EXPECT_EQ(b.steps(5), steps);
  EXPECT_EQ(maxAbsDiff(b.stateOf(5), x), 0.0);
  EXPECT_FALSE(b.diverged(6));
  EXPECT_EQ(b.steps(6), 20000);
  EXPECT_EQ(maxAbsDiff(b.stateOf(6), other), 0.0);
  // A stopped vehicle stays stopped.
  EXPECT_EQ(b.step(u.data(), 4, 10), 0);
  EXPECT_EQ(b.steps(5), steps);
}

TEST(BatchSim, AnInputOutOfRangeIsRefusedBeforeAnythingMoves) {
  std::vector<Vehicle> vs(3, loadVehicle("crazyflie21_brushed"));
  BatchSim b;
  ASSERT_EQ(b.init(vs, BatchOptions{}), "");
  std::vector<double> u(12);
  for (int i = 0; i < 3; ++i)
    for (int r = 0; r < 4; ++r) u[static_cast<std::size_t>(i * 4 + r)] = b.trimInputs(i)[r];
  u[2 * 4 + 3] = -1.0;
  const State before = b.stateOf(0);
  try {
    b.step(u.data(), 4, 10);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("vehicle 2 (crazyflie21_brushed): motor 4 input -1"), std::string::npos) << e.what();
  }
  EXPECT_EQ(maxAbsDiff(b.stateOf(0), before), 0.0);
  EXPECT_EQ(b.steps(0), 0);
  u[2 * 4 + 3] = std::nan("");
  EXPECT_THROW(b.step(u.data(), 4, 10), std::invalid_argument);
  EXPECT_THROW(b.step(u.data(), 3, 10), std::invalid_argument);  // rows too short
}

TEST(BatchSim, InitRefusesWhatItCannotStepWithOneLine) {
  BatchSim a;
  EXPECT_EQ(a.init({}, BatchOptions{}), "a batch needs at least one vehicle");
  Vehicle bad = loadVehicle("iris");
  bad.mass_kg = -1.0;
  BatchSim b;
  const std::string why = b.init({loadVehicle("iris"), bad}, BatchOptions{});
  EXPECT_EQ(why.rfind("vehicle 1 (iris): ", 0), 0u) << why;
  BatchOptions o;
  o.dt_s = 0.0;
  BatchSim c;
  EXPECT_EQ(c.init({loadVehicle("iris")}, o), "dt must be positive and finite");
}

TEST(BatchSim, TheStateIsStructureOfArraysWithTheStrideItReports) {
  std::vector<Vehicle> vs(20, loadVehicle("iris"));
  BatchSim b;
  ASSERT_EQ(b.init(vs, BatchOptions{}), "");
  EXPECT_EQ(b.stride() % kBlockLanes, 0u);
  EXPECT_GE(b.stride(), 20u);
  State s = b.stateOf(7);
  s.p_W() = Eigen::Vector3d(1.0, 2.0, -30.0);
  b.setStateOf(7, s);
  EXPECT_EQ(b.state()[State::kP * b.stride() + 7], 1.0);
  EXPECT_EQ(b.state()[(State::kP + 2) * b.stride() + 7], -30.0);
  EXPECT_EQ(b.state()[State::kQ * b.stride() + 7], 1.0);  // level: q_WB = (1, 0, 0, 0)
}

// stepEach: one RK4 step per vehicle, each of its own size and from its own time, with held
// inputs or with the rotor speeds imposed on a line, equals rb::integrate or
// rk4StepImposedSpeeds of that size on each vehicle bit for bit, on every kernel variant this
// CPU runs; a vehicle given no step stays bit for bit, and one driven to a non-finite state
// stops with a reason while the others go on.
TEST(BatchSim, StepEachEqualsEachVehiclesOwnScalarStep) {
  for (const bool imposed : {false, true})
    for (const Isa isa : {Isa::Baseline, Isa::Avx2, Isa::Avx512}) {
      if (!cpuRuns(isa)) continue;
      std::mt19937 rng(11);
      std::vector<Vehicle> vs;
      for (int i = 0; i < 19; ++i) {
        Vehicle v = perturbed("crazyflie21_brushed", &rng, i % 2 == 1);
        if (imposed) {
          v.motor.model = MotorModel::FirstOrder;
          v.motor.input = InputKind::Speed;
          v.motor.tau_up_s = v.motor.tau_down_s = 1.0;
        }
        vs.push_back(v);
      }
      BatchOptions o;
      o.auto_isa = false;
      o.isa = isa;
      o.threads = 2;
      BatchSim b;
      ASSERT_EQ(b.init(vs, o), "");
      ASSERT_EQ(b.vectorisedCount(), 19) << b.scalarReason(0);
      const std::string what = std::string(imposed ? "imposed" : "held") + " " + toString(isa);
      std::uniform_real_distribution<double> s(0.9, 1.1);
      const int n = b.size();
      std::vector<double> t(n), h(n);
      std::vector<SpeedLine> lines(static_cast<std::size_t>(n));
      EachStep e;
      e.t_s = t.data();
      e.h_s = h.data();
      std::vector<double> u;
      if (imposed) e.lines = lines.data();
      const int stay = 5, blow = 12;
      for (int call = 0; call < 20; ++call) {
        u = inputsNearTrim(b, &rng, 0.05);
        if (!imposed) u[static_cast<std::size_t>(blow * b.inputDim())] = 1e200;  // thrust overflows
        e.u = u.data();
        e.row_stride = static_cast<std::size_t>(b.inputDim());
        std::vector<State> want;
        for (int i = 0; i < n; ++i) {
          t[i] = 0.01 * call + 1e-4 * i;
          h[i] = i == stay ? 0.0 : 1e-3 * s(rng);
          SpeedLine& l = lines[static_cast<std::size_t>(i)];
          for (int r = 0; r < 4; ++r) {
            l.w_a[r] = b.trimInputs(i)[r] * s(rng);
            l.w_b[r] = b.trimInputs(i)[r] * s(rng);
          }
          l.t_a_s = t[i] - 2e-3;
          l.span_s = 5e-3;
          l.offset_s = 1e-3;
          l.tau_s = 1.0;
          State x = b.stateOf(i);
          if (h[i] > 0.0) {
            Input in;
            for (int r = 0; r < 4; ++r) in.u[r] = u[static_cast<std::size_t>(i * b.inputDim() + r)];
            if (imposed) rk4StepImposedSpeeds(b.model(i), l, &x, t[i], h[i]);
            else integrate(IntegratorKind::Rk4, b.model(i), &x, in, h[i]);
          }
          want.push_back(x);
        }
        const State before_blow = b.stateOf(blow);
        const int stopped = b.stepEach(e);
        EXPECT_EQ(stopped, !imposed && call == 0 ? 1 : 0) << what;
        for (int i = 0; i < n; ++i) {
          if (!imposed && i == blow) {
            ASSERT_TRUE(b.diverged(i)) << what;
            EXPECT_NE(b.reason(i).find("NaN/Inf"), std::string::npos) << b.reason(i);
            EXPECT_EQ(maxAbsDiff(b.stateOf(i), before_blow), 0.0) << what << ": the last finite state is kept";
            continue;
          }
          ASSERT_FALSE(b.diverged(i)) << what << " " << b.reason(i);
          EXPECT_EQ(maxAbsDiff(b.stateOf(i), want[static_cast<std::size_t>(i)]), 0.0) << what << " vehicle " << i;
        }
      }
      EXPECT_EQ(b.steps(stay), 0L);
      EXPECT_EQ(b.steps(0), 20L);
    }
}

// A batch of copies of one vehicle: the model is resolved once and every copy steps as that
// vehicle does; without trim the state is zero until the caller sets it.
TEST(BatchSim, CopiesOfOneVehicleStepAsThatVehicle) {
  const Vehicle v = loadVehicle("crazyflie21_brushed");
  BatchOptions o;
  o.trim = false;
  BatchSim b;
  ASSERT_EQ(b.init(v, 11, o), "");
  ASSERT_EQ(b.size(), 11);
  EXPECT_EQ(b.stateOf(7).x.norm(), 0.0);
  Model m;
  ASSERT_EQ(m.init(v), "");
  const TrimResult tr = trim(m, 0.0, 5.0);
  ASSERT_TRUE(tr.ok);
  for (int i = 0; i < b.size(); ++i) b.setStateOf(i, tr.state);
  std::vector<double> u;
  for (int i = 0; i < b.size(); ++i)
    for (int r = 0; r < 4; ++r) u.push_back(tr.u[r] * (1.0 + 0.01 * (i % 3) * (r == 0 ? 1 : 0)));
  ASSERT_EQ(b.step(u.data(), 4, 200), 0);
  for (int i = 0; i < b.size(); ++i)
    EXPECT_EQ(maxAbsDiff(b.stateOf(i), scalarRun(m, tr.state, u, i, 4, 200, o.dt_s)), 0.0) << "copy " << i;
}
