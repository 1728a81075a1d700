// Simulation runs: every shipped maneuver on every shipped vehicle; divergence stops with a
// reason and keeps the log; integrators agree.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "rotorbench/io/vehicle_file.hpp"
#include "rotorbench/sim/simulation.hpp"
#include "test_support.hpp"

using namespace rb;

TEST(Sim, EveryManeuverOnEveryVehicleWithoutDivergence) {
  const std::vector<std::string> vehicles = listPresets("vehicles");
  const std::vector<std::string> maneuvers = listPresets("maneuvers");
  ASSERT_GE(vehicles.size(), 1u);
  ASSERT_GE(maneuvers.size(), 8u);
  for (const std::string& vn : vehicles) {
    const Vehicle v = loadVehicle(vn);
    for (const std::string& mn : maneuvers) {
      Simulation sim;
      const std::string err = sim.init(v, loadManeuver(mn), RunOptions{});
      ASSERT_EQ(err, "") << vn << " / " << mn;
      const RunSummary s = runSimulation(&sim, nullptr);
      EXPECT_FALSE(s.diverged) << vn << " / " << mn << ": " << s.reason;
      EXPECT_TRUE(sim.finished()) << vn << " / " << mn;
      EXPECT_LT(s.peak_euler_rad.head<2>().maxCoeff(), 1.2) << vn << " / " << mn << " tilted past 70 deg";
    }
  }
}

TEST(Sim, OpenLoopRollDoubletRollsRightThenBack) {
  const Vehicle v = loadVehicle("enroute_qc730");
  Simulation sim;
  ASSERT_EQ(sim.init(v, loadManeuver("roll_doublet"), RunOptions{}), "");
  double p_max = 0, p_at_half = 0;
  while (sim.step()) {
    p_max = std::max(p_max, sim.state().omega_B()[0]);
    if (std::fabs(sim.time() - 1.2) < 5e-5) p_at_half = sim.state().omega_B()[0];
  }
  EXPECT_GT(p_at_half, 0.1);  // more thrust on the left first: positive roll rate
  // The reversed half removes the rate again: an equal-and-opposite torque impulse.
  EXPECT_LT(std::fabs(sim.state().omega_B()[0]), 0.1 * p_max);
  EXPECT_GT(quatToEuler321(sim.state().q_WB())[0], 0.0);  // left rolled right
  EXPECT_LT(std::fabs(sim.state().omega_B()[1]), 1e-6);  // symmetric vehicle: no pitch coupling
}

TEST(Sim, DivergingRunStopsWithReasonAndKeepsLog) {
  Vehicle v = loadVehicle("enroute_qc730");
  Maneuver m = loadManeuver("roll_doublet");
  m.segments[0].amplitude = 60.0;  // +-60 % of trim voltage: the vehicle tumbles
  m.duration_s = 10.0;
  Simulation sim;
  ASSERT_EQ(sim.init(v, m, RunOptions{}), "");
  const rbtest::ScratchDir dir("rb_sim");
  const std::string path = dir.path("diverge.csv");
  LogCsvWriter log;
  ASSERT_EQ(log.open(path, {{"vehicle", v.name}}, 4, v.motor.input, false), "");
  const RunSummary s = runSimulation(&sim, &log);
  log.close();
  EXPECT_TRUE(s.diverged);
  EXPECT_FALSE(s.reason.empty());
  EXPECT_LT(s.t_end_s, 10.0);
  const LogData d = readLogCsv(path);
  EXPECT_GT(d.rows, 100u);
  EXPECT_NEAR(d.col("t").back(), s.t_end_s, 1e-6);  // the last state before stopping is on disk
  for (double x : d.col("p")) EXPECT_TRUE(std::isfinite(x));
}

TEST(Sim, InputOutsideRangeStopsInsteadOfClamping) {
  Vehicle v = loadVehicle("enroute_qc730");
  Maneuver m = loadManeuver("roll_doublet");
  m.segments[0].amplitude = 500.0;  // 5x the trim voltage exceeds max_voltage
  Simulation sim;
  ASSERT_EQ(sim.init(v, m, RunOptions{}), "");
  runSimulation(&sim, nullptr);
  EXPECT_TRUE(sim.diverged());
  EXPECT_NE(sim.reason().find("outside its range"), std::string::npos) << sim.reason();
}

TEST(Sim, IntegratorsAgreeOnADoublet) {
  const Vehicle v = loadVehicle("enroute_qc730");
  const Maneuver m = loadManeuver("roll_doublet");
  State end[3];
  const IntegratorKind kinds[3] = {IntegratorKind::Rk4, IntegratorKind::Dopri5, IntegratorKind::Euler};
  for (int k = 0; k < 3; ++k) {
    Simulation sim;
    RunOptions o;
    o.integrator = kinds[k];
    ASSERT_EQ(sim.init(v, m, o), "");
    runSimulation(&sim, nullptr);
    ASSERT_FALSE(sim.diverged()) << sim.reason();
    end[k] = sim.state();
  }
  EXPECT_LT((end[0].omega_B() - end[1].omega_B()).norm(), 1e-7);
  EXPECT_LT((end[0].omega_B() - end[2].omega_B()).norm(), 1e-2);
  EXPECT_GT((end[0].omega_B() - end[2].omega_B()).norm(), (end[0].omega_B() - end[1].omega_B()).norm());
}

