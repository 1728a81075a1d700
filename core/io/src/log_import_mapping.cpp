// The mapping file of the CSV import (presets/logs/README.md): the channel catalogue, the units
// each channel kind accepts, and the strict reader of [log], [channels] and [join].
#include <algorithm>
#include <cmath>
#include <set>

#include "log_import_internal.hpp"
#include "rotorbench/io/input_error.hpp"
#include "rotorbench/io/toml_reader.hpp"
#include "rotorbench/physics/units.hpp"

namespace rb::detail {
namespace {

// ---------------------------------------------------------------- channel catalogue

// Canonical column order (Log CSV v1 order, io/log_csv.hpp).
const std::vector<std::pair<std::string, Kind>>& bases() {
  static const std::vector<std::pair<std::string, Kind>> b = {
      {"t", Kind::Time},      {"u", Kind::Voltage},   {"thr", Kind::Throttle}, {"duty", Kind::Throttle},
      {"wcmd", Kind::Rate},   {"w", Kind::Rate},      {"T", Kind::Force},      {"qw", Kind::QuatComp},
      {"qx", Kind::QuatComp}, {"qy", Kind::QuatComp}, {"qz", Kind::QuatComp},  {"phi", Kind::Angle},
      {"theta", Kind::Angle}, {"psi", Kind::Angle},   {"p", Kind::Rate},       {"q", Kind::Rate},
      {"r", Kind::Rate},      {"x", Kind::Length},    {"y", Kind::Length},     {"z", Kind::Length},
      {"vx", Kind::Speed},    {"vy", Kind::Speed},    {"vz", Kind::Speed},     {"ax", Kind::Accel},
      {"ay", Kind::Accel},    {"az", Kind::Accel},    {"vbat", Kind::Voltage}};
  return b;
}
bool isMotorBase(const std::string& b) {
  return b == "u" || b == "thr" || b == "duty" || b == "wcmd" || b == "w" || b == "T";
}

}  // namespace

int baseRank(const std::string& b) {
  for (std::size_t i = 0; i < bases().size(); ++i)
    if (bases()[i].first == b) return static_cast<int>(i);
  return 1000;
}

namespace {

const char* kChannelHelp =
    "t, u1..u8, thr1..8, duty1..8, wcmd1..8, w1..8, T1..8, quat (columns = [4 columns]), qw, qx, qy, qz, "
    "phi, theta, psi, p, q, r, x, y, z, vx, vy, vz, ax, ay, az, vbat; any but t may carry a "
    "reference tag, e.g. x_mocap";

}  // namespace

bool parseChannel(const std::string& name, ChannelName* out) {
  ChannelName c;
  std::string head = name;
  const std::size_t us = name.find('_');
  if (us != std::string::npos) {
    head = name.substr(0, us);
    c.tag = name.substr(us + 1);
    if (c.tag.empty() || head == "t") return false;
    for (const char ch : c.tag)
      if (!((ch >= 'a' && ch <= 'z') || (ch >= '0' && ch <= '9'))) return false;
  }
  for (const auto& [b, k] : bases()) {
    if (head == b && !isMotorBase(b)) {
      c.base = b;
      c.kind = k;
      *out = c;
      return true;
    }
    if (isMotorBase(b) && head.size() == b.size() + 1 && head.compare(0, b.size(), b) == 0 && head.back() >= '1' &&
        head.back() <= '8') {
      c.base = b;
      c.motor = head.back() - '0';
      c.kind = k;
      *out = c;
      return true;
    }
  }
  return false;
}

namespace {

// ---------------------------------------------------------------- units

Dim dimOf(Kind k) {
  switch (k) {
    case Kind::Voltage: return Dim::Voltage;
    case Kind::Rate: return Dim::AngularRate;
    case Kind::Force: return Dim::Force;
    case Kind::Angle: return Dim::Angle;
    case Kind::Length: return Dim::Length;
    case Kind::Speed: return Dim::Speed;
    case Kind::Accel: return Dim::Acceleration;
    default: return Dim::Dimensionless;
  }
}

const char* kindName(Kind k) {
  switch (k) {
    case Kind::Time: return "a time";
    case Kind::Voltage: return "a voltage";
    case Kind::Throttle: return "a throttle (0..1)";
    case Kind::Rate: return "an angular rate";
    case Kind::Force: return "a force";
    case Kind::QuatComp: return "a quaternion component";
    case Kind::Angle: return "an angle";
    case Kind::Length: return "a position";
    case Kind::Speed: return "a velocity";
    case Kind::Accel: return "an acceleration";
  }
  return "?";
}

// Units the per-dimension table (physics/units.hpp) lacks: time in us, throttle spellings.
bool unitAffine(Kind k, const std::string& u, Affine* out, std::string* accepted) {
  if (k == Kind::Time) {
    *accepted = "\"s\", \"ms\", \"us\"";
    if (u == "s")
      *out = {1.0, 0.0};
    else if (u == "ms")
      *out = {1e-3, 0.0};
    else if (u == "us")
      *out = {1e-6, 0.0};
    else
      return false;
    return true;
  }
  if (k == Kind::Throttle) {
    // pwm16: 0..65535 (Crazyflie motor PWM); us: RC pulse 1000..2000 us.
    *accepted = "\"1\" (0..1), \"%\", \"pwm16\" (0..65535), \"us\" (1000..2000 us pulse)";
    if (u == "1")
      *out = {1.0, 0.0};
    else if (u == "%")
      *out = {0.01, 0.0};
    else if (u == "pwm16")
      *out = {1.0 / 65535.0, 0.0};
    else if (u == "us")
      *out = {1e-3, -1.0};
    else
      return false;
    return true;
  }
  if (k == Kind::QuatComp) {
    *accepted = "\"1\"";
    if (u != "1") return false;
    *out = {1.0, 0.0};
    return true;
  }
  *accepted = acceptedUnits(dimOf(k));
  double f = 1.0;
  if (!unitFactor(dimOf(k), u, &f)) return false;
  *out = {f, 0.0};
  return true;
}

// ---------------------------------------------------------------- strict mapping reader

// Every key read is recorded; finish() rejects the rest (a typo must not fall back silently).
class Keys {
 public:
  Keys(const toml::table& t, std::string prefix, std::string file)
      : t_(t), prefix_(std::move(prefix)), file_(std::move(file)) {}
  std::string path(const std::string& k) const { return prefix_.empty() ? k : prefix_ + "." + k; }
  [[noreturn]] void fail(const toml::node& n, const std::string& k, const std::string& what) const {
    throw InputError(file_, detail::lineOf(n), path(k), what);
  }
  [[noreturn]] void failHere(const std::string& k, const std::string& what) const {
    const toml::node* n = t_.get(k);
    fail(n ? *n : static_cast<const toml::node&>(t_), k, what);
  }
  const toml::node* get(const std::string& k, bool required = false) {
    used_.insert(k);
    const toml::node* n = t_.get(k);
    if (!n && required) fail(t_, k, "missing (required)");
    return n;
  }
  std::string str(const std::string& k, bool required, const std::string& def = "") {
    const toml::node* n = get(k, required);
    if (!n) return def;
    if (!n->is_string()) fail(*n, k, "expected a string");
    return n->as_string()->get();
  }
  std::string choice(const std::string& k, const std::vector<std::string>& allowed, const std::string& def) {
    const std::string s = str(k, false, def);
    std::string list;
    for (const std::string& a : allowed) {
      if (s == a) return s;
      list += (list.empty() ? "\"" : ", \"") + a + "\"";
    }
    failHere(k, "\"" + s + "\" is not one of " + list);
  }
  bool boolean(const std::string& k, bool def) {
    const toml::node* n = get(k);
    if (!n) return def;
    if (!n->is_boolean()) fail(*n, k, "expected true or false");
    return n->as_boolean()->get();
  }
  double number(const std::string& k, double def) {
    const toml::node* n = get(k);
    if (!n) return def;
    double v = 0.0;
    if (const auto* f = n->as_floating_point())
      v = f->get();
    else if (const auto* i = n->as_integer())
      v = static_cast<double>(i->get());
    else
      fail(*n, k, "expected a number");
    if (!std::isfinite(v)) fail(*n, k, "not finite");
    return v;
  }
  long integer(const toml::node& n, const std::string& k, long lo, long hi) const {
    const auto* i = n.as_integer();
    if (!i) fail(n, k, "expected a whole number");
    if (i->get() < lo || i->get() > hi)
      fail(n, k, std::to_string(i->get()) + " is out of range " + std::to_string(lo) + ".." + std::to_string(hi));
    return static_cast<long>(i->get());
  }
  const toml::table* table(const std::string& k, bool required = false) {
    const toml::node* n = get(k, required);
    if (n && !n->is_table()) fail(*n, k, "expected a table");
    return n ? n->as_table() : nullptr;
  }
  const toml::array* array(const std::string& k) {
    const toml::node* n = get(k);
    if (n && !n->is_array()) fail(*n, k, "expected an array");
    return n ? n->as_array() : nullptr;
  }
  void finish() const {
    for (const auto& [k, v] : t_)
      if (!used_.count(std::string(k.str()))) fail(v, std::string(k.str()), "unknown key");
  }
  const std::string& file() const { return file_; }

