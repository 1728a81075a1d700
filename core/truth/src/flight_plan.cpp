// The truth generator's flight plans: the segments that excite each hidden effect, the random
// mix that fills the rest of the flight, and each segment's setpoint over time.
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <sstream>

#include "flight_internal.hpp"

namespace rb::truth {

using Eigen::Vector3d;
using detail::design;
using detail::Envelope;
using detail::kDeg;
using detail::kPi;
using detail::rotorDiameter;
using detail::SegmentState;
using detail::segmentEnd;

// ---------------------------------------------------------------------------------------------
// Flight plans and their setpoints.

namespace detail {

double rotorDiameter(const TruthVehicle& v) { return 2.0 * v.blades[0].radius_m; }

}  // namespace detail

namespace {

const Envelope& envelope(const TruthVehicle& v) { return design(v.cls).env; }
double rotorZ(const TruthVehicle& v) { return design(v.cls).rotor_z_m; }

// Trapezoidal move of length d (>= 0) at speed V with acceleration a: position, speed and
// acceleration at t.
void trapezoid(double d, double V, double a, double t, double* x, double* xd, double* xdd = nullptr) {
  double dummy;
  if (!xdd) xdd = &dummy;
  *xdd = 0.0;
  if (d <= 0.0) {
    *x = 0.0;
    *xd = 0.0;
    return;
  }
  double ta = V / a;
  double Vp = V;
  if (a * ta * ta > d) {  // triangular
    ta = std::sqrt(d / a);
    Vp = a * ta;
  }
  const double dc = d - a * ta * ta;
  const double tc = dc / Vp;
  if (t <= 0.0) {
    *x = 0.0;
    *xd = 0.0;
  } else if (t < ta) {
    *x = 0.5 * a * t * t;
    *xd = a * t;
    *xdd = a;
  } else if (t < ta + tc) {
    *x = 0.5 * a * ta * ta + Vp * (t - ta);
    *xd = Vp;
  } else if (t < 2 * ta + tc) {
    const double tr = 2 * ta + tc - t;
    *x = d - 0.5 * a * tr * tr;
    *xd = a * tr;
    *xdd = -a;
  } else {
    *x = d;
    *xd = 0.0;
  }
}
double trapezoidTime(double d, double V, double a) {
  if (d <= 0.0) return 0.0;
  const double ta = V / a;
  if (a * ta * ta > d) return 2.0 * std::sqrt(d / a);
  return 2.0 * ta + (d - a * ta * ta) / V;
}

}  // namespace

namespace detail {

// Setpoint of one segment at time tr after its start (p0, yaw0: the setpoint it starts from).
// `amplitude` of vertical moves: m/s up; of ground segments: the target rotor height in
// diameters; translation and vertical distances are stored in width_s.
Setpoint segmentSetpoint(const TruthVehicle& v, const Segment& s, const SegmentState& st, double tr) {
  const Envelope& e = envelope(v);
  Setpoint sp;
  sp.position_W_m = st.p0;
  sp.yaw_rad = st.yaw0;
  switch (s.kind) {
    case SegmentKind::Hover: break;
    case SegmentKind::RollDoublet:
    case SegmentKind::PitchDoublet:
      if (tr < 2.0 * s.width_s) {
        sp.attitude_mode = true;
        const double a = tr < s.width_s ? s.amplitude : -s.amplitude;
        (s.kind == SegmentKind::RollDoublet ? sp.roll_rad : sp.pitch_rad) = a;
      }
      break;
    case SegmentKind::YawDoublet: {
      const double w = s.width_s, A = s.amplitude;
      if (tr < w) {
        sp.yaw_rate_rad_s = A;
        sp.yaw_rad = st.yaw0 + A * tr;
      } else if (tr < 2 * w) {
        sp.yaw_rate_rad_s = -A;
        sp.yaw_rad = st.yaw0 + A * w - A * (tr - w);
      }
      break;
    }
    case SegmentKind::Translate: {
      const double d = s.width_s;  // distance
      double x, xd, xdd;
      trapezoid(d, s.amplitude, e.accel_limit, tr, &x, &xd, &xdd);
      const Vector3d dir(std::cos(s.heading_rad), std::sin(s.heading_rad), 0.0);
      sp.position_W_m = st.p0 + x * dir;
      sp.velocity_W_m_s = xd * dir;
      sp.accel_W_m_s2 = xdd * dir;
      break;
    }
    case SegmentKind::Vertical: {
      const double d = s.width_s;
      double x, xd, xdd;
      trapezoid(d, std::fabs(s.amplitude), e.vertical_accel, tr, &x, &xd, &xdd);
      const double sgn = s.amplitude > 0.0 ? -1.0 : 1.0;  // up is -z
      sp.position_W_m.z() = st.p0.z() + sgn * x;
      sp.velocity_W_m_s.z() = sgn * xd;
      sp.accel_W_m_s2.z() = sgn * xdd;
      break;
    }
    case SegmentKind::GroundHover:
    case SegmentKind::TouchAndGo: {
      const double D = rotorDiameter(v);
      const double z_target = -(s.amplitude * D) - rotorZ(v);  // CoG z for that hub height
      const double d = z_target - st.p0.z();                   // > 0: descend
      double x, xd;
      trapezoid(std::fabs(d), e.ground_speed, 0.5 * e.vertical_accel, tr, &x, &xd);
      const double t_move = trapezoidTime(std::fabs(d), e.ground_speed, 0.5 * e.vertical_accel);
      const double sgn = d > 0.0 ? 1.0 : -1.0;
      if (s.kind == SegmentKind::GroundHover || tr <= t_move) {
        sp.position_W_m.z() = st.p0.z() + sgn * x;
        sp.velocity_W_m_s.z() = sgn * xd;
      } else {
        // Touch and go: straight back up to where the segment began.
        double x2, xd2;
        trapezoid(std::fabs(d), e.ground_speed, 0.5 * e.vertical_accel, tr - t_move, &x2, &xd2);
        sp.position_W_m.z() = z_target - sgn * x2;
        sp.velocity_W_m_s.z() = -sgn * xd2;
      }
      break;
    }
  }
  return sp;
}

// Where the setpoint ends (the next segment's start).
SegmentState segmentEnd(const TruthVehicle& v, const Segment& s, const SegmentState& st) {
  SegmentState e = st;
  const Setpoint sp = segmentSetpoint(v, s, st, 1e9);
  e.p0 = sp.position_W_m;
  e.yaw0 = sp.yaw_rad;
  return e;
}

}  // namespace detail

namespace {

struct MixWeights {
  double hover, att, yaw, translate, vertical, ground_hover, touch;
};

// Segment kinds every flight of a case contains (the excitation its hidden effect needs).
std::vector<SegmentKind> primarySegments(Hidden h) {
  using K = SegmentKind;
  switch (h) {
    case Hidden::None: return {K::RollDoublet, K::PitchDoublet, K::YawDoublet, K::Vertical};
    case Hidden::InertiaZ:
    case Hidden::RotorInertia:
    case Hidden::TorqueCoeff: return {K::YawDoublet, K::YawDoublet, K::Vertical};
    case Hidden::Mass:
    case Hidden::ThrustCoeff:
    case Hidden::BatterySag: return {K::Vertical, K::Vertical, K::Hover};
    case Hidden::BodyDrag:
    case Hidden::RotorDrag:
    case Hidden::Gust: return {K::Translate, K::Translate};
    case Hidden::Payload: return {K::Translate, K::RollDoublet, K::PitchDoublet};
    case Hidden::GroundEffect: return {K::GroundHover, K::TouchAndGo};
    default: return {K::RollDoublet, K::PitchDoublet, K::YawDoublet};
  }
}

MixWeights mixFor(Hidden h) {
  switch (h) {
    case Hidden::None: return {0.2, 0.35, 0.15, 0.1, 0.2, 0, 0};
    case Hidden::InertiaZ:
    case Hidden::RotorInertia: return {0.15, 0.3, 0.4, 0, 0.15, 0, 0};
    case Hidden::TorqueCoeff: return {0.1, 0.2, 0.4, 0, 0.3, 0, 0};
    case Hidden::Mass:
    case Hidden::ThrustCoeff:
    case Hidden::BatterySag: return {0.3, 0.2, 0.1, 0, 0.4, 0, 0};
    case Hidden::BodyDrag:
    case Hidden::RotorDrag: return {0.15, 0.2, 0.05, 0.5, 0.1, 0, 0};
    case Hidden::Gust: return {0.35, 0.15, 0.05, 0.4, 0.05, 0, 0};
    case Hidden::Payload: return {0.2, 0.3, 0.05, 0.3, 0.15, 0, 0};
    case Hidden::GroundEffect: return {0, 0.1, 0.05, 0, 0, 0.5, 0.35};
    default: return {0.15, 0.5, 0.2, 0, 0.15, 0, 0};  // inertia, latency, filters, motors, geometry
  }
}

}  // namespace

std::string Segment::text() const {
  std::ostringstream s;
  s.precision(3);
  s << std::fixed << t0_s << "-" << (t0_s + duration_s) << " ";
  s.unsetf(std::ios::fixed);
  s.precision(4);
  switch (kind) {
    case SegmentKind::Hover: s << "hover"; break;
    case SegmentKind::RollDoublet: s << "roll_doublet " << amplitude / kDeg << " deg " << width_s << " s"; break;
    case SegmentKind::PitchDoublet: s << "pitch_doublet " << amplitude / kDeg << " deg " << width_s << " s"; break;
    case SegmentKind::YawDoublet: s << "yaw_rate_doublet " << amplitude << " rad/s " << width_s << " s"; break;
    case SegmentKind::Translate: s << "translate " << amplitude << " m/s " << width_s << " m heading " << heading_rad / kDeg << " deg"; break;
    case SegmentKind::Vertical: s << (amplitude > 0 ? "climb " : "descent ") << std::fabs(amplitude) << " m/s " << width_s << " m"; break;
    case SegmentKind::GroundHover: s << "ground_hover rotor height " << amplitude << " D"; break;
    case SegmentKind::TouchAndGo: s << "touch_and_go rotor height " << amplitude << " D"; break;
  }
  return s.str();
}

namespace {

// What every segment draw of one plan needs.
struct PlanContext {
  const TruthVehicle& v;
  Hidden hidden;
  const Envelope& e;
  double D;      ///< rotor diameter
  double h_min;  ///< lowest rotor height in diameters
};

// The kind drawn from the mix weights (one draw).
SegmentKind drawKind(const MixWeights& w, double wsum, Rng& rng) {
  const double u = rng.uniform() * wsum;
  double acc = 0.0;
  SegmentKind k = SegmentKind::Hover;
  const std::pair<double, SegmentKind> table[] = {
      {w.hover, SegmentKind::Hover},         {w.att, SegmentKind::RollDoublet},
      {w.yaw, SegmentKind::YawDoublet},      {w.translate, SegmentKind::Translate},
      {w.vertical, SegmentKind::Vertical},   {w.ground_hover, SegmentKind::GroundHover},
      {w.touch, SegmentKind::TouchAndGo}};
  for (const auto& [wt, kind] : table) {
    acc += wt;
    if (u < acc) {
      k = kind;
      break;
    }
  }
  return k;
}

// A segment of kind k starting from st: its parameters and duration (s.kind may turn a roll
// doublet into a pitch doublet unless it was forced).
void drawSegment(const PlanContext& c, SegmentKind k, bool was_forced, const SegmentState& st, Rng& rng, Segment* seg) {
  const Envelope& e = c.e;
  Segment& s = *seg;
  s.kind = k;
  const double alt = -st.p0.z();
  switch (k) {
    case SegmentKind::Hover:
      s.duration_s = (c.hidden == Hidden::Mass || c.hidden == Hidden::ThrustCoeff || c.hidden == Hidden::BatterySag)
                         ? rng.uniform(2.0, 4.0)
                         : rng.uniform(1.0, 2.5);
      break;
    case SegmentKind::PitchDoublet:
    case SegmentKind::RollDoublet:
      if (!was_forced && rng.uniform() < 0.5) s.kind = SegmentKind::PitchDoublet;
      s.amplitude = (rng.uniform() < 0.5 ? -1.0 : 1.0) * rng.uniform(e.doublet_min_rad, e.doublet_max_rad);
      s.width_s = rng.uniform(e.doublet_width_min_s, e.doublet_width_max_s);
      s.duration_s = 2.0 * s.width_s + rng.uniform(1.5, 2.5);
      break;
    case SegmentKind::YawDoublet:
      s.amplitude = (rng.uniform() < 0.5 ? -1.0 : 1.0) * rng.uniform(e.yaw_rate_min, e.yaw_rate_max);
      s.width_s = rng.uniform(e.yaw_width_min_s, e.yaw_width_max_s);
      s.duration_s = 2.0 * s.width_s + rng.uniform(1.0, 2.0);
      break;
    case SegmentKind::Translate: {
      const double vmax = c.hidden == Hidden::None ? e.translate_min + 0.2 * (e.translate_max - e.translate_min)
                                                   : e.translate_max;
      s.amplitude = rng.uniform(e.translate_min, vmax);
      const double cruise = rng.uniform(1.5, 3.0);
      s.width_s = s.amplitude * (cruise + s.amplitude / e.accel_limit);  // distance
      s.heading_rad = rng.uniform(0.0, 2.0 * kPi);
      s.duration_s = trapezoidTime(s.width_s, s.amplitude, e.accel_limit) + rng.uniform(1.0, 1.5);
      break;
    }
    case SegmentKind::Vertical: {
      const double speed = rng.uniform(e.vertical_min, e.vertical_max);
      const double want = speed * rng.uniform(1.0, 2.0) + speed * speed / e.vertical_accel;
      const double room_up = e.max_alt_m - alt, room_down = alt - e.min_alt_m;
      bool up = rng.uniform() < 0.5;
      if (room_up < want && room_down >= want) up = false;
      if (room_down < want && room_up >= want) up = true;
      const double room = up ? room_up : room_down;
      const double dist = std::clamp(want, 0.0, std::max(room, 0.0));
      s.amplitude = up ? speed : -speed;
      s.width_s = dist;
      s.duration_s = trapezoidTime(dist, speed, e.vertical_accel) + rng.uniform(1.0, 1.5);
      break;
    }
    case SegmentKind::GroundHover:
    case SegmentKind::TouchAndGo: {
      // Touch and go: down to the lowest height and straight back; ground hover: anywhere
      // between the lowest height and 3 diameters.
      s.amplitude = k == SegmentKind::TouchAndGo ? c.h_min : rng.uniform(c.h_min, 3.0);
      const double d = std::fabs((-(s.amplitude * c.D) - rotorZ(c.v)) - st.p0.z());
      const double tm = trapezoidTime(d, e.ground_speed, 0.5 * e.vertical_accel);
      s.duration_s = (k == SegmentKind::TouchAndGo ? 2.0 * tm : tm) + rng.uniform(1.0, 2.0);
      break;
    }
  }
}

}  // namespace

FlightPlan makePlan(const TruthVehicle& v, Hidden hidden, double magnitude, double duration_s, std::uint64_t seed) {
  Rng rng(seed);
  const Envelope& e = envelope(v);
  const double D = rotorDiameter(v);
  FlightPlan plan;
  plan.duration_s = duration_s;
  const bool ground = hidden == Hidden::GroundEffect;
  const double start_alt = ground ? 3.5 * D + rotorZ(v) : e.start_alt_m;  // CoG height
  plan.start_W_m = Vector3d(0.0, 0.0, -start_alt);
  const MixWeights w = mixFor(hidden);
  const double wsum = w.hover + w.att + w.yaw + w.translate + w.vertical + w.ground_hover + w.touch;
  SegmentState st;
  st.p0 = plan.start_W_m;
  double t = 0.0;
  {
    Segment s;
    s.kind = SegmentKind::Hover;
    s.duration_s = rng.uniform(1.0, 2.0);
    plan.segments.push_back(s);
    t = s.duration_s;
  }
  const double h_min = ground ? std::max(magnitude, 0.3) : 3.0;  // rotor heights in diameters
  const PlanContext c{v, hidden, e, D, h_min};
  // The segments that excite the hidden effect come first (in random order), then random ones.
  std::vector<SegmentKind> forced = primarySegments(hidden);
  for (std::size_t i = forced.size(); i > 1; --i) std::swap(forced[i - 1], forced[rng.integer(0, static_cast<int>(i) - 1)]);
  std::size_t next_forced = 0;
  while (t < duration_s) {
    Segment s;
    s.t0_s = t;
    SegmentKind k = drawKind(w, wsum, rng);
    bool was_forced = false;
    if (next_forced < forced.size()) {
      k = forced[next_forced++];
      was_forced = true;
    }
    drawSegment(c, k, was_forced, st, rng, &s);
    plan.segments.push_back(s);
    st = segmentEnd(v, s, st);
    t += s.duration_s;
  }
  return plan;
}

}  // namespace rb::truth
