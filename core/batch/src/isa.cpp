#include "rotorbench/batch/batch_sim.hpp"

namespace rb::batch {

const char* toString(Isa isa) {
  switch (isa) {
    case Isa::Baseline: return "baseline";
    case Isa::Avx2: return "avx2";
    case Isa::Avx512: return "avx512";
  }
  return "?";
}

bool isaFromString(const std::string& s, Isa* out, bool* is_auto) {
  *is_auto = s == "auto";
  if (*is_auto) *out = bestIsa();
  else if (s == "baseline") *out = Isa::Baseline;
  else if (s == "avx2") *out = Isa::Avx2;
  else if (s == "avx512") *out = Isa::Avx512;
  else return false;
  return true;
}

bool cpuRuns(Isa isa) {
#if defined(__x86_64__) && defined(__GNUC__)
  // libgcc's CPU model also checks that the operating system saves the wide registers (XCR0).
  __builtin_cpu_init();
  switch (isa) {
    case Isa::Baseline: return __builtin_cpu_supports("sse4.2") && __builtin_cpu_supports("popcnt");
    case Isa::Avx2: return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") && __builtin_cpu_supports("bmi2");
    case Isa::Avx512:
      return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
             __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl");
  }
  return false;
#else
  return isa == Isa::Baseline;
#endif
}

Isa bestIsa() {
  if (cpuRuns(Isa::Avx512)) return Isa::Avx512;
  if (cpuRuns(Isa::Avx2)) return Isa::Avx2;
  return Isa::Baseline;
}

}  // namespace rb::batch