 private:
  const toml::table& t_;
  std::string prefix_;
  std::string file_;
  std::set<std::string> used_;
};

// ---------------------------------------------------------------- the mapping

WorldFrame worldFrom(const std::string& s) {
  return s == "ENU" ? WorldFrame::ENU : s == "NWU" ? WorldFrame::NWU : WorldFrame::NED;
}

void readFrames(Keys* k, SourceSpec* s, const SourceSpec* defaults) {
  const SourceSpec d = defaults ? *defaults : SourceSpec{};
  s->header = k->boolean("header", d.header);
  const char* wn[] = {"NED", "ENU", "NWU"};
  s->world = worldFrom(k->choice("world_frame", {"NED", "ENU", "NWU"}, wn[static_cast<int>(d.world)]));
  s->body = k->choice("body_frame", {"FRD", "FLU"}, d.body == BodyFrame::FRD ? "FRD" : "FLU") == "FLU" ? BodyFrame::FLU
                                                                                                       : BodyFrame::FRD;
  s->quaternion_order = k->choice("quaternion_order", {"wxyz", "xyzw"}, d.quaternion_order);
}

// One source column reference: a name (string) or a 1-based index (integer).
void readColumnRef(const Keys& k, const toml::node& n, const std::string& key, bool header, ChannelSpec* c) {
  if (n.is_string()) {
    if (!header) k.fail(n, key, "this file has no header: give the column by 1-based index (column = 3)");
    c->column = n.as_string()->get();
    if (c->column.empty()) k.fail(n, key, "empty column name");
  } else {
    c->index = static_cast<int>(k.integer(n, key, 1, 100000));
  }
}

void readChannels(const toml::table& tbl, const std::string& file, const std::vector<int>& motor_map, SourceSpec* s) {
  Keys keys(tbl, s->section, file);
  std::set<std::string> targets;
  std::vector<ChannelSpec> out;
  for (const auto& [kk, node] : tbl) {
    const std::string key(kk.str());
    ChannelName name;
    // "quat" (or "quat_TAG") maps all four components at once, in quaternion_order.
    const bool whole_q = key == "quat" || key.rfind("quat_", 0) == 0;
    if (whole_q) {
      name.base = "quat";
      name.kind = Kind::QuatComp;
      if (key.size() > 5) name.tag = key.substr(5);
    } else if (!parseChannel(key, &name)) {
      keys.fail(node, key, std::string("unknown channel (accepted: ") + kChannelHelp + ")");
    }
    if (whole_q && !name.tag.empty()) {
      ChannelName probe;
      if (!parseChannel("qw_" + name.tag, &probe))
        keys.fail(node, key, "bad reference tag (lower-case letters and digits)");
    }
    if (name.motor) {
      if (!motor_map.empty() && name.motor > static_cast<int>(motor_map.size()))
        keys.fail(node, key,
                  "motor " + std::to_string(name.motor) + " is not in log.motor_map (" +
                      std::to_string(motor_map.size()) + " motors)");
      if (!motor_map.empty()) name.motor = motor_map[static_cast<std::size_t>(name.motor - 1)];
    }
    if (!node.is_table()) keys.fail(node, key, "expected { column = ..., unit = \"...\" }");
    Keys ck(*node.as_table(), keys.path(key), file);
    ChannelSpec c;
    c.key = key;
    c.name = name;
    c.line = detail::lineOf(node);
    const std::string u = ck.str("unit", true);
    std::string accepted;
    if (!unitAffine(name.kind, u, &c.unit, &accepted))
      ck.failHere("unit", "\"" + u + "\" is not a unit of " + kindName(name.kind) + " (expected " + accepted + ")");
    c.scale = ck.number("scale", 1.0);
    c.offset = ck.number("offset", 0.0);
    if (c.scale == 0.0) ck.failHere("scale", "must not be 0");
    if (whole_q) {
      const toml::array* cols = ck.array("columns");
      if (!cols) ck.fail(node, "columns", "missing (required): the 4 quaternion columns in quaternion_order");
      if (cols->size() != 4) ck.fail(*cols, "columns", "expected 4 columns (" + s->quaternion_order + ")");
      const std::string ord = s->quaternion_order;
      for (std::size_t i = 0; i < 4; ++i) {
        ChannelSpec comp = c;
        readColumnRef(ck, *cols->get(i), "columns", s->header, &comp);
        comp.name.base = std::string("q") + ord[i];
        if (!targets.insert(comp.name.str()).second) ck.fail(node, key, comp.name.str() + " is mapped twice");
        out.push_back(comp);
      }
    } else {
      const toml::node* col = ck.get("column", true);
      readColumnRef(ck, *col, "column", s->header, &c);
      if (!targets.insert(name.str()).second) keys.fail(node, key, name.str() + " is mapped twice");
      out.push_back(c);
    }
    ck.finish();
  }
  const auto t = std::find_if(out.begin(), out.end(), [](const ChannelSpec& c) { return c.name.base == "t"; });
  if (t == out.end())
    throw InputError(file, detail::lineOf(tbl), s->section + ".t", "missing (required): the time column");
  std::rotate(out.begin(), t, t + 1);
  s->channels = std::move(out);
}

}  // namespace

Mapping readMapping(const std::string& path) {
  Mapping m;
  m.file = path;
  const toml::table root = detail::parseTomlFile(path);
  Keys top(root, "", path);
  Keys log(*top.table("log", true), "log", path);
  log.str("description", false);
  m.vehicle = log.str("vehicle", false);
  readFrames(&log, &m.main, nullptr);
  m.main.section = "channels";
  m.origin_first = log.choice("time_origin", {"keep", "first"}, "keep") == "first";
  if (const toml::node* n = log.get("skip_rows"))
    m.skip_rows = static_cast<std::size_t>(log.integer(*n, "skip_rows", 0, 1L << 30));
  std::vector<int> motor_map;
  if (const toml::array* mm = log.array("motor_map")) {
    if (mm->empty() || mm->size() > static_cast<std::size_t>(kMaxRotors))
      log.fail(*mm, "motor_map", "expected 1.." + std::to_string(kMaxRotors) + " rotor indices");
    std::set<long> seen;
    for (const toml::node& n : *mm) {
      const long r = log.integer(n, "motor_map", 1, static_cast<long>(mm->size()));
      if (!seen.insert(r).second) log.fail(n, "motor_map", "rotor " + std::to_string(r) + " appears twice");
      motor_map.push_back(static_cast<int>(r));
    }
  }
  if (const toml::table* d = log.table("drop_leading")) {
    Keys dk(*d, "log.drop_leading", path);
    const toml::array* ch = dk.array("channels");
    if (!ch || ch->empty())
      dk.fail(ch ? static_cast<const toml::node&>(*ch) : *d, "channels", "expected channel names");
    const toml::table* chans = root["channels"].as_table();
    for (const toml::node& n : *ch) {
      if (!n.is_string()) dk.fail(n, "channels", "expected channel names (as keys of [channels])");
      m.drop_keys.push_back(n.as_string()->get());
      if (!chans || !chans->get(m.drop_keys.back()))
        dk.fail(n, "channels", "\"" + m.drop_keys.back() + "\" is not a key of [channels]");
    }
    m.drop_all = dk.choice("when", {"any_zero", "all_zero"}, "any_zero") == "all_zero";
    dk.finish();
  }
  log.finish();
  readChannels(*top.table("channels", true), path, motor_map, &m.main);
  if (const toml::table* j = top.table("join")) {
    Keys jk(*j, "join", path);
    m.has_join = true;
    m.join_pattern = jk.str("file", true);
    m.join_line = detail::lineOf(*jk.get("file"));
    m.join_max_gap_s = jk.number("max_gap_s", m.join_max_gap_s);
    if (!(m.join_max_gap_s > 0.0)) jk.failHere("max_gap_s", "must be > 0 s");
    readFrames(&jk, &m.join, &m.main);
    m.join.section = "join.channels";
    readChannels(*jk.table("channels", true), path, motor_map, &m.join);
    jk.finish();
    for (const ChannelSpec& c : m.join.channels)
      for (const ChannelSpec& d : m.main.channels)
        if (c.name.base != "t" && c.name.str() == d.name.str())
          throw InputError(path, c.line, "join.channels." + c.key,
                           c.name.str() + " is already mapped from the main file (give it a tag: " + c.name.base +
                               (c.name.motor ? std::to_string(c.name.motor) : "") + "_mocap)");
  }
  top.finish();
  return m;
}

}  // namespace rb::detail
