#include "rotorbench/model.hpp"

#include <cmath>

#include "rotorbench/motor.hpp"

namespace rb {

const char* toString(Term t) {
  switch (t) {
    case Term::Gravity: return "gravity";
    case Term::Thrust: return "thrust";
    case Term::RotorTorque: return "rotor_torque";
    case Term::ClimbInflow: return "climb_inflow";
    case Term::GroundEffect: return "ground_effect";
    case Term::Gyroscopic: return "gyroscopic";
    case Term::RotorAccel: return "rotor_accel";
    case Term::RateDamping: return "rate_damping";
    case Term::BodyDrag: return "body_drag";
    case Term::RotorDrag: return "rotor_drag";
    case Term::BladeFlapping: return "blade_flapping";
    case Term::GimbalFriction: return "gimbal_friction";
    case Term::kCount: break;
  }
  return "?";
}

State State::atRest(const Eigen::Vector3d& p_W_m, double w_rad_s) {
  State s;
  s.p_W() = p_W_m;
  s.q_WB() = Quat4(1, 0, 0, 0);
  s.w().setConstant(w_rad_s);
  return s;
}

std::string Model::init(const Vehicle& vehicle) {
  v_ = vehicle;
  J_eff_ = v_.J_B_kg_m2;
  if (v_.effects.on(Effect::Gimbal)) J_eff_.diagonal() += v_.effects.gimbal_ring_inertia_kg_m2;
  J_inv_ = J_eff_.inverse();
  diagonal_inertia_ = J_eff_.isDiagonal(0.0) && J_inv_.isDiagonal(0.0);
  inv_mass_ = 1.0 / v_.mass_kg;
  inv_rotor_inertia_ = 1.0 / v_.prop.rotor_inertia_kg_m2;
  gimbal_ = v_.effects.on(Effect::Gimbal);
  ground_effect_ = v_.effects.on(Effect::GroundEffect) && !gimbal_;
  pmsm_ = v_.motor.model == MotorModel::Pmsm;
  instant_ = v_.motor.model == MotorModel::Instant;
  any_rotor_effect_ = v_.effects.on(Effect::ClimbInflow) || ground_effect_ || v_.effects.on(Effect::RotorDrag);
  rotor_radius_m_ = 0.5 * v_.prop.diameter_m;
  climb_inflow_ = v_.effects.on(Effect::ClimbInflow);
  rotor_drag_ = v_.effects.on(Effect::RotorDrag);
  pmsm_c_ = PmsmCoefficients::of(v_.motor);
  inv_tau_up_ = v_.motor.tau_up_s > 0.0 ? 1.0 / v_.motor.tau_up_s : 0.0;
  inv_tau_down_ = v_.motor.tau_down_s > 0.0 ? 1.0 / v_.motor.tau_down_s : 0.0;
  kT_i_.setZero();
  thrust_scale_i_.setZero();
  unit_thrust_scale_ = true;
  x_i_.setZero();
  y_i_.setZero();
  z_i_.setZero();
  spin_i_.setZero();
  mask_.setZero();
  inv_kT_ = 1.0 / v_.prop.kT_N_s2;
  {
    const bool currents = pmsm_ && v_.motor.inductance_H > 0.0;  // i_q is a state only then
    const int w_end = State::kW + (v_.n_rotors <= 4 ? 4 : kMaxRotors);
    live_dim_ = currents ? (v_.n_rotors <= 4 ? State::kIq + 4 : State::kDim) : w_end;
    const bool plain = !gimbal_ && !v_.battery.enabled && !currents && diagonal_inertia_ &&
                       (v_.n_rotors == 4 || v_.n_rotors == kMaxRotors);
    path_ = !plain ? Path::General
            : (any_rotor_effect_ || v_.effects.on(Effect::BodyDrag)) ? Path::Plain
                                                                     : Path::Lean;
  }
  for (int i = 0; i < v_.n_rotors; ++i) {
    mask_[i] = 1.0;
    const RotorGeometry& rg = v_.rotors[static_cast<std::size_t>(i)];
    kT_i_[i] = v_.prop.kT_N_s2 * rg.thrust_scale;
    thrust_scale_i_[i] = rg.thrust_scale;
    unit_thrust_scale_ = unit_thrust_scale_ && rg.thrust_scale == 1.0;
    x_i_[i] = rg.r_B_m[0];
    y_i_[i] = rg.r_B_m[1];
    z_i_[i] = rg.r_B_m[2];
    spin_i_[i] = double(rg.spin);
  }
  if (v_.effects.on(Effect::ClimbInflow)) {
    const std::string err = aero_.init(v_.prop.kT_N_s2, v_.prop.kQ_N_m_s2, v_.prop.diameter_m,
                                       v_.prop.pitch_m, v_.air_density_kg_m3);
    if (!err.empty()) return err;
    aero_.buildDescentTable();  // descents in the vortex-ring range without Newton iterations
  }
  if (v_.motor.input == InputKind::Duty && !v_.battery.enabled)
    return "motor.input = \"duty\" needs [battery] enabled = true";
  if ((v_.motor.input == InputKind::Voltage || v_.motor.input == InputKind::Duty) &&
      v_.motor.model != MotorModel::Pmsm)
    return "motor.input voltage/duty needs motor.model = \"pmsm\"";
  if (v_.motor.model == MotorModel::Pmsm &&
      !(v_.motor.input == InputKind::Voltage || v_.motor.input == InputKind::Duty))
    return "motor.model = \"pmsm\" needs motor.input = \"voltage\" or \"duty\"";
  return "";
}

template <class A>
A Model::commandedSpeedsOf(const A& u, const A& mask) const {
  A w = A::Zero();
  switch (v_.motor.input) {
    case InputKind::Speed: w = u; break;
    case InputKind::Thrust: w = (u.max(0.0) * inv_kT_).sqrt(); break;  // no thrust command below 0
    case InputKind::Throttle: w = v_.motor.throttle_gain_rad_s * u + v_.motor.throttle_offset_rad_s; break;
    default: break;
  }
  return w * mask;
}

RotorArray Model::commandedSpeeds(const RotorArray& u) const { return commandedSpeedsOf(u, mask_); }

void Model::rotorThrustTorque(double w, double Vc, double* T, double* Q) const {
  *T = v_.prop.kT_N_s2 * w * w;
  *Q = v_.prop.kQ_N_m_s2 * w * w;
  if (v_.effects.on(Effect::ClimbInflow)) aero_.thrustTorque(w, Vc, T, Q);
}

double Model::inputForSpeed(double w, double Vc, double battery_V) const {
  switch (v_.motor.input) {
    case InputKind::Speed: return w;
    case InputKind::Thrust: return v_.prop.kT_N_s2 * w * w;
    case InputKind::Throttle: return (w - v_.motor.throttle_offset_rad_s) / v_.motor.throttle_gain_rad_s;
    case InputKind::Voltage:
    case InputKind::Duty: {
      double T, Q;
      rotorThrustTorque(w, Vc, &T, &Q);
      const double V = pmsmVoltageForTorque_V(v_.motor, w, Q);
      return v_.motor.input == InputKind::Voltage ? V : V / battery_V;
    }
  }
  return 0.0;
}

void Model::inputRange(double* lo, double* hi) const {
  const double wmax = v_.prop.max_speed_rad_s;
  switch (v_.motor.input) {
    case InputKind::Speed: *lo = 0.0; *hi = wmax; break;
    case InputKind::Thrust: *lo = 0.0; *hi = v_.prop.kT_N_s2 * wmax * wmax; break;
    case InputKind::Throttle:
    case InputKind::Duty: *lo = 0.0; *hi = 1.0; break;
    case InputKind::Voltage: *lo = -v_.motor.max_voltage_V; *hi = v_.motor.max_voltage_V; break;
  }
}

void Model::project(State* x, const Input& u) const {
  x->q_WB().normalize();
  if (v_.motor.model == MotorModel::Instant)
    x->w() = commandedSpeeds(u.u).matrix();
}

void Model::derivative(const State& s, const Input& in, State* sd, Terms* terms) const {
  // Quads and smaller take 4-wide rotor arrays: half the arithmetic of all kMaxRotors slots.
  // Terms: only the GUI, the logs and the diagnosis ask for them, never the step loop; they
  // take the general body, which computes every switch at run time.
  const bool quad = v_.n_rotors <= 4;
  if (terms != nullptr) {
    if (quad) derivativeN<4, Path::General, true>(s, in, sd, terms);
    else derivativeN<kMaxRotors, Path::General, true>(s, in, sd, terms);
  } else if (quad) {
    if (path_ == Path::Lean) derivativeN<4, Path::Lean, false>(s, in, sd, nullptr);
    else if (path_ == Path::Plain) derivativeN<4, Path::Plain, false>(s, in, sd, nullptr);
    else derivativeN<4, Path::General, false>(s, in, sd, nullptr);
  } else {
    if (path_ == Path::Lean) derivativeN<kMaxRotors, Path::Lean, false>(s, in, sd, nullptr);
    else if (path_ == Path::Plain) derivativeN<kMaxRotors, Path::Plain, false>(s, in, sd, nullptr);
    else derivativeN<kMaxRotors, Path::General, false>(s, in, sd, nullptr);
  }
}

template <int N, Model::Path kPath, bool kTerms>
void Model::derivativeN(const State& s, const Input& in, State* sd, Terms* terms) const {
  // Hot path: runtime flags were resolved in init(). The rotors' contributions are per-rotor
  // arrays reduced once in stage 3 (thrust along -z_B and spin axes along +-z_B are fixed in the
  // body); the named terms are formed one by one only when Terms are asked for.
  const EffectParams& e = v_.effects;
  const MotorParams& mp = v_.motor;
  const int n = v_.n_rotors;
  // The switches kPath fixes (false when it holds, as init() checked; tested:
  // Model.SpecialisedPathsEqualTheGeneralPath). Constants then, so their blocks compile away.
  static_assert(!kTerms || kPath == Path::General, "Terms are filled by the general body only");
  constexpr bool kPlain = kPath != Path::General, kLean = kPath == Path::Lean;
  const bool any_rotor_effect = !kLean && any_rotor_effect_, gimbal = !kPlain && gimbal_;
  const bool body_drag = !kLean && e.on(Effect::BodyDrag), battery = !kPlain && v_.battery.enabled;
  const bool inductive = !kPlain && mp.inductance_H > 0.0, diagonal_inertia = kPlain || diagonal_inertia_;
  const Quat4 q_WB = s.q_WB();
  // The lean path needs only R_WB's third column (z_B in W: thrust direction); the rest of the
  // matrix only with the drag or ground terms, and in Terms.
  const Eigen::Matrix3d R_WB = kLean ? Eigen::Matrix3d(Eigen::Matrix3d::Zero()) : quatToRotation(q_WB);
  const Eigen::Vector3d z_B_W = kLean ? bodyZInWorld(q_WB) : Eigen::Vector3d(R_WB.col(2));
  const Eigen::Vector3d omega_B = s.omega_B();
  // Air-relative velocity in body axes (still air). On the gimbal the body does not translate.
  const bool airspeed_used = any_rotor_effect || body_drag;
  const Eigen::Vector3d v_B = (gimbal || !airspeed_used) ? Eigen::Vector3d::Zero()
                                                         : Eigen::Vector3d(R_WB.transpose() * s.v_W());
  const double kQ = v_.prop.kQ_N_m_s2, J_r = v_.prop.rotor_inertia_kg_m2;

  // --- Stage 1: rotor aerodynamics from the rotor speeds ---
  // The first N >= n_rotors rotor slots at once as fixed-size arrays (SIMD, no per-rotor
  // branches). Slots past n_rotors have zero constants and their inputs and speeds are masked to
  // zero, so everything computed for them is exactly zero.
  using Arr = Eigen::Array<double, N, 1>;
  const Arr mask = mask_.head<N>(), kT_i = kT_i_.head<N>(), x_i = x_i_.head<N>(), y_i = y_i_.head<N>(),
            spin_i = spin_i_.head<N>();
  // Not u * mask: junk (NaN) past n_rotors stays out. When every slot is a rotor (always with
  // kPlain) there is nothing to mask.
  const bool all_slots = kPlain || n == N;
  const Arr u = all_slots ? Arr(in.u.head<N>()) : Arr((mask > 0.0).select(in.u.head<N>(), 0.0));
  const Arr w_cmd = pmsm_ ? Arr(Arr::Zero()) : commandedSpeedsOf(u, mask);
  const Arr w_i = instant_ ? w_cmd : all_slots ? Arr(s.w().head<N>().array()) : Arr(s.w().head<N>().array() * mask);
  const Arr w_abs_w = w_i * w_i.abs();  // signed w^2: a reversed rotor pushes the other way
  const Arr T0_i = kT_i * w_abs_w;      // static thrust kT w^2 (000 eq. 1.6)
  Arr T_i = T0_i;
  Arr Q_i = kQ * w_abs_w;               // static drag torque kQ w^2
  // What the rotor effects add per rotor: thrust changes (along -z_B) from climb inflow and
  // ground effect, the in-plane rotor drag force (Fx, Fy) at the hub and the flapping moment
  // (Mx, My). Summed once with the hub moments in stage 3; per term only for Terms.
  Arr dT_inflow = Arr::Zero(), dT_ground = Arr::Zero(), Fx_i = Arr::Zero(), Fy_i = Arr::Zero(),
      Mx_i = Arr::Zero(), My_i = Arr::Zero();
  const Arr z_i = z_i_.head<N>();
  if (any_rotor_effect) {
    // Hub air velocities v_B + omega_B x r_i of all slots at once (zero geometry past n_rotors).
    const Arr vx = v_B[0] + (omega_B[1] * z_i - omega_B[2] * y_i);
    const Arr vy = v_B[1] + (omega_B[2] * x_i - omega_B[0] * z_i);
    const Arr vz = v_B[2] + (omega_B[0] * y_i - omega_B[1] * x_i);
    if (climb_inflow_) {
      // Axial velocity of the disc: climbing (moving along -z_B) is positive.
      Arr T_axial, Q_axial;
      aero_.thrustTorque<N>(w_i, -vz, n, &T_axial, &Q_axial);
      T_i = unit_thrust_scale_ ? T_axial : Arr(T_axial * thrust_scale_i_.head<N>());
      Q_i = Q_axial;
      dT_inflow = T_i - T0_i;
    }
    if (ground_effect_) {
      // Rotor heights above the ground z_W = 0: the z_W row of p_W + R_WB r_B.
      const Arr h = -(s.p_W()[2] + (R_WB(2, 0) * x_i + R_WB(2, 1) * y_i + R_WB(2, 2) * z_i));
      const Arr T_out_of_ground = T_i;
      T_i *= groundEffectRatio<N>(h, rotor_radius_m_);
      dT_ground = T_i - T_out_of_ground;
    }
    if (rotor_drag_) {
      // rotorDragWrench and flappingTorque_B per rotor: in-plane force -k w v_perp at the hub and
      // the flapping moment k_f w (e_z x v_perp) = k_f w (-v_y, v_x, 0).
      const Arr kw = e.rotor_drag_k_N_s2 * w_i, fw = e.flap_k_N_m_s2 * w_i;
      Fx_i = -kw * vx;
      Fy_i = -kw * vy;
      Mx_i = -fw * vy;
      My_i = fw * vx;
    }
  }
  // Spin axis n = -spin z_B: momentum J_r w n.
  const double h_z = -J_r * (spin_i * w_i).sum();

  // --- Stage 2: motors (and battery) ---
  Arr w_dot = Arr::Zero(), V_i = Arr::Zero(), I_i = Arr::Zero(),
             di_dt = Arr::Zero();
  double battery_V = 0.0, battery_A = 0.0;
  if (pmsm_) {
    const bool duty = battery && mp.input == InputKind::Duty;  // init(): duty needs the battery
    double Vbus = battery ? batteryOpenCircuit_V(v_.battery, s.charge_C()) : 0.0;
    // Duty inputs couple the pack voltage and the motor currents; a few fixed-point passes
    // converge since R_int is small against the motors' back-EMF impedance.
    const int passes = duty ? 3 : 1;
    for (int pass = 0; pass < passes; ++pass) {
      V_i = duty ? Arr(u * Vbus) : u;
      I_i = inductive ? Arr(s.i_q().head<N>().array() * mask) : pmsm_c_.current_A(V_i, w_i);
      if (battery) {
        const double P = pmsm_c_.power_W(I_i, w_i).sum();
        battery_V = batteryTerminal_V(v_.battery, s.charge_C(), P);
        battery_A = P / battery_V;
        Vbus = battery_V;
      }
    }
    w_dot = (pmsm_c_.tau_per_A * I_i - Q_i) * inv_rotor_inertia_;
    if (inductive) di_dt = pmsm_c_.currentRate_A_s(V_i, w_i, I_i);
  } else if (!instant_) {
    // First-order lag (seed 001 §3.5) with the inverse time constants resolved in init(): spin-up
    // on the positive part of the speed error, spin-down on the negative part (min/max, no
    // per-lane branch).
    const Arr dw = w_cmd - w_i;
    w_dot = dw.max(0.0) * inv_tau_up_ + dw.min(0.0) * inv_tau_down_;
  }
  // --- Stage 3: body contributions ---
  // The rotors' force and moment summed once over the rotors. Thrust T along -z_B at hub r
  // (thrustWrench), in-plane force F at the hub with moment r x F = (-r_z F_y, r_z F_x,
  // r_x F_y - r_y F_x) (rotorDragWrench), flapping moment (M_x, M_y, 0); about the spin axis
  // n = -spin z_B the drag torque -Q n = spin Q z_B and, when that effect is on, the reaction to
  // rotor acceleration -J_r w_dot n = spin J_r w_dot z_B.
  const bool accel = e.on(Effect::RotorAccel);
  const Arr Qz_i = accel ? Arr(Q_i + J_r * w_dot) : Q_i;
  // Every body force but gravity, which enters Newton's law in the world frame below.
  Eigen::Vector3d F_B, tau_B;
  if (any_rotor_effect) {
    F_B = Eigen::Vector3d(Fx_i.sum(), Fy_i.sum(), -T_i.sum());
    tau_B = Eigen::Vector3d((Mx_i - y_i * T_i - z_i * Fy_i).sum(), (My_i + x_i * T_i + z_i * Fx_i).sum(),
                            (spin_i * Qz_i + x_i * Fy_i - y_i * Fx_i).sum());
  } else {
    F_B = Eigen::Vector3d(0.0, 0.0, -T_i.sum());
    tau_B = Eigen::Vector3d(-(y_i * T_i).sum(), (x_i * T_i).sum(), (spin_i * Qz_i).sum());
  }
  // The switchable body terms, added only when on. -omega x (0, 0, h_z) = (-omega_y h_z,
  // omega_x h_z, 0) is the gyroscopic torque.
  const bool gyro = e.on(Effect::Gyroscopic);
  const double gyro_tx = gyro ? -omega_B[1] * h_z : 0.0, gyro_ty = gyro ? omega_B[0] * h_z : 0.0;
  tau_B[0] += gyro_tx;
  tau_B[1] += gyro_ty;
  Eigen::Vector3d tau_damping = Eigen::Vector3d::Zero(), F_drag = Eigen::Vector3d::Zero(),
                  tau_friction = Eigen::Vector3d::Zero();
  if (e.on(Effect::RateDamping)) {
    tau_damping = rateDampingTorque_B(omega_B, e.rate_damping_N_m_s);
    tau_B += tau_damping;
  }
  if (body_drag) {
    F_drag = bodyDragForce_B(v_B, e.body_cda_m2, v_.air_density_kg_m3);
    F_B += F_drag;
  }
  if (gimbal) {
    tau_friction = gimbalFrictionTorque_B(omega_B, e.gimbal_viscous_N_m_s, e.gimbal_coulomb_N_m);
    tau_B += tau_friction;
  }

  // --- Stage 4: Newton-Euler ---
  sd->x[State::kUnused0] = sd->x[State::kUnused1] = 0.0;
  if (gimbal) {
    sd->p_W().setZero();
    sd->v_W().setZero();
  } else {
    sd->p_W() = s.v_W();
    // Without drag terms the body force is along z_B only, and R_WB F_B is R_WB's third column
    // times F_z (the same products without the zero ones).
    if (airspeed_used) sd->v_W() = R_WB * F_B * inv_mass_;
    else sd->v_W() = z_B_W * F_B[2] * inv_mass_;
    sd->v_W()[2] += kGravity_m_s2;  // NED: gravity along +z_W
  }
  sd->q_WB() = quatDerivative(q_WB, omega_B);
  if (diagonal_inertia) {
    // Principal axes (most presets): the same products without the zero off-diagonal terms.
    sd->omega_B() = J_inv_.diagonal().cwiseProduct(tau_B - omega_B.cross(J_eff_.diagonal().cwiseProduct(omega_B)));
  } else {
    sd->omega_B() = J_inv_ * (tau_B - omega_B.cross(J_eff_ * omega_B));
  }
  // Slots past n_rotors are exactly zero: their inputs and speeds were masked and their
  // constants are zero (tested: Model.AllRotorSlotsAtOnceEqualThePerRotorDefinitions).
  sd->w().head<N>() = w_dot.matrix();
  sd->i_q().head<N>() = di_dt.matrix();
  if constexpr (N < kMaxRotors) {
    sd->w().tail<kMaxRotors - N>().setZero();
    sd->i_q().tail<kMaxRotors - N>().setZero();
  }
  sd->charge_C() = battery_A;

  if constexpr (kTerms) {
    const auto put = [terms](Term t, const Eigen::Vector3d& F, const Eigen::Vector3d& tau) {
      terms->wrench[static_cast<std::size_t>(t)].F_B_N = F;
      terms->wrench[static_cast<std::size_t>(t)].tau_B_N_m = tau;
    };
    const Eigen::Vector3d zero = Eigen::Vector3d::Zero();
    // R_WB^T (0, 0, m g).
    const Eigen::Vector3d F_gravity_B = v_.mass_kg * kGravity_m_s2 * R_WB.row(2).transpose();
    // The rotors' terms one by one (the hot path above sums them at once).
    const auto thrustSum = [&x_i, &y_i](const Arr& T) {  // sum of thrustWrench(r_i, T_i)
      return Wrench{Eigen::Vector3d(0.0, 0.0, -T.sum()), Eigen::Vector3d(-(y_i * T).sum(), (x_i * T).sum(), 0.0)};
    };
    put(Term::Gravity, F_gravity_B, zero);
    const Wrench thrust = thrustSum(T0_i), inflow = thrustSum(dT_inflow), ground = thrustSum(dT_ground);
    put(Term::Thrust, thrust.F_B_N, thrust.tau_B_N_m);
    put(Term::RotorTorque, zero, Eigen::Vector3d(0, 0, (spin_i * Q_i).sum()));
    put(Term::ClimbInflow, inflow.F_B_N, inflow.tau_B_N_m);
    put(Term::GroundEffect, ground.F_B_N, ground.tau_B_N_m);
    put(Term::Gyroscopic, zero, Eigen::Vector3d(gyro_tx, gyro_ty, 0.0));
    put(Term::RotorAccel, zero, Eigen::Vector3d(0, 0, accel ? J_r * (spin_i * w_dot).sum() : 0.0));
    put(Term::RateDamping, zero, tau_damping);
    put(Term::BodyDrag, F_drag, zero);
    put(Term::RotorDrag, Eigen::Vector3d(Fx_i.sum(), Fy_i.sum(), 0.0),
        Eigen::Vector3d(-(z_i * Fy_i).sum(), (z_i * Fx_i).sum(), (x_i * Fy_i - y_i * Fx_i).sum()));
    put(Term::BladeFlapping, zero, Eigen::Vector3d(Mx_i.sum(), My_i.sum(), 0.0));
    put(Term::GimbalFriction, zero, tau_friction);
    terms->thrust_N.setZero();
    terms->thrust_N.head<N>() = T_i;
    terms->torque_N_m.setZero();
    terms->torque_N_m.head<N>() = Q_i;
    terms->w_cmd_rad_s.setZero();
    terms->w_cmd_rad_s.head<N>() = w_cmd;
    terms->voltage_V.setZero();
    terms->voltage_V.head<N>() = V_i;
    terms->current_A.setZero();
    terms->current_A.head<N>() = I_i;
    terms->battery_V = battery_V;
    terms->battery_A = battery_A;
    terms->specific_force_B = F_B * inv_mass_;
    terms->total.F_B_N = F_B + F_gravity_B;
    terms->total.tau_B_N_m = tau_B;
  }
}

}  // namespace rb
