// Scripted UI test: drives the real application loop (window, ImGui frame, panels, render) frame
// by frame under Xvfb, changing the workbench the way the panels do, and reads the sim state.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>

#include "app.hpp"
#include "panels.hpp"
#include "rotorbench/io/vehicle_file.hpp"
#include "test_data.hpp"

namespace {

rbui::AppOptions scriptedOptions(const std::string& vehicle) {
  rbui::AppOptions o;
  o.vehicle = vehicle;
  o.hidden = true;
  o.persist = false;
  o.frame_dt_s = 1.0 / 60.0;
  o.width = 1280;
  o.height = 800;
  return o;
}

double peakRollRateDuring(rbui::App& app, const std::string& maneuver, int frames) {
  EXPECT_EQ(app.bench().startManeuver(maneuver), "");
  double peak = 0.0;
  for (int f = 0; f < frames && app.frame(); ++f)
    peak = std::max(peak, std::fabs(app.bench().sim().state().omega_B()[0]));
  return peak;
}

}  // namespace

class GuiScripted : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string err = app.init(scriptedOptions("enroute_qc730"));
    if (!err.empty()) GTEST_SKIP() << "no display: " << err;
  }
  void TearDown() override { app.shutdown(); }
  rbui::App app;
};

TEST_F(GuiScripted, RaisingTheLeftMotorSlidersRollsRight) {
  rbui::Workbench& wb = app.bench();
  wb.setDrive(rbui::Drive::Sliders);
  const rb::Vehicle& v = wb.sim().model().vehicle();
  for (int f = 0; f < 10; ++f) ASSERT_TRUE(app.frame());
  EXPECT_NEAR(wb.sim().state().omega_B().norm(), 0.0, 1e-9);  // trimmed sliders: hover holds
  for (int i = 0; i < v.n_rotors; ++i)
    if (v.rotors[static_cast<std::size_t>(i)].r_B_m[1] < 0) wb.slider_u[i] += 0.2;  // left motors +0.2 V
  for (int f = 0; f < 30; ++f) ASSERT_TRUE(app.frame());
  EXPECT_GT(wb.sim().state().omega_B()[0], 0.05);
  EXPECT_NEAR(wb.sim().time(), 40.0 / 60.0, 1.01e-4);  // 1x at 60 frames per second, within a step
  // The roll-rate history the plot draws has followed.
  EXPECT_GT(wb.history().rates[0].v(wb.history().rates[0].size() - 1), 2.0);  // deg/s
}

TEST_F(GuiScripted, RunningAManeuverPresetCompletesIt) {
  rbui::Workbench& wb = app.bench();
  ASSERT_EQ(wb.startManeuver("roll_step_cl"), "");
  int frames = 0;
  while (!wb.sim().finished() && frames < 1000 && app.frame()) ++frames;
  EXPECT_TRUE(wb.sim().finished()) << wb.status();
  EXPECT_NEAR(frames / 60.0, wb.sim().maneuver().duration_s, 0.05);
  ASSERT_TRUE(wb.lastResult().valid);
  ASSERT_EQ(wb.lastResult().metrics.size(), 1u);
  EXPECT_LT(wb.lastResult().metrics[0].metrics.rise_time_s, 1.0);
  EXPECT_TRUE(app.frame());  // the UI keeps running after the maneuver
}

TEST_F(GuiScripted, TogglingAnEffectChangesTheResponse) {
  rbui::Workbench& wb = app.bench();
  const double plain = peakRollRateDuring(app, "roll_doublet", 150);
  ASSERT_EQ(wb.setEffect(rb::Effect::RateDamping, true), "");
  const double damped = peakRollRateDuring(app, "roll_doublet", 150);
  EXPECT_GT(plain, 0.1);
  EXPECT_LT(damped, 0.99 * plain);
}

