#pragma once
// What batch_sim.cpp hands the vectorised kernel: one block's constants as plain arrays (one
// lane per vehicle, so that the layout does not depend on the instruction set a kernel variant
// is compiled for) and the per-call arguments. The kernel itself is kernel_impl.hpp, compiled
// once per variant (kernel_baseline.cpp, kernel_avx2.cpp, kernel_avx512.cpp).
#include <cstddef>

#include "rotorbench/batch/batch_sim.hpp"

namespace rb::batch {

inline constexpr int L = kBlockLanes;

/// Why a lane stopped: a non-finite state, or one of Simulation's limits (which one and by how
/// much, stateWithinLimits tells from the state kept).
enum class Fail : int { None = 0, NotFinite, Limit };

/// A block's constants, resolved from each lane's Model as Model::init resolves them (the
/// kernel divides nothing it can read). Every array is one value per lane; [4][L]: per rotor.
struct BatchSim::Block {
  bool vectorised = false;
  int first = 0;    ///< first vehicle of the block
  int count = 0;    ///< vehicles in it (the last block may be partial; padding lanes repeat lane 0)
  MotorModel motor = MotorModel::FirstOrder;
  InputKind input = InputKind::Speed;
  alignas(64) double kT[4][L];       ///< kT times the rotor's thrust_scale [N/(rad/s)^2]
  alignas(64) double x[4][L], y[4][L], spin[4][L];  ///< hub position [m], spin +-1
  alignas(64) double kQ[L];          ///< [N m/(rad/s)^2]
  alignas(64) double neg_Jr[L];      ///< -J_r [kg m^2] (the spin-axis momentum -J_r sum(spin w))
  alignas(64) double accel_Jr[L];    ///< J_r with the rotor-acceleration torque on, else 0
  alignas(64) double inv_Jr[L];      ///< 1/J_r
  alignas(64) double gyro[L];        ///< 1 with the gyroscopic torque on, else 0
  alignas(64) double D[3][L];        ///< rate damping per body axis, 0 with the effect off [N m s/rad]
  alignas(64) double J[3][L], J_inv[3][L];  ///< principal inertia and the diagonal of J^-1
  alignas(64) double inv_m[L];
  alignas(64) double i_per_V[L], i_per_w[L], tau_per_A[L];  ///< PMSM (motor.hpp)
  alignas(64) double inv_tau_up[L], inv_tau_down[L];        ///< first-order lag [1/s]
  alignas(64) double inv_kT[L], thr_gain[L], thr_off[L];    ///< thrust and throttle inputs
  alignas(64) double max_w[L];        ///< propeller.max_speed [rad/s]
  alignas(64) double max_rate_sq[L];  ///< (max body rate)^2 [(rad/s)^2]
};

/// How the kernel drives its lanes: BatchSim::step's fixed steps with held inputs, or stepEach's
/// single step per lane of its own size with held inputs or imposed speeds (only a non-finite
/// state stops a lane then).
enum class KernelDrive { Held, HeldEach, Imposed };

/// stepEach's per-lane values in SoA: row k of lane l at each[k * stride + l].
namespace each_row {
inline constexpr int kH = 0, kT = 1, kWa = 2, kWb = 6, kTa = 10, kSpan = 11, kOffset = 12, kTau = 13, kRows = 14;
}

struct KernelArgs {
  const BatchSim::Block* block = nullptr;
  double* x = nullptr;        ///< &state[first]: element j of lane l at x[j * stride + l]
  std::size_t stride = 0;
  const double* u = nullptr;  ///< &inputs_soa[first]: rotor r of lane l at u[r * stride + l]
  long n_steps = 0;
  double dt = 0.0;
  KernelDrive drive = KernelDrive::Held;
  const double* each = nullptr;  ///< &each_soa[first] for the stepEach drives (each_row)
  bool active[L] = {};        ///< in: lanes to step; out: lanes still going
  long fail_step[L] = {};     ///< out: steps taken before (NotFinite) or with (others) the failure
  Fail fail[L] = {};
};

void stepBlockBaseline(KernelArgs& a);
void stepBlockAvx2(KernelArgs& a);
void stepBlockAvx512(KernelArgs& a);

}  // namespace rb::batch
