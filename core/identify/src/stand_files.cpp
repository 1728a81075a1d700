// Thrust-stand files (identify/stand.hpp lists the columns): the speed, thrust, torque,
// command and voltage columns found by name or as given, their units from the header's
// brackets or as given, converted to SI; and the check of the fit options.
#include <cctype>
#include <cmath>
#include <filesystem>

#include "rotorbench/io/input_error.hpp"
#include "rotorbench/io/text_file.hpp"
#include "rotorbench/io/table_csv.hpp"
#include "stand_internal.hpp"

namespace rb::ident::detail {

std::string baseName(const std::string& path) { return std::filesystem::path(path).filename().string(); }

namespace {

// A unit compared without case, spaces, '*', '.' or the middle dot: "N·m" == "N m" == "Nm".
std::string unitKey(const std::string& u) {
  std::string k;
  for (std::size_t i = 0; i < u.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(u[i]);
    if (c == 0xC2 && i + 1 < u.size() && static_cast<unsigned char>(u[i + 1]) == 0xB7) {
      ++i;
      continue;
    }
    if (std::isspace(c) || c == '*' || c == '.') continue;
    k.push_back(static_cast<char>(std::tolower(c)));
  }
  return k;
}

// The unit in a header's last bracket: "Thrust (gf)" -> "gf", "weight[g]" -> "g", else "".
std::string headerUnit(const std::string& name) {
  const std::size_t close = name.find_last_of(")]");
  if (close == std::string::npos) return "";
  const std::size_t open = name.rfind(name[close] == ')' ? '(' : '[', close);
  return open == std::string::npos ? "" : trimmed(name.substr(open + 1, close - open - 1));
}

struct UnitRow {
  const char* unit;
  double zero;    // the reading that means 0 (only commands have one: 1000 us)
  double factor;  // SI per unit; for commands: throttle = (u - zero) * factor
};
const std::vector<UnitRow> kForceUnits = {{"N", 0, 1.0},       {"gf", 0, kNPerGf},
                                          {"g", 0, kNPerGf},   {"kgf", 0, kGravity_m_s2},
                                          {"kg", 0, kGravity_m_s2}, {"lbf", 0, 4.4482216152605}};
const std::vector<UnitRow> kSpeedUnits = {
    {"rad/s", 0, 1.0}, {"rpm", 0, kRadPerRpm}, {"rev/s", 0, 2.0 * kPi}, {"rps", 0, 2.0 * kPi}};
const std::vector<UnitRow> kTorqueUnits = {
    {"N m", 0, 1.0}, {"N mm", 0, 1e-3}, {"kgf cm", 0, kGravity_m_s2 * 1e-2}};
const std::vector<UnitRow> kVoltageUnits = {{"V", 0, 1.0}, {"mV", 0, 1e-3}};
// Throttle fractions: RC pulse 1000-2000 us, 16-bit Crazyflie PWM, percent, fraction.
const std::vector<UnitRow> kCommandUnits = {{"us", 1000, 1e-3},          {"\xC2\xB5s", 1000, 1e-3},
                                            {"\xCE\xBCs", 1000, 1e-3},   {"pwm16", 0, 1.0 / 65535.0},
                                            {"%", 0, 1e-2},              {"1", 0, 1.0}};

std::string accepted(const std::vector<UnitRow>& units) {
  std::string s;
  for (const UnitRow& u : units) s += (s.empty() ? "" : ", ") + std::string(u.unit);
  return s;
}

// The row of `units` for a column: the given unit, else the header's bracket, else `fallback`.
const UnitRow& columnUnit(const NumericTable& t, int col, const std::string& given, const std::string& fallback,
                          const std::vector<UnitRow>& units, const std::string& what) {
  const std::string& name = t.columns[static_cast<std::size_t>(col)].name;
  std::string unit = given.empty() ? headerUnit(name) : given;
  if (unit.empty()) unit = fallback;
  if (unit.empty())
    throw InputError(t.file, t.header_line, name, what + " unit unknown: the header has none, give it (" +
                                                      accepted(units) + ")");
  for (const UnitRow& u : units)
    if (unitKey(u.unit) == unitKey(unit)) return u;
  throw InputError(t.file, t.header_line, name,
                   what + " unit '" + unit + "' unknown (accepted: " + accepted(units) + ")");
}

std::vector<double> scaled(const std::vector<double>& v, double factor) {
  std::vector<double> out(v.size());
  for (std::size_t k = 0; k < v.size(); ++k) out[k] = v[k] * factor;
  return out;
}

std::string canonicalName(const std::string& header) {
  std::string s;
  for (const char c : header.substr(0, header.find_first_of("[(")))
    if (!std::isspace(static_cast<unsigned char>(c)))
      s.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
  return s;
}

// Speed columns: given, else rpm1..rpmN (Crazyflie), else RCbenchmark optical speed when it
// was measured and electrical speed when not, else a single rpm / speed / omega column.
std::vector<int> speedColumns(const NumericTable& t, const StandColumns& c, Findings& notes) {
  std::vector<int> cols;
  for (const std::string& n : c.speed) cols.push_back(t.select(n, {}, true, "speed"));
  if (!cols.empty()) return cols;
  for (int k = 1; t.find("rpm" + std::to_string(k)) >= 0; ++k) cols.push_back(t.find("rpm" + std::to_string(k)));
  if (!cols.empty()) return cols;
  const int optical = t.find("Motor Optical Speed");
  const int electrical = t.find("Motor Electrical Speed");
  if (optical >= 0) {
    const std::vector<double>& v = t.requireIndex(optical);
    if (electrical < 0 || std::any_of(v.begin(), v.end(), [](double x) { return x != 0.0; })) return {optical};
    notes.add("Motor Optical Speed is 0 in every row (no optical probe fitted): Motor Electrical Speed used",
              baseName(t.file));
    return {electrical};
  }
  return {t.select("", {"rpm", "speed", "omega", "Motor Electrical Speed"}, true, "rotor speed")};
}

}  // namespace

StandFile loadStandFile(const std::string& path, const StandColumns& c, bool need_thrust, bool need_command,
                        Findings& notes) {
  const NumericTable t = readNumericCsv(path);
  StandFile f;
  f.path = path;
  f.header_line = t.header_line;
  f.lines = t.lines;

  bool any_speed = false;
  for (const int col : speedColumns(t, c, notes)) {
    const std::string& name = t.columns[static_cast<std::size_t>(col)].name;
    const std::string fallback = canonicalName(name).rfind("rpm", 0) == 0 ? "rpm" : "";
    const UnitRow& u = columnUnit(t, col, c.speed_unit, fallback, kSpeedUnits, "speed");
    f.speed_names.push_back(name);
    f.speed_rad_s.push_back(scaled(t.requireIndex(col), u.factor));
    for (const double w : f.speed_rad_s.back()) any_speed = any_speed || w != 0.0;
  }
  if (!any_speed)
    throw InputError(path, t.header_line, f.speed_names.front(), "every rotor speed is 0: no speed was measured");
  f.rotors = c.rotors_on_stand > 0 ? c.rotors_on_stand : static_cast<double>(f.speed_names.size());

  const int thrust = t.select(c.thrust, {"thrust", "weight", "force"}, need_thrust, "thrust");
  if (thrust >= 0) {
    f.thrust_name = t.columns[static_cast<std::size_t>(thrust)].name;
    // The Crazyflie stands' bare " weight" column is a scale reading in grams.
    const bool bare_weight = c.thrust_unit.empty() && headerUnit(f.thrust_name).empty() &&
                             canonicalName(f.thrust_name) == "weight";
    if (bare_weight) notes.add("column 'weight' has no unit: grams assumed (Crazyflie stand files)", baseName(path));
    const UnitRow& u = columnUnit(t, thrust, c.thrust_unit, bare_weight ? "g" : "", kForceUnits, "thrust");
    f.thrust_N = scaled(t.requireIndex(thrust), c.reverse_thrust ? -u.factor : u.factor);
  }
  const int torque = t.select(c.torque, {"torque"}, false, "torque");
  if (torque >= 0) {
    f.torque_name = t.columns[static_cast<std::size_t>(torque)].name;
    const UnitRow& u = columnUnit(t, torque, c.torque_unit, "", kTorqueUnits, "torque");
    f.torque_N_m = scaled(t.requireIndex(torque), u.factor);
  }
  const int command = t.select(c.command, {"ESC signal", "pwm", "throttle", "command"}, need_command, "command");
  if (command >= 0) {
    f.command_name = t.columns[static_cast<std::size_t>(command)].name;
    const std::string fallback = canonicalName(f.command_name) == "pwm" ? "pwm16" : "";
    const UnitRow& u = columnUnit(t, command, c.command_unit, fallback, kCommandUnits, "command");
    const std::vector<double>& v = t.requireIndex(command);
    for (std::size_t k = 0; k < v.size(); ++k) {
      const double th = (v[k] - u.zero) * u.factor;
      // A quarter beyond either end means the unit is wrong (PWM counts read as microseconds).
      if (th < -0.25 || th > 1.25)
        throw InputError(path, t.lines[k], f.command_name,
                         formatNumber(v[k], 6) + " is throttle " + formatNumber(th) + " in unit '" + u.unit +
                             "', far outside 0..1: wrong command unit? (accepted: " + accepted(kCommandUnits) + ")");
      f.throttle.push_back(th);
    }
  }
  const int voltage = t.select(c.voltage, {"vbat", "voltage"}, false, "voltage");
  if (voltage >= 0) {
    const UnitRow& u = columnUnit(t, voltage, "", "V", kVoltageUnits, "voltage");
    f.voltage_V = scaled(t.requireIndex(voltage), u.factor);
  }
  return f;
}

// Every file of the pool as one name for errors that concern the pooled fit.
std::string poolName(const std::vector<std::string>& files) {
  if (files.size() == 1) return files.front();
  std::string s;
  for (const std::string& p : files) s += (s.empty() ? "" : ", ") + baseName(p);
  return s;
}

void checkOptions(const StandOptions& o) {
  if (o.files.empty()) throw InputError("command line", 0, "files", "no stand file given");
  if (!(o.diameter_m >= 0.0) || !std::isfinite(o.diameter_m))
    throw InputError("command line", 0, "diameter",
                     "must be positive (0: CT and CQ not computed), got " + formatNumber(o.diameter_m));
  if (!(o.air_density_kg_m3 > 0.0) || !std::isfinite(o.air_density_kg_m3))
    throw InputError("command line", 0, "air_density", "must be positive, got " + formatNumber(o.air_density_kg_m3));
  if (!(o.min_speed_rad_s >= 0.0) || !std::isfinite(o.min_speed_rad_s))
    throw InputError("command line", 0, "min_speed", "must be >= 0, got " + formatNumber(o.min_speed_rad_s));
  if (o.columns.rotors_on_stand < 0)
    throw InputError("command line", 0, "rotors_on_stand",
                     "must be >= 0, got " + std::to_string(o.columns.rotors_on_stand));
}

}  // namespace rb::ident::detail