TEST_F(GuiScripted, GimbalRingInertiaSlowsTheRollResponse) {
  // Seed 002: with the gimbal rings' inertia the roll response is slower and more damped.
  app.shutdown();  // one window and ImGui context at a time
  rbui::App g;
  rbui::AppOptions o = scriptedOptions("fpv5_gimbal");
  ASSERT_EQ(g.init(o), "");
  const double with_rings = peakRollRateDuring(g, "roll_doublet", 150);
  rb::Vehicle light = g.bench().edited;
  g.bench().edited.effects.gimbal_ring_inertia_kg_m2.setZero();
  g.bench().edited.effects.gimbal_viscous_N_m_s.setZero();
  g.bench().edited.effects.gimbal_coulomb_N_m.setZero();
  ASSERT_EQ(g.bench().restart(), "");
  const double no_rings = peakRollRateDuring(g, "roll_doublet", 150);
  g.shutdown();
  EXPECT_GT(no_rings, 1.2 * with_rings);
}

TEST_F(GuiScripted, DivergencePausesWithItsReason) {
  rbui::Workbench& wb = app.bench();
  wb.setDrive(rbui::Drive::Sliders);
  wb.slider_u[0] = 0.0;  // one motor off: the vehicle flips and falls
  int frames = 0;
  while (!wb.sim().diverged() && frames < 2000 && app.frame()) ++frames;
  ASSERT_TRUE(wb.sim().diverged());
  EXPECT_TRUE(wb.paused);
  EXPECT_NE(wb.status().find("diverged"), std::string::npos);
  EXPECT_TRUE(wb.sim().state().x.allFinite());
  const double t = wb.sim().time();
  for (int f = 0; f < 5; ++f) app.frame();
  EXPECT_EQ(wb.sim().time(), t);  // stays paused
}

TEST_F(GuiScripted, ReplayingARecordedLogReproducesItsRollRate) {
  // Record a roll doublet headless, load it as an overlay and replay its voltages: the model
  // flown by the log's inputs must retrace the log (same model, so only the input hold differs).
  const rb::Vehicle v = rb::loadVehicle("enroute_qc730");
  rb::Simulation sim;
  ASSERT_EQ(sim.init(v, rb::loadManeuver("roll_doublet"), rb::RunOptions{}), "");
  const std::string path = testing::TempDir() + "/replay_source.csv";
  rb::LogCsvWriter log;
  ASSERT_EQ(log.open(path, {}, 4, v.motor.input, false), "");
  rb::runSimulation(&sim, &log);
  log.close();
  rbui::Workbench& wb = app.bench();
  ASSERT_EQ(wb.loadOverlay(path), "");
  ASSERT_TRUE(wb.overlay().has_rates[0]);
  ASSERT_EQ(wb.startReplay(), "");
  double peak_model = 0.0;
  for (int f = 0; f < 200 && !wb.paused; ++f) {
    ASSERT_TRUE(app.frame());
    peak_model = std::max(peak_model, wb.sim().state().omega_B()[0]);
  }
  EXPECT_TRUE(wb.paused);  // stops at the end of the log
  double peak_log = 0.0;
  const rbui::SeriesBuffer& p_log = wb.overlay().rates[0];
  for (std::size_t k = 0; k < p_log.size(); ++k) peak_log = std::max(peak_log, static_cast<double>(p_log.v(k)));
  EXPECT_GT(peak_log, 5.0);                                          // deg/s
  EXPECT_NEAR(peak_model * 180.0 / rb::kPi, peak_log, 0.02 * peak_log);
  // A log without the vehicle's input columns is refused with the column it misses.
  const std::string bad = testing::TempDir() + "/no_inputs.csv";
  std::ofstream(bad) << "t,p\n0,0\n0.001,0\n";
  EXPECT_EQ(wb.loadOverlay(bad), bad + ": u1: missing: replaying on enroute_qc730 (voltage input) needs u1..u4");
}