TEST(Sim, SensorLatencyDelaysTheLoggedRate) {
  Vehicle v = loadVehicle("enroute_qc730");
  v.effects.set(Effect::Sensor, true);
  v.effects.sensor_latency_s = 0.02;
  v.effects.sensor_cutoff_Hz = 0.0;
  Simulation sim;
  ASSERT_EQ(sim.init(v, loadManeuver("roll_doublet"), RunOptions{}), "");
  double t_true = -1, t_meas = -1;
  while (sim.step()) {
    if (t_true < 0 && sim.state().omega_B()[0] > 0.1) t_true = sim.time();
    if (t_meas < 0 && sim.measuredRates()[0] > 0.1) t_meas = sim.time();
  }
  EXPECT_NEAR(t_meas - t_true, 0.02, 2e-4);
}

TEST(Sim, NanDivergenceKeepsTheLastFiniteState) {
  // A battery that cannot carry the load makes the derivative NaN: the run stops with that
  // reason and the state (and so the last logged row) stays the last finite one.
  Vehicle v = loadVehicle("enroute_qc730");
  v.motor.input = InputKind::Duty;
  v.battery.enabled = true;
  v.battery.internal_resistance_ohm = 0.5;  // 25.2 V pack: at most 317 W; hover takes about 250 W
  Maneuver m = loadManeuver("hover");
  Segment up;  // +20 % duty on all motors asks for far more than the pack can give
  up.channel = Channel::Collective;
  up.amp = Segment::Amp::PercentOfTrim;
  up.amplitude = 20.0;
  up.t_start_s = 0.5;
  up.t_end_s = 5.0;
  m.segments.push_back(up);
  Simulation sim;
  const std::string err = sim.init(v, m, RunOptions{});
  if (!err.empty()) {
    EXPECT_NE(err.find("battery"), std::string::npos) << err;  // trim already sees it
    return;
  }
  runSimulation(&sim, nullptr);
  EXPECT_TRUE(sim.diverged());
  EXPECT_NE(sim.reason().find("battery cannot deliver"), std::string::npos) << sim.reason();
  EXPECT_TRUE(sim.state().x.allFinite());
  EXPECT_TRUE(sim.sample().omega_B_rad_s.allFinite());
}

TEST(Sim, ManualInputsOnTheLeftRollRightAndAssistedModeTracksASetpoint) {
  const Vehicle v = loadVehicle("enroute_qc730");
  Simulation sim;
  RunOptions o;
  o.duration_s = 100.0;
  ASSERT_EQ(sim.init(v, loadManeuver("hover"), o), "");
  RotorArray u = sim.trimResult().u;
  for (int i = 0; i < 4; ++i)
    if (v.rotors[static_cast<std::size_t>(i)].r_B_m[1] < 0) u[i] += 0.2;  // left motors +0.2 V
  sim.setManualInputs(u);
  EXPECT_EQ(sim.inputMode(), InputMode::Manual);
  for (int k = 0; k < 3000; ++k) ASSERT_TRUE(sim.step()) << sim.reason();
  EXPECT_GT(sim.state().omega_B()[0], 0.05);
  // Assisted: level out and hold 10 deg of roll.
  Setpoint sp;
  sp.euler_rad = Eigen::Vector3d(10.0 * kPi / 180, 0, 0);
  sp.hold_altitude = true;
  sp.altitude_m = -sim.state().p_W()[2];
  ASSERT_EQ(sim.setAssistedSetpoint(sp), "");
  for (int k = 0; k < 40000; ++k) ASSERT_TRUE(sim.step()) << sim.reason();
  EXPECT_NEAR(quatToEuler321(sim.state().q_WB())[0], sp.euler_rad[0], 0.01);
  sim.useManeuverInputs();
  EXPECT_EQ(sim.inputMode(), InputMode::Maneuver);
}

TEST(Sim, TheLimitChecksNameValueLimitAndTime) {
  // stateWithinLimits and inputsWithinRange on literal states and inputs (BatchSim uses them too).
  Model m;
  ASSERT_EQ(m.init(loadVehicle("crazyflie21_brushed")), "");
  State x = State::atRest(Eigen::Vector3d(0.0, 0.0, -1.0), 100.0);
  std::string why;
  EXPECT_TRUE(stateWithinLimits(m, x, 1.5, 200.0, &why));
  EXPECT_EQ(why, "");
  x.omega_B() = Eigen::Vector3d(0.0, 150.0, 200.0);  // |omega| = 250 rad/s
  EXPECT_FALSE(stateWithinLimits(m, x, 1.5, 200.0, &why));
  EXPECT_EQ(why.rfind("body rate 250 rad/s exceeds 200 rad/s at t = 1.5 s", 0), 0u) << why;
  x.omega_B().setZero();
  x.p_W()[2] = 0.01;
  x.v_W()[2] = 2.0;
  EXPECT_FALSE(stateWithinLimits(m, x, 2.0, 200.0, &why));
  EXPECT_EQ(why, "hit the ground at t = 2 s, vertical speed 2 m/s");
  x.p_W()[2] = -1.0;
  x.w()[2] = 1.01 * m.vehicle().prop.max_speed_rad_s;
  EXPECT_FALSE(stateWithinLimits(m, x, 0.25, 200.0, &why));
  EXPECT_EQ(why.rfind("rotor 3 speed ", 0), 0u) << why;
  RotorArray u = RotorArray::Constant(500.0);
  EXPECT_TRUE(inputsWithinRange(m, u, 0.0, &why));
  u[1] = -1.0;
  EXPECT_FALSE(inputsWithinRange(m, u, 0.5, &why));
  EXPECT_EQ(why.rfind("motor 2 input -1 (speed) is outside its range [0, ", 0), 0u) << why;
  u[1] = std::nan("");
  EXPECT_FALSE(inputsWithinRange(m, u, 0.5, &why));
}
