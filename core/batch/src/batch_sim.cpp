#include "rotorbench/batch/batch_sim.hpp"

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <stdexcept>

#include "kernel.hpp"
#include "rotorbench/physics/integrators.hpp"
#include "rotorbench/sim/simulation.hpp"
#include "rotorbench/sim/trim.hpp"

namespace rb::batch {
namespace {

void freeAligned(double* p) { std::free(p); }

// Why the vectorised kernel cannot step this model ("" when it can): the kernel is the lean
// path of Model::derivative for exactly four rotors, with the motor models it was written for.
std::string scalarWhy(const Model& m) {
  const Vehicle& v = m.vehicle();
  if (v.n_rotors != 4) return std::to_string(v.n_rotors) + " rotors (the kernel takes 4)";
  if (m.path() != Model::Path::Lean)
    return "an effect or model outside the lean path (rotor aerodynamics, body drag, gimbal, battery, motor "
           "inductance or products of inertia)";
  if (v.motor.model == MotorModel::Pmsm && v.motor.input != InputKind::Voltage) return "PMSM with duty inputs";
  return "";
}

void fillLane(BatchSim::Block* b, int l, const Model& m, double max_rate) {
  const Vehicle& v = m.vehicle();
  const EffectParams& e = v.effects;
  for (int i = 0; i < 4; ++i) {
    const RotorGeometry& r = v.rotors[static_cast<std::size_t>(i)];
    b->kT[i][l] = v.prop.kT_N_s2 * r.thrust_scale;  // as Model::init's kT_i_
    b->x[i][l] = r.r_B_m[0];
    b->y[i][l] = r.r_B_m[1];
    b->spin[i][l] = double(r.spin);
  }
  const double Jr = v.prop.rotor_inertia_kg_m2;
  b->kQ[l] = v.prop.kQ_N_m_s2;
  b->neg_Jr[l] = -Jr;
  b->accel_Jr[l] = e.on(Effect::RotorAccel) ? Jr : 0.0;
  b->inv_Jr[l] = 1.0 / Jr;
  b->gyro[l] = e.on(Effect::Gyroscopic) ? 1.0 : 0.0;
  // The same inverse as Model::init's (J^-1 of the 3x3 matrix, not 1/J_ii), for the same bits.
  const Eigen::Matrix3d J_inv = m.inertia().inverse();
  for (int a = 0; a < 3; ++a) {
    b->D[a][l] = e.on(Effect::RateDamping) ? e.rate_damping_N_m_s[a] : 0.0;
    b->J[a][l] = m.inertia()(a, a);
    b->J_inv[a][l] = J_inv(a, a);
  }
  b->inv_m[l] = 1.0 / v.mass_kg;
  const PmsmCoefficients pc = PmsmCoefficients::of(v.motor);
  b->i_per_V[l] = pc.i_per_V;
  b->i_per_w[l] = pc.i_per_w;
  b->tau_per_A[l] = pc.tau_per_A;
  b->inv_tau_up[l] = v.motor.tau_up_s > 0.0 ? 1.0 / v.motor.tau_up_s : 0.0;
  b->inv_tau_down[l] = v.motor.tau_down_s > 0.0 ? 1.0 / v.motor.tau_down_s : 0.0;
  b->inv_kT[l] = 1.0 / v.prop.kT_N_s2;
  b->thr_gain[l] = v.motor.throttle_gain_rad_s;
  b->thr_off[l] = v.motor.throttle_offset_rad_s;
  b->max_w[l] = v.prop.max_speed_rad_s;
  b->max_rate_sq[l] = max_rate * max_rate;
}

void (*kernelOf(Isa isa))(KernelArgs&) {
  switch (isa) {
    case Isa::Avx512: return &stepBlockAvx512;
    case Isa::Avx2: return &stepBlockAvx2;
    case Isa::Baseline: break;
  }
  return &stepBlockBaseline;
}

}  // namespace

BatchSim::BatchSim() : x_store_(nullptr, &freeAligned) {}

BatchSim::~BatchSim() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    quit_ = true;
  }
  cv_start_.notify_all();
  for (std::thread& t : workers_) t.join();
}

