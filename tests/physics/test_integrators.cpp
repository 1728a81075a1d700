// Integrators: measured convergence order on an analytic problem and on the full model.
#include <gtest/gtest.h>

#include <cmath>

#include "rotorbench/physics/integrators.hpp"
#include "test_util.hpp"

using namespace rb;

namespace {
using Vec2 = Eigen::Vector2d;
// Harmonic oscillator x'' = -x: exact solution (cos t, -sin t).
double oscillatorError(int method, double h) {
  Vec2 x(1.0, 0.0);
  const auto f = [](const Vec2& y, Vec2* yd) { *yd = Vec2(y[1], -y[0]); };
  const int n = static_cast<int>(std::lround(2.0 / h));
  for (int i = 0; i < n; ++i) method == 4 ? rk4Step(f, x, h) : eulerStep(f, x, h);
  return (x - Vec2(std::cos(2.0), -std::sin(2.0))).norm();
}
double order(double e_coarse, double e_fine) { return std::log2(e_coarse / e_fine); }

// Full model: a maneuvering quadrotor (rates, rotor lag, gyroscopics), error against a fine
// Dormand-Prince reference after 0.5 s.
State modelRun(IntegratorKind k, double dt) {
  Vehicle v = rbtest::quadX(MotorModel::FirstOrder, InputKind::Speed);
  Model m;
  EXPECT_EQ(m.init(v), "");
  State s = State::atRest(Eigen::Vector3d(0, 0, -10), 990);
  s.omega_B() = Eigen::Vector3d(1.0, -0.5, 0.3);
  Input u;
  u.u.head(4) << 1040, 980, 1000, 960;
  Dopri5Stats st;
  Dopri5Options o;
  o.rtol = 1e-13;
  o.atol = 1e-14;
  const long n = std::lround(0.5 / dt);
  for (long i = 0; i < n; ++i) integrate(k, m, &s, u, dt, &st, o);
  return s;
}
}  // namespace

TEST(Integrators, Rk4IsFourthOrderEulerFirstOnOscillator) {
  const double r4 = order(oscillatorError(4, 0.02), oscillatorError(4, 0.01));
  const double r1 = order(oscillatorError(1, 0.002), oscillatorError(1, 0.001));
  EXPECT_NEAR(r4, 4.0, 0.1);
  EXPECT_NEAR(r1, 1.0, 0.05);
}

TEST(Integrators, MeasuredOrderOnTheFullModel) {
  const State ref = modelRun(IntegratorKind::Dopri5, 1e-3);
  const auto err = [&](IntegratorKind k, double dt) {
    const State s = modelRun(k, dt);
    return (s.x - ref.x).head(13).norm();
  };
  const double r4 = order(err(IntegratorKind::Rk4, 4e-3), err(IntegratorKind::Rk4, 2e-3));
  const double r1 = order(err(IntegratorKind::Euler, 2e-4), err(IntegratorKind::Euler, 1e-4));
  EXPECT_NEAR(r4, 4.0, 0.3);
  EXPECT_NEAR(r1, 1.0, 0.1);
}

TEST(Integrators, Dopri5MeetsItsToleranceAndAdapts) {
  Vec2 x(1.0, 0.0);
  const auto f = [](const Vec2& y, Vec2* yd) { *yd = Vec2(y[1], -y[0]); };
  Dopri5Stats st;
  Dopri5Options o;
  o.rtol = 1e-10;
  o.atol = 1e-12;
  dopri5Advance(f, x, 2.0, o, &st);
  EXPECT_FALSE(st.failed);
  EXPECT_LT((x - Vec2(std::cos(2.0), -std::sin(2.0))).norm(), 1e-8);
  EXPECT_GT(st.accepted, 5);
}

TEST(Integrators, QuaternionStaysUnitAfterEveryStep) {
  Vehicle v = rbtest::quadX();
  Model m;
  ASSERT_EQ(m.init(v), "");
  State s = State::atRest(Eigen::Vector3d(0, 0, -100));
  s.omega_B() = Eigen::Vector3d(10, -7, 4);
  const Input off;
  for (int k = 0; k < 10000; ++k) {
    integrate(IntegratorKind::Rk4, m, &s, off, 1e-3);
    ASSERT_NEAR(s.q_WB().norm(), 1.0, 1e-14);
  }
}