TEST_F(GuiScripted, IdentifyPanelFitsTheStandAndAppliesTheFragmentToTheLiveVehicle) {
  // The panel's calls: run the thrust-stand tool on the real Crazyflie ramp, write the fragment,
  // apply it to the Crazyflie preset; the live model then flies with the identified kT.
  RB_REQUIRE_DATA("thruststand/crazyflie/cf21_bitcraze2021__cf2.1-stock-prop.csv");
  ASSERT_EQ(app.bench().loadVehicle("crazyflie21_brushed"), "");
  ASSERT_EQ(app.startIdentify("thrust"), "") << app.ui().identify.error;
  const rbui::IdentifySession& s = app.ui().identify;
  ASSERT_TRUE(s.has_result);
  const rb::ident::Estimate* kT = nullptr;
  for (const rb::ident::Estimate& e : s.result.estimates)
    if (e.key == "propeller.kT") kT = &e;
  ASSERT_NE(kT, nullptr);
  ASSERT_FALSE(s.result.plots.empty());
  for (int f = 0; f < 5; ++f) ASSERT_TRUE(app.frame());  // the panel draws its table and plots
  const std::string frag = testing::TempDir() + "/identified_kT.toml";
  app.ui().identify.fragment_path = frag;
  ASSERT_EQ(app.ui().identify.writeFragment(frag), "");
  rbui::Workbench& wb = app.bench();
  ASSERT_EQ(wb.applyFragment(frag), "");
  EXPECT_NEAR(wb.sim().model().vehicle().prop.kT_N_s2, kT->value[0], 1e-9 * kT->value[0]);
  EXPECT_EQ(wb.fragments().size(), 1u);
  for (int f = 0; f < 5; ++f) ASSERT_TRUE(app.frame());
  // A broken fragment is refused with its line and leaves the vehicle as it was.
  const std::string bad = testing::TempDir() + "/bad_fragment.toml";
  std::ofstream(bad) << "[propeller]\nkT = { value = -1, unit = \"N/(rad/s)^2\", source = \"x\" }\n";
  EXPECT_NE(wb.applyFragment(bad).find(bad + ":2: propeller.kT"), std::string::npos) << wb.status();
  EXPECT_NEAR(wb.sim().model().vehicle().prop.kT_N_s2, kT->value[0], 1e-9 * kT->value[0]);
  EXPECT_EQ(wb.fragments().size(), 1u);
}

TEST_F(GuiScripted, RealThesisDoubletOverlaysThroughItsMappingAndReplays) {
  // The thesis roll doublet (headerless CSV) through presets/logs/thesis_doublets.toml: its
  // measured roll rate is overlaid, and its voltages replay through the model.
  RB_REQUIRE_DATA("thesis_doublets/roll.csv");
  const std::string log = rbtest::dataPath("thesis_doublets/roll.csv");
  rbui::Workbench& wb = app.bench();
  ASSERT_EQ(wb.loadOverlay(log, "thesis_doublets"), "") << wb.status();
  EXPECT_EQ(wb.vehicleName(), "enroute_qc730");
  ASSERT_TRUE(wb.overlay().has_rates[0]);
  EXPECT_EQ(wb.overlay().t.size(), 499u);  // 500 rows, the logger's initialisation row dropped
  ASSERT_EQ(wb.startReplay(), "");
  for (int f = 0; f < 40 && !wb.paused; ++f) ASSERT_TRUE(app.frame());
  EXPECT_GT(wb.sim().time(), 0.5);
  EXPECT_TRUE(wb.sim().state().x.allFinite());
}

TEST_F(GuiScripted, ZeroInertiaEditIsRefusedAndTheRunningModelKept) {
  // An edit that no rigid body has (zero roll inertia) is refused with its reason when applied;
  // the simulation keeps the last valid model and stays finite.
  rbui::Workbench& wb = app.bench();
  for (int f = 0; f < 5; ++f) ASSERT_TRUE(app.frame());
  const double Jxx = wb.sim().model().vehicle().J_B_kg_m2(0, 0);
  wb.edited.J_B_kg_m2(0, 0) = 0.0;
  const std::string err = wb.restart();
  EXPECT_EQ(err, "body.inertia: not positive definite");
  EXPECT_EQ(wb.sim().model().vehicle().J_B_kg_m2(0, 0), Jxx);
  for (int f = 0; f < 20; ++f) ASSERT_TRUE(app.frame());
  EXPECT_TRUE(wb.sim().state().x.allFinite());
  EXPECT_FALSE(wb.sim().diverged());
}