std::string BatchSim::init(const std::vector<Vehicle>& vehicles, const BatchOptions& o) {
  return initModels(vehicles.data(), static_cast<int>(vehicles.size()), false, o);
}

std::string BatchSim::init(const Vehicle& vehicle, int copies, const BatchOptions& o) {
  return initModels(&vehicle, copies, true, o);
}

std::string BatchSim::initModels(const Vehicle* vehicles, int n, bool copies, const BatchOptions& o) {
  if (!workers_.empty() || n_ > 0) return "BatchSim::init: already initialised";
  if (n <= 0) return "a batch needs at least one vehicle";
  if (!(o.dt_s > 0.0) || !std::isfinite(o.dt_s)) return "dt must be positive and finite";
  if (!(o.max_body_rate_rad_s > 0.0)) return "max_body_rate must be positive";
  if (o.threads < 0) return "threads must be >= 0 (0: one per hardware thread)";
  o_ = o;
  isa_ = o.auto_isa ? bestIsa() : o.isa;
  if (!cpuRuns(isa_)) return std::string("this CPU does not run the ") + toString(isa_) + " kernel";
  n_ = n;
  stride_ = (static_cast<std::size_t>(n_) + L - 1) / L * L;
  models_.assign(static_cast<std::size_t>(n_), Model());
  trim_u_.assign(static_cast<std::size_t>(n_), RotorArray::Zero());
  reason_.assign(static_cast<std::size_t>(n_), "");
  scalar_why_.assign(static_cast<std::size_t>(n_), "");
  steps_.assign(static_cast<std::size_t>(n_), 0);
  const std::size_t bytes = sizeof(double) * State::kDim * stride_;
  x_store_.reset(static_cast<double*>(std::aligned_alloc(64, bytes)));
  x_ = x_store_.get();
  std::memset(x_, 0, bytes);
  k_ = 0;
  for (int i = 0; i < n_; ++i) {
    if (copies && i > 0) {
      // The same vehicle: its resolved model, trim and reason copied from vehicle 0.
      models_[static_cast<std::size_t>(i)] = models_[0];
      trim_u_[static_cast<std::size_t>(i)] = trim_u_[0];
      scalar_why_[static_cast<std::size_t>(i)] = scalar_why_[0];
      setStateOf(i, stateOf(0));
      continue;
    }
    const Vehicle& v = vehicles[i];  // i = 0 only for copies
    const auto fail = [&](const std::string& why) {
      n_ = 0;
      return "vehicle " + std::to_string(i) + " (" + v.name + "): " + why;
    };
    std::string err = validate(v);
    if (err.empty()) err = models_[static_cast<std::size_t>(i)].init(v);
    if (!err.empty()) return fail(err);
    const Model& m = models_[static_cast<std::size_t>(i)];
    if (o.trim) {
      const TrimResult t = trim(m, 0.0, o.altitude_m);
      if (!t.ok) return fail("no hover trim at " + std::to_string(o.altitude_m) + " m: " + t.reason);
      trim_u_[static_cast<std::size_t>(i)] = t.u;
      setStateOf(i, t.state);
    }
    k_ = std::max(k_, v.n_rotors);
    scalar_why_[static_cast<std::size_t>(i)] = o.vectorise ? scalarWhy(m) : "vectorise is off";
  }
  if (copies) k_ = models_[0].nRotors();
  // Padding lanes past the last vehicle repeat the last block's first vehicle (state, inputs and
  // constants), so that they compute finite numbers; they are never stepped.
  const std::size_t pad_src = stride_ - L;
  for (std::size_t l = static_cast<std::size_t>(n_); l < stride_; ++l)
    for (int j = 0; j < State::kDim; ++j)
      x_[static_cast<std::size_t>(j) * stride_ + l] = x_[static_cast<std::size_t>(j) * stride_ + pad_src];
  blocks_.assign(stride_ / L, Block());
  vectorised_ = 0;
  items_.clear();
  for (std::size_t bi = 0; bi < blocks_.size(); ++bi) {
    Block& b = blocks_[bi];
    b.first = static_cast<int>(bi) * L;
    b.count = std::min(L, n_ - b.first);
    const Vehicle& v0 = models_[static_cast<std::size_t>(b.first)].vehicle();
    b.motor = v0.motor.model;
    b.input = v0.motor.input;
    b.vectorised = true;
    for (int l = 0; l < b.count; ++l) {
      const Vehicle& v = models_[static_cast<std::size_t>(b.first + l)].vehicle();
      b.vectorised = b.vectorised && scalar_why_[static_cast<std::size_t>(b.first + l)].empty() &&
                     v.motor.model == b.motor && v.motor.input == b.input;
    }
    for (int l = 0; l < L; ++l) fillLane(&b, l, models_[static_cast<std::size_t>(b.first + (l < b.count ? l : 0))], o.max_body_rate_rad_s);
    if (b.vectorised) {
      vectorised_ += b.count;
      items_.push_back(static_cast<int>(bi));
    } else {
      for (int l = 0; l < b.count; ++l) {
        std::string& why = scalar_why_[static_cast<std::size_t>(b.first + l)];
        if (why.empty()) why = "shares its block of " + std::to_string(L) + " with other motor models or scalar vehicles";
        items_.push_back(-(b.first + l + 1));
      }
    }
  }
  u_soa_.assign(4 * stride_, 0.0);
  u_scalar_.assign(static_cast<std::size_t>(n_) * kMaxRotors, 0.0);
  each_soa_.assign(static_cast<std::size_t>(each_row::kRows) * stride_, 0.0);
  const int threads = o.threads > 0 ? o.threads : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  diverged_now_.assign(static_cast<std::size_t>(threads), 0);
  for (int w = 1; w < threads; ++w) workers_.emplace_back([this, w] { workerLoop(w); });
  return "";
}

