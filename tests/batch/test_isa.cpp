// The run-time choice of kernel variant.
#include <gtest/gtest.h>

#include "rotorbench/batch/batch_sim.hpp"

using namespace rb::batch;

TEST(BatchIsa, NamesReadBackAndTheBestVariantRunsHere) {
  for (Isa i : {Isa::Baseline, Isa::Avx2, Isa::Avx512}) {
    Isa back = Isa::Baseline;
    bool is_auto = true;
    ASSERT_TRUE(isaFromString(toString(i), &back, &is_auto));
    EXPECT_EQ(back, i);
    EXPECT_FALSE(is_auto);
  }
  Isa a = Isa::Baseline;
  bool is_auto = false;
  ASSERT_TRUE(isaFromString("auto", &a, &is_auto));
  EXPECT_TRUE(is_auto);
  EXPECT_EQ(a, bestIsa());
  EXPECT_TRUE(cpuRuns(bestIsa()));
  EXPECT_FALSE(isaFromString("sse9", &a, &is_auto));
}

TEST(BatchIsa, TheVariantsAreOrdered) {
  // A CPU with AVX-512 has AVX2, and every x86-64-v2 machine runs the baseline.
  EXPECT_TRUE(cpuRuns(Isa::Baseline));
  if (cpuRuns(Isa::Avx512)) {
    EXPECT_TRUE(cpuRuns(Isa::Avx2));
  }
}
