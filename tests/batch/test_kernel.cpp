// The kernel variants: every instruction set this CPU runs gives the same bits as the baseline
// (no FMA contraction, the same operations in the same order), on a batch that exercises every
// motor model and the divergence path.
#include <gtest/gtest.h>

#include <random>

#include "rotorbench/batch/batch_sim.hpp"
#include "rotorbench/io/vehicle_file.hpp"

using namespace rb;
using namespace rb::batch;

namespace {
std::vector<State> run(Isa isa, const std::vector<Vehicle>& vs, std::vector<std::string>* reasons) {
  BatchOptions o;
  o.auto_isa = false;
  o.isa = isa;
  o.threads = 1;
  BatchSim b;
  EXPECT_EQ(b.init(vs, o), "");
  EXPECT_EQ(b.isa(), isa);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> s(0.9, 1.1);
  std::vector<double> u(static_cast<std::size_t>(b.size() * 4));
  for (int i = 0; i < b.size(); ++i)
    for (int r = 0; r < 4; ++r) u[static_cast<std::size_t>(i * 4 + r)] = b.trimInputs(i)[r] * s(rng);
  // Vehicle 9 at full voltage: it diverges partway through.
  for (int r = 0; r < 4; ++r) u[9 * 4 + r] = b.model(9).vehicle().motor.max_voltage_V;
  b.step(u.data(), 4, 20000);
  std::vector<State> out;
  for (int i = 0; i < b.size(); ++i) {
    out.push_back(b.stateOf(i));
    reasons->push_back(b.reason(i));
  }
  return out;
}
}  // namespace

TEST(BatchKernel, EveryVariantThisCpuRunsGivesTheBaselinesBits) {
  std::vector<Vehicle> vs;
  for (const char* p : {"enroute_qc730", "crazyflie21_brushed"}) {
    Vehicle v = loadVehicle(p);
    for (int i = 0; i < 16; ++i) {
      Vehicle w = v;
      w.mass_kg *= 1.0 + 0.01 * i;
      if (vs.size() == 9) w.prop.max_speed_rad_s *= 0.6;  // vehicle 9 spins past it at full voltage
      vs.push_back(w);
    }
  }
  std::vector<std::string> base_reasons;
  const std::vector<State> base = run(Isa::Baseline, vs, &base_reasons);
  EXPECT_FALSE(base_reasons[9].empty());
  for (Isa isa : {Isa::Avx2, Isa::Avx512}) {
    if (!cpuRuns(isa)) {
      std::printf("skipped: this CPU does not run the %s kernel\n", toString(isa));
      continue;
    }
    std::vector<std::string> reasons;
    const std::vector<State> got = run(isa, vs, &reasons);
    for (std::size_t i = 0; i < vs.size(); ++i) {
      EXPECT_EQ((got[i].x - base[i].x).cwiseAbs().maxCoeff(), 0.0) << toString(isa) << " vehicle " << i;
      EXPECT_EQ(reasons[i], base_reasons[i]) << toString(isa) << " vehicle " << i;
    }
  }
}

TEST(BatchKernel, AVariantTheCpuLacksIsRefused) {
  for (Isa isa : {Isa::Avx2, Isa::Avx512}) {
    if (cpuRuns(isa)) continue;
    BatchOptions o;
    o.auto_isa = false;
    o.isa = isa;
    BatchSim b;
    EXPECT_NE(b.init({loadVehicle("iris")}, o).find("does not run"), std::string::npos);
  }
}
