#pragma once
// Batched stepping: N vehicles (parameters may differ per vehicle) advanced together by fixed
// RK4 steps with zero-order-held inputs, the state laid out as a structure of arrays (element j
// of vehicle i at state()[j * stride() + i]) so that one SIMD instruction advances a block of
// vehicles. The same derivative as Model::derivative's lean path (physics/model.cpp), to
// round-off (tested against N scalar runs); vehicles the vectorised kernel does not cover run
// through the scalar engine in the same call.
//
// Vectorised: four rotors and Model::Path::Lean (principal-axis inertia; no gimbal, battery,
// motor inductance, rotor aerodynamic effects or body drag; gyroscopic, rotor-acceleration and
// rate-damping torques per vehicle), with instant, first-order or PMSM (voltage-driven) motors.
// A block of kBlockLanes consecutive vehicles is vectorised when every vehicle in it is covered
// and they share motor model and input kind; otherwise its vehicles step one by one through
// rb::integrate. The kernel is compiled for AVX-512, AVX2 and the x86-64-v2 baseline and chosen
// at run time from the CPU; every variant gives the same bits (no FMA contraction).
//
// stepEach takes one step per vehicle of its own size, with held inputs or imposed rotor speeds:
// the diagnosis's replay windows as vehicles (core/diagnose, outputError).
//
// Allocation happens in init() only; step() and stepEach() allocate nothing.
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "rotorbench/physics/integrators.hpp"
#include "rotorbench/physics/model.hpp"

namespace rb::batch {

/// The SIMD instruction set of a kernel variant.
enum class Isa { Baseline, Avx2, Avx512 };
const char* toString(Isa isa);
/// "baseline", "avx2", "avx512" (or "auto": the best this CPU runs); false if unknown.
bool isaFromString(const std::string& s, Isa* out, bool* is_auto);
/// The best variant this CPU (and its operating system) runs.
Isa bestIsa();
bool cpuRuns(Isa isa);

/// Vehicles one vectorised block holds (and the granularity of the state's stride).
inline constexpr int kBlockLanes = 8;

struct BatchOptions {
  double dt_s = 1e-4;                  ///< RK4 step [s]
  int threads = 0;                     ///< worker threads; 0 = one per hardware thread
  bool auto_isa = true;                ///< use bestIsa(); false: `isa` (refused if the CPU lacks it)
  Isa isa = Isa::Baseline;
  double max_body_rate_rad_s = 200.0;  ///< divergence threshold on |omega_B| (as RunOptions)
  double altitude_m = 10.0;            ///< initial hover trim height above ground (+ up)
  bool trim = true;                    ///< start at hover trim; false: a zero state for the caller to set
  bool vectorise = true;               ///< false: every vehicle through the scalar engine (same bits; for checks)
};

/// One call of BatchSim::stepEach: a single RK4 step per vehicle, each of its own size and from
/// its own time, as a replay's windows need (multiple shooting: each window is a vehicle).
struct EachStep {
  const double* t_s = nullptr;  ///< per vehicle: the step's start time [s] (read by `lines`)
  const double* h_s = nullptr;  ///< per vehicle: the step size [s]; <= 0: the vehicle stays this call
  /// Held inputs, as BatchSim::step's (taken as given: a log's inputs are not range-checked) ...
  const double* u = nullptr;
  std::size_t row_stride = 0;
  /// ... or, when set, one per vehicle: its rotor speeds imposed on a line (every vehicle then a
  /// first-order motor with speed inputs, as the line's input assumes).
  const SpeedLine* lines = nullptr;
};

class BatchSim {
 public:
  BatchSim();
  ~BatchSim();
  BatchSim(const BatchSim&) = delete;
  BatchSim& operator=(const BatchSim&) = delete;

  /// Validate and prepare the vehicles; every vehicle starts at its own hover trim at
  /// o.altitude_m. Returns "" or one line naming the vehicle (index and name) and the reason.
  std::string init(const std::vector<Vehicle>& vehicles, const BatchOptions& o);
  /// `copies` vehicles of the same parameters (its model resolved once).
  std::string init(const Vehicle& vehicle, int copies, const BatchOptions& o);

  int size() const { return n_; }
  /// Input values per vehicle: the largest rotor count of the batch.
  int inputDim() const { return k_; }
  static constexpr int stateDim() { return State::kDim; }
  /// Distance between two state elements of one vehicle, in doubles (a multiple of kBlockLanes).
  std::size_t stride() const { return stride_; }
  /// SoA state: element j (State layout, physics/model.hpp) of vehicle i at [j * stride() + i].
  /// Writable between steps (the next step renormalises q_WB).
  double* state() { return x_; }
  const double* state() const { return x_; }