TEST_F(GuiScripted, BetaflightBlackboxOverlaysDirectlyAndReplays) {
  // A Betaflight flash dump, read natively (no conversion): its gyro is overlaid and its motor
  // commands replay through a throttle-input preset's model.
  RB_REQUIRE_DATA("logs/blackbox/bf429_real_mambaf722_3sessions_btfl_002.bbl");
  const std::string log = rbtest::dataPath("logs/blackbox/bf429_real_mambaf722_3sessions_btfl_002.bbl");
  rbui::Workbench& wb = app.bench();
  ASSERT_EQ(wb.loadVehicle("f450"), "");
  ASSERT_EQ(wb.loadOverlay(log, ""), "") << wb.status();
  ASSERT_TRUE(wb.overlay().has_rates[0]);
  EXPECT_EQ(wb.overlay().t.size(), 1136u);  // session 1: every main frame
  ASSERT_EQ(wb.startReplay(), "");
  for (int f = 0; f < 20 && !wb.paused; ++f) ASSERT_TRUE(app.frame());
  EXPECT_GT(wb.sim().time(), 0.1);
  EXPECT_TRUE(wb.sim().state().x.allFinite());
}

TEST_F(GuiScripted, DiagnosisPanelRunsOffTheUiThreadAndSwitchesTheWinnerOn) {
  // The thesis doublets (fit on roll, check on pitch) as in the README: the diagnosis runs on a
  // worker thread while frames go on, names its winner, and "switch on" puts the fitted
  // candidate into the live model.
  RB_REQUIRE_DATA("thesis_doublets/roll.csv");
  RB_REQUIRE_DATA("thesis_doublets/pitch.csv");
  const std::string roll = rbtest::dataPath("thesis_doublets/roll.csv");
  rbui::Workbench& wb = app.bench();
  rbui::DiagnosisSession& s = app.ui().diagnosis;
  app.ui().show_diagnosis = true;
  s.log_file = roll;
  s.holdout_file = rbtest::dataPath("thesis_doublets/pitch.csv");
  s.mapping = "thesis_doublets";
  ASSERT_EQ(s.start(wb.vehicleName()), "");
  EXPECT_TRUE(s.running());
  const double t0 = wb.sim().time();
  int frames = 0;
  while (s.running() && frames < 5000) {
    ASSERT_TRUE(app.frame());  // the panel polls the worker every frame
    ++frames;
  }
  ASSERT_FALSE(s.running()) << "diagnosis did not finish";
  EXPECT_GT(frames, 3);                  // the UI kept drawing while it ran
  EXPECT_GT(wb.sim().time(), t0);        // and the live simulation kept stepping
  ASSERT_TRUE(s.has_result) << s.error;
  EXPECT_FALSE(s.progress().empty());
  // What the thesis doublets name is the diagnosis's business (tests/diagnose); here: whatever
  // wins is switched on in the live model.
  ASSERT_FALSE(s.result.top_effect.empty()) << s.result.summary;
  const std::string msg = s.applyTop(wb);
  EXPECT_EQ(msg.rfind("switched on " + s.result.top_effect + " (", 0), 0u) << msg;
  for (int f = 0; f < 10; ++f) ASSERT_TRUE(app.frame());
  EXPECT_TRUE(wb.sim().state().x.allFinite());
}

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}

TEST_F(GuiScripted, PanelBackgroundsAreLeftToTheClearOnlyWhilePanelsTile) {
  // The default layout tiles the window: no panel draws a background under another's.
  for (int f = 0; f < 3; ++f) ASSERT_TRUE(app.frame());
  EXPECT_TRUE(app.panelsTile());
  // Drag the 3D view over the plots: both must draw their own opaque backgrounds again.
  ImGui::SetWindowPos("3D view", ImVec2(500.0f, 100.0f));
  ASSERT_TRUE(app.frame());
  EXPECT_FALSE(app.panelsTile());
  ASSERT_TRUE(app.frame());
  EXPECT_EQ(ImGui::GetStyle().Colors[ImGuiCol_WindowBg].w, 1.0f);
}