TEST(Integrators, Rk4OnTheLiveStatePrefixEqualsFullRk4BitForBit) {
  // integrate() takes RK4 on the first Model::liveStateDim() elements for quads without motor
  // inductance. That is only sound if every element past it has zero derivative; then both give
  // the same state bit for bit. Checked over 2 s of a rolling, climbing flight with every effect.
  for (const auto& [model, input] : {std::pair{MotorModel::FirstOrder, InputKind::Speed},
                                     std::pair{MotorModel::Pmsm, InputKind::Voltage}}) {
    Vehicle v = rbtest::quadX(model, input);
    rbtest::enableEveryFreeFlightEffect(&v);
    Model m;
    ASSERT_EQ(m.init(v), "");
    ASSERT_EQ(m.liveStateDim(), State::kW + 4);
    State a = State::atRest(Eigen::Vector3d(0, 0, -0.4));
    a.v_W() = Eigen::Vector3d(1.0, 0.5, -2.0);
    a.omega_B() = Eigen::Vector3d(1.0, -0.5, 0.2);
    Input u;
    rbtest::spinQuadRotors(model, &a, &u);
    State b = a;
    const auto f = [&m, &u](const State::Vec& y, State::Vec* yd) {
      m.derivative(reinterpret_cast<const State&>(y), u, reinterpret_cast<State*>(yd));
    };
    for (int k = 0; k < 20000; ++k) {
      rk4Step(f, a.x, 1e-4);
      m.project(&a, u);
      integrate(IntegratorKind::Rk4, m, &b, u, 1e-4);
    }
    EXPECT_TRUE(a.x.allFinite());
    EXPECT_GT((a.x - State::atRest(Eigen::Vector3d(0, 0, -0.4)).x).norm(), 1.0);  // it moved
    for (int i = 0; i < State::kDim; ++i) EXPECT_EQ(a.x[i], b.x[i]) << "element " << i;
  }
  // Motor inductance makes the currents states, more rotors the other slots.
  Vehicle L = rbtest::quadX(MotorModel::Pmsm, InputKind::Voltage);
  L.motor.inductance_H = 1e-5;
  Model ml;
  ASSERT_EQ(ml.init(L), "");
  EXPECT_EQ(ml.liveStateDim(), State::kIq + 4);
}

// Imposed rotor speeds: four equal speeds on a line w(t) = w_a + (t - offset - t_a) dw / span on a
// level quad at rest give the vertical climb v_z(t) = g t - (4 kT / m) int w^2 dt, a cubic in t,
// and z a quartic: RK4 integrates both exactly (its error term is the fifth derivative), so
// after any number of steps the state is the analytic one to round-off, but only if every stage
// takes its speeds at its own time (midpoint speeds for all stages would miss by h^2 terms).
TEST(Integrators, ImposedSpeedsClimbIsTheAnalyticPolynomial) {
  Vehicle v = rbtest::quadX(MotorModel::FirstOrder, InputKind::Speed);
  v.motor.tau_up_s = v.motor.tau_down_s = 1.0;
  Model m;
  ASSERT_EQ(m.init(v), "");
  SpeedLine line;
  line.w_a.head(4).setConstant(1200.0);
  line.w_b.head(4).setConstant(1500.0);
  line.t_a_s = 0.3;
  line.span_s = 0.8;
  line.offset_s = 0.05;
  line.tau_s = 1.0;
  const double a = 1200.0, b = 300.0 / 0.8;  // w = a + b (t - 0.35)
  const double t0 = 0.35, h = 0.013;
  State x = State::atRest(Eigen::Vector3d(0, 0, -10), 0.0);
  for (int n = 0; n < 40; ++n) rk4StepImposedSpeeds(m, line, &x, t0 + n * h, h);
  const double T = 40 * h, c = 4.0 * v.prop.kT_N_s2 / v.mass_kg;
  // int_0^T (a + b s)^2 ds and its integral
  const double vz = kGravity_m_s2 * T - c * (a * a * T + a * b * T * T + b * b * T * T * T / 3.0);
  const double dz = kGravity_m_s2 * T * T / 2.0 - c * (a * a * T * T / 2.0 + a * b * T * T * T / 3.0 + b * b * T * T * T * T / 12.0);
  EXPECT_NEAR(x.v_W()[2], vz, 1e-12 * std::fabs(vz) + 1e-12);
  EXPECT_NEAR(x.p_W()[2], -10.0 + dz, 1e-12);
  EXPECT_LT(x.v_W()[2], -10.0) << "a real climb (about 30 m/s up), not a trivial one";
  // After the step the speeds are the line's at the step's end, and nothing rotates.
  for (int i = 0; i < 4; ++i) EXPECT_DOUBLE_EQ(x.w()[i], a + b * T);
  EXPECT_LE(x.omega_B().norm(), 1e-12);
}