  State stateOf(int i) const;
  void setStateOf(int i, const State& x);
  /// Hover-trim inputs of vehicle i (its input unit), inputDim() values.
  const RotorArray& trimInputs(int i) const { return trim_u_[static_cast<std::size_t>(i)]; }

  /// Advance every vehicle that has not diverged by n_steps steps, holding the inputs
  /// u[i * row_stride + r] (vehicle i, rotor r < its rotor count; row_stride >= inputDim()).
  /// An input outside the vehicle's range (Model::inputRange) or not finite throws
  /// std::invalid_argument naming vehicle, rotor, value and range before anything moves.
  /// A vehicle that diverges (the checks of Simulation) keeps its last good state and stops,
  /// with reason(i). Returns the number of vehicles that diverged during this call.
  int step(const double* u, std::size_t row_stride, long n_steps);

  /// One RK4 step per vehicle as `e` says (step sizes, times, held inputs or imposed speeds).
  /// Only a non-finite state stops a vehicle (it keeps its last finite state, with reason(i)):
  /// the caller judges divergence by its own limits. Returns the vehicles stopped by this call.
  int stepEach(const EachStep& e);

  bool diverged(int i) const { return reason_[static_cast<std::size_t>(i)].size() > 0; }
  const std::string& reason(int i) const { return reason_[static_cast<std::size_t>(i)]; }
  /// Steps vehicle i has taken (it stops counting when it diverges); time = steps * dt.
  long steps(int i) const { return steps_[static_cast<std::size_t>(i)]; }
  double dt() const { return o_.dt_s; }
  const Model& model(int i) const { return models_[static_cast<std::size_t>(i)]; }

  /// Wall time of the last step() call from its first input check to its return [s]: what a
  /// caller's own timing of the call adds on top is the caller's overhead (the Python binding's).
  double lastStepSeconds() const { return last_step_s_; }

  Isa isa() const { return isa_; }
  int threads() const { return static_cast<int>(workers_.size()) + 1; }
  /// Vehicles stepped by the vectorised kernel (the rest go through the scalar engine).
  int vectorisedCount() const { return vectorised_; }
  /// Why vehicle i is not vectorised ("" when it is).
  const std::string& scalarReason(int i) const { return scalar_why_[static_cast<std::size_t>(i)]; }

  struct Block;  // one vectorised block's constants (batch/src/kernel.hpp)

 private:
  // vehicles[0 .. n) or, with copies, n copies of vehicles[0].
  std::string initModels(const Vehicle* vehicles, int n, bool copies, const BatchOptions& o);
  int dispatch(long n_steps);
  void runItems(int worker, long n_steps);
  void stepScalar(int worker, int i, long n_steps);
  void stepBlock(int worker, int b, long n_steps);
  void stopped(int worker, int i, bool not_finite);  // sets reason(i) from the kept state
  void workerLoop(int worker);

  BatchOptions o_;
  int n_ = 0, k_ = 0, vectorised_ = 0;
  std::size_t stride_ = 0;
  Isa isa_ = Isa::Baseline;
  double* x_ = nullptr;  // stateDim() * stride_ doubles, 64-byte aligned
  std::unique_ptr<double[], void (*)(double*)> x_store_;
  std::vector<Model> models_;
  std::vector<RotorArray> trim_u_;
  std::vector<std::string> reason_, scalar_why_;
  std::vector<long> steps_;
  std::vector<Block> blocks_;          // one per kBlockLanes vehicles
  std::vector<int> items_;             // work items: block index >= 0, or -(vehicle + 1) scalar
  std::vector<double> u_soa_;          // inputs in SoA, [r * stride_ + i]
  std::vector<double> u_scalar_;       // inputs of scalar vehicles, [i * kMaxRotors + r]
  std::vector<int> diverged_now_;      // per worker
  const EachStep* each_ = nullptr;     // during stepEach: its arguments
  std::vector<double> each_soa_;       // stepEach's per-vehicle values in SoA (kernel.hpp: EachSoa)
  // Persistent workers (threads - 1): step() hands them items and waits.
  std::vector<std::thread> workers_;
  std::mutex mu_;
  std::condition_variable cv_start_, cv_done_;
  long generation_ = 0, pending_ = 0, job_steps_ = 0;
  double last_step_s_ = 0.0;
  bool quit_ = false;
};

}  // namespace rb::batch