State BatchSim::stateOf(int i) const {
  State s;
  for (int j = 0; j < State::kDim; ++j) s.x[j] = x_[static_cast<std::size_t>(j) * stride_ + static_cast<std::size_t>(i)];
  return s;
}

void BatchSim::setStateOf(int i, const State& s) {
  for (int j = 0; j < State::kDim; ++j) x_[static_cast<std::size_t>(j) * stride_ + static_cast<std::size_t>(i)] = s.x[j];
}

int BatchSim::stepEach(const EachStep& e) {
  const std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
  if (!e.h_s || !e.t_s) throw std::invalid_argument("stepEach: step sizes and times are needed");
  if (!e.lines && (!e.u || e.row_stride < static_cast<std::size_t>(k_)))
    throw std::invalid_argument("stepEach: inputs of " + std::to_string(k_) + " values per vehicle are needed");
  for (int i = 0; e.lines && i < n_; ++i) {
    const MotorParams& mp = models_[static_cast<std::size_t>(i)].vehicle().motor;
    if (mp.model != MotorModel::FirstOrder || mp.input != InputKind::Speed)
      throw std::invalid_argument("vehicle " + std::to_string(i) + ": imposed speeds need a first-order motor with speed inputs");
  }
  const auto row = [&](int k) { return each_soa_.data() + static_cast<std::size_t>(k) * stride_; };
  for (std::size_t i = 0; i < stride_; ++i) {
    // Padding lanes repeat the last block's first vehicle's values, so that they compute finite numbers.
    const std::size_t src = i < static_cast<std::size_t>(n_) ? i : stride_ - L;
    row(each_row::kH)[i] = e.h_s[src];
    row(each_row::kT)[i] = e.t_s[src];
    if (e.lines) {
      const SpeedLine& l = e.lines[src];
      for (int r = 0; r < 4; ++r) {
        row(each_row::kWa + r)[i] = l.w_a[r];
        row(each_row::kWb + r)[i] = l.w_b[r];
      }
      row(each_row::kTa)[i] = l.t_a_s;
      row(each_row::kSpan)[i] = l.span_s;
      row(each_row::kOffset)[i] = l.offset_s;
      row(each_row::kTau)[i] = l.tau_s;
    } else {
      for (int r = 0; r < kMaxRotors; ++r) {
        const double ur = r < k_ ? e.u[src * e.row_stride + static_cast<std::size_t>(r)] : 0.0;
        if (src == i) u_scalar_[i * kMaxRotors + static_cast<std::size_t>(r)] = ur;
        if (r < 4) u_soa_[static_cast<std::size_t>(r) * stride_ + i] = ur;
      }
    }
  }
  each_ = &e;
  const int stopped_now = dispatch(1);
  each_ = nullptr;
  last_step_s_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return stopped_now;
}

