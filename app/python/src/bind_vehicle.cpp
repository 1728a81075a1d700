// rotorbench.Vehicle: a vehicle preset loaded with overrides, fragments and effects.
#include <pybind11/stl.h>

#include "bindings.hpp"

#include <sstream>

#include "rotorbench/io/input_error.hpp"
#include "rotorbench/io/log_csv.hpp"
#include "rotorbench/io/vehicle_file.hpp"

namespace rbpy {

PyVehicle loadPyVehicle(const std::string& source, const std::vector<std::string>& sets,
                        const std::vector<std::pair<std::string, bool>>& effects,
                        const std::vector<std::string>& fragments) {
  PyVehicle p{rb::loadVehicle(source, sets, fragments), source, sets, effects, fragments};
  // The messages of `rotorbench run --effect NAME=on|off`, so that both front ends say the same.
  for (const auto& [name, on] : effects) {
    rb::Effect eff;
    if (!rb::effectFromString(name, &eff)) {
      std::string names;
      for (int i = 0; i < rb::kEffectCount; ++i)
        names += std::string(i ? ", " : "") + rb::toString(static_cast<rb::Effect>(i));
      throw rb::InputError("--effect", 0, name, "unknown effect (have: " + names + ")");
    }
    const std::string err = rb::setEffect(&p.v, eff, on);
    if (!err.empty()) throw rb::InputError("--effect", 0, name, err);
  }
  return p;
}

namespace {

py::dict effectsDict(const rb::Vehicle& v) {
  py::dict d;
  for (int i = 0; i < rb::kEffectCount; ++i) {
    const rb::Effect e = static_cast<rb::Effect>(i);
    d[rb::toString(e)] = v.effects.on(e);
  }
  return d;
}

std::string repr(const PyVehicle& p) {
  std::ostringstream os;
  os.precision(6);
  os << "Vehicle('" << p.v.name << "', mass_kg=" << p.v.mass_kg << ", n_rotors=" << p.v.n_rotors
     << ", motor=" << rb::toString(p.v.motor.model) << ", input=" << rb::toString(p.v.motor.input) << ", effects=[";
  bool first = true;
  for (int i = 0; i < rb::kEffectCount; ++i)
    if (p.v.effects.on(static_cast<rb::Effect>(i))) {
      os << (first ? "" : ", ") << rb::toString(static_cast<rb::Effect>(i));
      first = false;
    }
  os << "])";
  return os.str();
}

using State = py::tuple;

State getState(const PyVehicle& p) { return py::make_tuple(p.source, p.sets, p.effects, p.fragments); }

PyVehicle setState(const State& s) {
  if (s.size() != 4) throw std::runtime_error("Vehicle: bad pickled state");
  const auto source = s[0].cast<std::string>();
  const auto sets = s[1].cast<std::vector<std::string>>();
  const auto effects = s[2].cast<std::vector<std::pair<std::string, bool>>>();
  const auto fragments = s[3].cast<std::vector<std::string>>();
  py::gil_scoped_release nogil;
  return loadPyVehicle(source, sets, effects, fragments);
}

}  // namespace

void bindVehicle(py::module_& m) {
  py::class_<PyVehicle>(m, "Vehicle",
                        "A vehicle preset as loaded (rotorbench.load_vehicle). Pickles as what it was loaded "
                        "from (preset, set, effects, fragments) and is rebuilt on unpickling: a Dask worker "
                        "needs the same presets and fragment files.")
      .def_property_readonly("name", [](const PyVehicle& p) { return p.v.name; })
      .def_property_readonly("source", [](const PyVehicle& p) { return p.source; },
                             "preset name or file it was loaded from, as given")
      .def_property_readonly("source_file", [](const PyVehicle& p) { return p.v.source_file; })
      .def_property_readonly("sets", [](const PyVehicle& p) { return p.sets; }, "the \"key=value\" overrides")
      .def_property_readonly("effect_switches", [](const PyVehicle& p) { return p.effects; },
                             "the (effect, on) switches applied after loading")
      .def_property_readonly("fragments", [](const PyVehicle& p) { return p.fragments; })
      .def_property_readonly("mass_kg", [](const PyVehicle& p) { return p.v.mass_kg; })
      .def_property_readonly("n_rotors", [](const PyVehicle& p) { return p.v.n_rotors; })
      .def_property_readonly("inertia", [](const PyVehicle& p) { return matrix3ToArray(p.v.J_B_kg_m2); },
                             "J_B about the CoG, body FRD [kg m^2], 3x3")
      .def_property_readonly("kT", [](const PyVehicle& p) { return p.v.prop.kT_N_s2; }, "T = kT w^2 [N/(rad/s)^2]")
      .def_property_readonly("kQ", [](const PyVehicle& p) { return p.v.prop.kQ_N_m_s2; },
                             "Q = kQ w^2 [N m/(rad/s)^2]")
      .def_property_readonly("max_speed_rad_s", [](const PyVehicle& p) { return p.v.prop.max_speed_rad_s; })
      .def_property_readonly("motor_model", [](const PyVehicle& p) { return std::string(rb::toString(p.v.motor.model)); })
      .def_property_readonly("input_kind", [](const PyVehicle& p) { return std::string(rb::toString(p.v.motor.input)); })
      .def_property_readonly("input_prefix",
                             [](const PyVehicle& p) { return std::string(rb::inputColumnPrefix(p.v.motor.input)); },
                             "the log column family of the inputs: u, thr, duty, wcmd or T")
      .def_property_readonly("effects", [](const PyVehicle& p) { return effectsDict(p.v); },
                             "every effect of the engine: on or off")
      .def("__repr__", &repr)
      .def(py::pickle(&getState, &setState));

  m.def(
      "_load_vehicle",
      [](const std::string& source, const std::vector<std::string>& sets,
         const std::vector<std::pair<std::string, bool>>& effects, const std::vector<std::string>& fragments) {
        return loadPyVehicle(source, sets, effects, fragments);
      },
      py::arg("source"), py::arg("sets"), py::arg("effects"), py::arg("fragments"),
      py::call_guard<py::gil_scoped_release>());
  m.def("list_presets", &rb::listPresets, py::arg("kind"),
        "preset names of a kind: \"vehicles\" or \"maneuvers\"");
  m.def("presets_dir", &rb::presetsDir);
  m.def("effect_names", [] {
    std::vector<std::string> n;
    for (int i = 0; i < rb::kEffectCount; ++i) n.emplace_back(rb::toString(static_cast<rb::Effect>(i)));
    return n;
  });
}

}  // namespace rbpy
