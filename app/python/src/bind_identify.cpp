// The identification tools (core/identify): estimates with one-sigma uncertainties, notes and the
// preset fragment `rotorbench identify ... --out` would write.
#include <pybind11/stl.h>

#include "bindings.hpp"

#include "rotorbench/identify/inertia.hpp"
#include "rotorbench/identify/prop.hpp"
#include "rotorbench/identify/stand.hpp"
#include "rotorbench/identify/step.hpp"

namespace rbpy {

namespace {

py::object numbers(const std::vector<double>& x) {
  if (x.empty()) return py::none();
  if (x.size() == 1) return py::float_(x[0]);
  return py::cast(x);
}

py::dict resultDict(const rb::ident::Result& r) {
  py::list est;
  for (const rb::ident::Estimate& e : r.estimates) {
    py::dict d;
    d["key"] = e.key;
    d["label"] = e.label;
    d["value"] = numbers(e.value);
    d["sigma"] = numbers(e.sigma);
    d["unit"] = e.unit;
    d["method"] = e.method;
    est.append(d);
  }
  py::list plots;
  for (const rb::ident::Plot& p : r.plots) {
    py::list series;
    for (const rb::ident::Series& s : p.series) {
      py::dict d;
      d["name"] = s.name;
      d["x"] = toArray(s.x);
      d["y"] = toArray(s.y);
      d["points"] = s.points;
      series.append(d);
    }
    py::dict d;
    d["title"] = p.title;
    d["x_label"] = p.x_label;
    d["y_label"] = p.y_label;
    d["series"] = series;
    plots.append(d);
  }
  py::dict out;
  out["tool"] = r.tool;
  out["inputs"] = r.inputs;
  out["estimates"] = est;
  out["notes"] = r.notes;
  out["plots"] = plots;
  out["fragment"] = rb::ident::fragmentToml(r, rb::ident::todayIso());
  out["summary"] = rb::ident::summaryText(r);
  return out;
}

/// Runs a tool without the GIL and converts its result with it.
template <class F>
py::dict run(F&& tool) {
  rb::ident::Result r;
  {
    py::gil_scoped_release nogil;
    r = tool();
  }
  return resultDict(r);
}

rb::ident::StandOptions standOptions(const std::vector<std::string>& files, const py::dict& columns, double diameter_m,
                                     double rho, double min_speed_rad_s) {
  rb::ident::StandOptions o;
  o.files = files;
  o.diameter_m = diameter_m;
  o.air_density_kg_m3 = rho;
  o.min_speed_rad_s = min_speed_rad_s;
  rb::ident::StandColumns& c = o.columns;
  for (const auto& [k, v] : columns) {
    const std::string key = py::cast<std::string>(k);
    if (key == "speed") c.speed = py::cast<std::vector<std::string>>(v);
    else if (key == "reverse_thrust") c.reverse_thrust = py::cast<bool>(v);
    else if (key == "rotors") c.rotors_on_stand = py::cast<int>(v);
    else {
      std::string* fields[] = {&c.thrust, &c.thrust_unit, &c.speed_unit, &c.torque, &c.torque_unit, &c.command,
                               &c.command_unit, &c.voltage};
      const char* names[] = {"thrust", "thrust_unit", "speed_unit", "torque", "torque_unit", "command",
                             "command_unit", "voltage"};
      bool found = false;
      for (std::size_t i = 0; i < std::size(names); ++i)
        if (key == names[i]) {
          *fields[i] = py::cast<std::string>(v);
          found = true;
        }
      if (!found)
        throw std::invalid_argument("columns: unknown key \"" + key +
                                    "\" (have: thrust, thrust_unit, speed, speed_unit, torque, torque_unit, command, "
                                    "command_unit, voltage, rotors, reverse_thrust)");
    }
  }
  return o;
}

}  // namespace

void bindIdentify(py::module_& m) {
  const char* stand_doc =
      "files: stand CSVs; columns: dict overriding the detected columns (thrust, thrust_unit, speed [list], "
      "speed_unit, torque, torque_unit, command, command_unit, voltage, rotors, reverse_thrust), as the CLI's "
      "--thrust-col etc.; diameter_m for CT, CQ; rho [kg/m^3]; rows at or below min_speed_rad_s dropped.";
  m.def(
      "identify_thrust",
      [](const std::vector<std::string>& files, const py::dict& columns, double diameter_m, double rho, double min_speed) {
        const rb::ident::StandOptions o = standOptions(files, columns, diameter_m, rho, min_speed);
        return run([&] { return rb::ident::identifyThrust(o); });
      },
      py::arg("files"), py::arg("columns") = py::dict(), py::arg("diameter_m") = 0.0, py::arg("rho") = rb::kAirDensity_kg_m3,
      py::arg("min_speed_rad_s") = 0.0, (std::string("kT (and kQ, CT, CQ) from thrust-stand data. ") + stand_doc).c_str());
  m.def(
      "identify_throttle",
      [](const std::vector<std::string>& files, const py::dict& columns, double diameter_m, double rho, double min_speed) {
        const rb::ident::StandOptions o = standOptions(files, columns, diameter_m, rho, min_speed);
        return run([&] { return rb::ident::identifyThrottle(o); });
      },
      py::arg("files"), py::arg("columns") = py::dict(), py::arg("diameter_m") = 0.0, py::arg("rho") = rb::kAirDensity_kg_m3,
      py::arg("min_speed_rad_s") = 0.0,
      (std::string("Throttle-to-speed map and thrust against command (and voltage). ") + stand_doc).c_str());
  m.def(
      "identify_step",
      [](const std::string& file, const std::string& time_col, const std::string& speed_col, const std::string& command_col,
         const std::string& speed_unit, double step_time_s, bool fit_dead_time) {
        rb::ident::StepOptions o;
        o.file = file;
        o.time_col = time_col;
        o.speed_col = speed_col;
        o.command_col = command_col;
        o.speed_unit = speed_unit;
        o.step_time_s = step_time_s;
        o.fit_dead_time = fit_dead_time;
        return run([&] { return rb::ident::identifyStep(o); });
      },
      py::arg("file"), py::arg("time_col") = "", py::arg("speed_col") = "", py::arg("command_col") = "",
      py::arg("speed_unit") = "", py::arg("step_time_s") = -1.0, py::arg("fit_dead_time") = true,
      "Motor time constant from a step-response CSV (63 % point and a least-squares fit).");
  m.def(
      "identify_step_from_times",
      [](double t0_s, double t63_s) { return run([&] { return rb::ident::identifyStepFromTimes(t0_s, t63_s); }); },
      py::arg("t0_s"), py::arg("t63_s"), "tau = t63 - t0 from two read-off times (no sigma).");
  m.def(
      "identify_bifilar",
      [](const std::string& rig, const std::string& base) {
        return run([&] { return rb::ident::identifyBifilar(rig, base); });
      },
      py::arg("rig_file"), py::arg("base_vehicle") = "",
      "Inertia from a bifilar-pendulum rig file; axes not measured kept from base_vehicle.");
  m.def(
      "identify_component_inertia",
      [](const std::string& file) { return run([&] { return rb::ident::identifyComponentInertia(file); }); },
      py::arg("components_file"), "Inertia tensor about the CoG from a component list.");
  m.def(
      "identify_prop",
      [](const std::string& db, const std::string& name, double diameter_in, double pitch_in, double rpm, double rho) {
        rb::ident::PropOptions o;
        o.db_dir = db;
        o.prop_name = name;
        o.diameter_in = diameter_in;
        o.pitch_in = pitch_in;
        o.rpm = rpm;
        o.air_density_kg_m3 = rho;
        return run([&] { return rb::ident::identifyProp(o); });
      },
      py::arg("db"), py::arg("name") = "", py::arg("diameter_in") = 0.0, py::arg("pitch_in") = 0.0, py::arg("rpm") = 0.0,
      py::arg("rho") = rb::kAirDensity_kg_m3, "Static kT, kQ and CT(J) of a UIUC-database propeller against the climb-inflow effect.");
}

}  // namespace rbpy