int BatchSim::dispatch(long n_steps) {
  for (int& d : diverged_now_) d = 0;
  if (!workers_.empty()) {
    std::unique_lock<std::mutex> lock(mu_);
    job_steps_ = n_steps;
    pending_ = static_cast<long>(workers_.size());
    ++generation_;
    cv_start_.notify_all();
  }
  runItems(0, n_steps);
  if (!workers_.empty()) {
    std::unique_lock<std::mutex> lock(mu_);
    cv_done_.wait(lock, [this] { return pending_ == 0; });
  }
  int total = 0;
  for (int d : diverged_now_) total += d;
  return total;
}

int BatchSim::step(const double* u, std::size_t row_stride, long n_steps) {
  const std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
  const auto done = [&](int diverged) {
    last_step_s_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return diverged;
  };
  if (n_steps < 0) throw std::invalid_argument("n_steps must be >= 0");
  if (row_stride < static_cast<std::size_t>(k_))
    throw std::invalid_argument("inputs: rows of " + std::to_string(row_stride) + " values, the batch needs " + std::to_string(k_));
  // Check every input first: nothing moves if one is out of range.
  for (int i = 0; i < n_; ++i) {
    const Model& m = models_[static_cast<std::size_t>(i)];
    RotorArray ui = RotorArray::Zero();
    for (int r = 0; r < m.nRotors(); ++r) ui[r] = u[static_cast<std::size_t>(i) * row_stride + static_cast<std::size_t>(r)];
    std::string why;
    if (!inputsWithinRange(m, ui, double(steps_[static_cast<std::size_t>(i)]) * o_.dt_s, &why))
      throw std::invalid_argument("vehicle " + std::to_string(i) + " (" + m.vehicle().name + "): " + why);
    for (int r = 0; r < kMaxRotors; ++r) u_scalar_[static_cast<std::size_t>(i) * kMaxRotors + static_cast<std::size_t>(r)] = ui[r];
    for (int r = 0; r < 4; ++r) u_soa_[static_cast<std::size_t>(r) * stride_ + static_cast<std::size_t>(i)] = ui[r];
  }
  for (std::size_t l = static_cast<std::size_t>(n_); l < stride_; ++l)
    for (int r = 0; r < 4; ++r)
      u_soa_[static_cast<std::size_t>(r) * stride_ + l] = u_soa_[static_cast<std::size_t>(r) * stride_ + stride_ - L];
  if (n_steps == 0) return done(0);
  return done(dispatch(n_steps));
}

void BatchSim::workerLoop(int worker) {
  long seen = 0;
  for (;;) {
    long n_steps;
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_start_.wait(lock, [&] { return quit_ || generation_ != seen; });
      if (quit_) return;
      seen = generation_;
      n_steps = job_steps_;
    }
    runItems(worker, n_steps);
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (--pending_ == 0) cv_done_.notify_one();
    }
  }
}

void BatchSim::runItems(int worker, long n_steps) {
  // Items dealt round-robin: blocks cost the same, and so do scalar vehicles.
  const std::size_t n_workers = workers_.size() + 1;
  for (std::size_t k = static_cast<std::size_t>(worker); k < items_.size(); k += n_workers) {
    const int item = items_[k];
    if (item >= 0) stepBlock(worker, item, n_steps);
    else stepScalar(worker, -item - 1, n_steps);
  }
}

