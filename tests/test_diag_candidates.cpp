// The diagnosis candidate library (diag_candidates.hpp): at its nominal values every fitted
// candidate leaves the model's derivative as it was, away from them it changes what it claims
// to change, and every bound brackets the nominal value.
#include "rotorbench/diag_candidates.hpp"

#include <gtest/gtest.h>

#include "rotorbench/model.hpp"
#include "rotorbench/vehicle_io.hpp"

namespace {

// A state that exercises every term: tilted, rotating, moving, rotors near hover.
rb::State busyState(const rb::Vehicle& v) {
  rb::State x = rb::State::atRest(Eigen::Vector3d(0, 0, -20), 0.0);
  x.q_WB() = rb::euler321ToQuat(Eigen::Vector3d(0.1, -0.05, 0.3));
  x.omega_B() = Eigen::Vector3d(0.4, -0.3, 0.2);
  x.v_W() = Eigen::Vector3d(3.0, -1.0, -1.5);
  const double w = std::sqrt(v.mass_kg * rb::kGravity_m_s2 / (v.n_rotors * v.prop.kT_N_s2));
  for (int i = 0; i < v.n_rotors; ++i) x.w()[i] = w * (1.0 + 0.03 * i);
  return x;
}

Eigen::Matrix<double, 6, 1> accelerations(const rb::Vehicle& v) {
  rb::Model m;
  EXPECT_EQ(m.init(v), "");
  rb::State xd;
  rb::Terms terms;
  rb::Input u;
  u.u.setConstant(v.motor.input == rb::InputKind::Voltage ? 10.0 : 0.5);
  m.derivative(busyState(v), u, &xd, &terms);
  Eigen::Matrix<double, 6, 1> a;
  a << xd.omega_B(), terms.specific_force_B;
  return a;
}

class Library : public ::testing::TestWithParam<const char*> {};

TEST_P(Library, NominalValuesKeepTheModelAndOthersChangeIt) {
  const rb::Vehicle v0 = rb::loadVehicle(GetParam());
  const Eigen::Matrix<double, 6, 1> a0 = accelerations(v0);
  const std::vector<rb::diag::Candidate> lib = rb::diag::candidateLibrary(v0);
  ASSERT_GE(lib.size(), 14u);
  for (const rb::diag::Candidate& c : lib) {
    for (const rb::diag::ParamSpec& p : c.params) {
      EXPECT_LE(p.lower, p.nominal) << c.name << "." << p.name;
      EXPECT_GE(p.upper, p.nominal) << c.name << "." << p.name;
      EXPECT_GT(p.scale, 0.0) << c.name << "." << p.name;
    }
    if (c.needs != rb::diag::Needs::Airframe || c.params.empty() || c.switches_on) continue;
    rb::Vehicle v = v0;
    const std::vector<double> x0 = rb::diag::nominalValues(c);
    c.apply(x0.data(), &v);
    EXPECT_LT((accelerations(v) - a0).norm(), 1e-9 * (1.0 + a0.norm())) << c.name << " at its nominal values";
    // Three scales away from nominal the body accelerations change (except where the state
    // cannot show it: none of these in the busy state).
    std::vector<double> x1 = x0;
    for (std::size_t i = 0; i < x1.size(); ++i)
      x1[i] = std::min(c.params[i].upper, x1[i] + 3.0 * c.params[i].scale);
    rb::Vehicle v1 = v0;
    c.apply(x1.data(), &v1);
    EXPECT_GT((accelerations(v1) - a0).norm(), 1e-6 * (1.0 + a0.norm())) << c.name << " away from nominal";
  }
}

INSTANTIATE_TEST_SUITE_P(Presets, Library, ::testing::Values("enroute_qc730", "crazyflie21_brushed", "f450"));

TEST(DiagCandidates, InertiaScaleActsOnItsAxisOnly) {
  const rb::Vehicle v0 = rb::loadVehicle("enroute_qc730");
  for (const rb::diag::Candidate& c : rb::diag::candidateLibrary(v0)) {
    if (c.name != "inertia_y") continue;
    rb::Vehicle v = v0;
    const double s = 1.25;
    c.apply(&s, &v);
    EXPECT_DOUBLE_EQ(v.J_B_kg_m2(1, 1), 1.25 * v0.J_B_kg_m2(1, 1));
    EXPECT_DOUBLE_EQ(v.J_B_kg_m2(0, 0), v0.J_B_kg_m2(0, 0));
    return;
  }
  FAIL() << "no inertia_y candidate";
}

}  // namespace