void BatchSim::stepBlock(int worker, int bi, long n_steps) {
  const Block& b = blocks_[static_cast<std::size_t>(bi)];
  KernelArgs a;
  a.block = &b;
  a.x = x_ + b.first;
  a.stride = stride_;
  a.u = u_soa_.data() + b.first;
  a.n_steps = n_steps;
  a.dt = o_.dt_s;
  if (each_) {
    a.drive = each_->lines ? KernelDrive::Imposed : KernelDrive::HeldEach;
    a.each = each_soa_.data() + b.first;
  }
  bool any = false;
  for (int l = 0; l < L; ++l) {
    a.active[l] = l < b.count && !diverged(b.first + l) && (!each_ || each_->h_s[b.first + l] > 0.0);
    any = any || a.active[l];
  }
  if (!any) return;
  bool was_active[L];
  std::memcpy(was_active, a.active, sizeof(was_active));
  kernelOf(isa_)(a);
  for (int l = 0; l < b.count; ++l) {
    if (!was_active[l]) continue;
    const int i = b.first + l;
    long& steps = steps_[static_cast<std::size_t>(i)];
    steps += a.fail_step[l];
    if (a.active[l]) continue;
    stopped(worker, i, a.fail[l] == Fail::NotFinite);
  }
}

void BatchSim::stopped(int worker, int i, bool not_finite) {
  const long steps = steps_[static_cast<std::size_t>(i)];
  std::string& why = reason_[static_cast<std::size_t>(i)];
  std::ostringstream os;
  os.precision(4);
  if (not_finite) {
    const double t = each_ ? each_->t_s[i] + each_->h_s[i] : double(steps + 1) * o_.dt_s;
    os << "state became NaN/Inf at t = " << t << " s";
    why = os.str();
  } else if (stateWithinLimits(models_[static_cast<std::size_t>(i)], stateOf(i), double(steps) * o_.dt_s,
                               o_.max_body_rate_rad_s, &why)) {
    // The kernel compares squares; at the limit itself the norm may round to inside it.
    os << "body rate, speed or a rotor speed at its limit at t = " << double(steps) * o_.dt_s << " s";
    why = os.str();
  }
  ++diverged_now_[static_cast<std::size_t>(worker)];
}

void BatchSim::stepScalar(int worker, int i, long n_steps) {
  if (diverged(i)) return;
  const Model& m = models_[static_cast<std::size_t>(i)];
  Input u;
  for (int r = 0; r < kMaxRotors; ++r) u.u[r] = u_scalar_[static_cast<std::size_t>(i) * kMaxRotors + static_cast<std::size_t>(r)];
  State x = stateOf(i);
  long& steps = steps_[static_cast<std::size_t>(i)];
  if (each_) {
    const double h = each_->h_s[i];
    if (!(h > 0.0)) return;
    const State prev = x;
    if (each_->lines) rk4StepImposedSpeeds(m, each_->lines[i], &x, each_->t_s[i], h);
    else integrate(IntegratorKind::Rk4, m, &x, u, h);
    if (!x.x.allFinite()) {
      setStateOf(i, prev);
      stopped(worker, i, true);
      return;
    }
    ++steps;
    setStateOf(i, x);
    return;
  }
  std::string why;
  for (long n = 0; n < n_steps; ++n) {
    const State prev = x;
    integrate(IntegratorKind::Rk4, m, &x, u, o_.dt_s);
    if (!x.x.allFinite()) {
      setStateOf(i, prev);  // the last finite state, as Simulation keeps it
      stopped(worker, i, true);
      return;
    }
    ++steps;
    if (!stateWithinLimits(m, x, double(steps) * o_.dt_s, o_.max_body_rate_rad_s, &why)) {
      setStateOf(i, x);  // kept, as Simulation keeps it for its message
      stopped(worker, i, false);
      return;
    }
  }
  setStateOf(i, x);
}

}  // namespace rb::batch
