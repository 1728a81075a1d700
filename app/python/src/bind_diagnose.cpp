// diagnose: the sim-to-real gap diagnosis, returned as its JSON report (schema
// "rotorbench-diagnosis/1", diagnose/report.hpp) for the Python side to json.loads.
#include <pybind11/stl.h>

#include "bindings.hpp"

#include "rotorbench/diagnose/diagnose.hpp"
#include "rotorbench/diagnose/report.hpp"

namespace rbpy {

namespace {

std::string diagnoseJson(const PyVehicle& pv, const std::vector<std::string>& logs, const std::vector<std::string>& holdout,
                         const std::string& mapping, double split, double smoothing_s, double window_s) {
  py::gil_scoped_release nogil;
  rb::diag::DiagnoseOptions o;
  o.vehicle = pv.source;  // numbers the logs' rotors as this preset
  o.fragments = pv.fragments;
  o.logs = logs;
  o.holdout = holdout;
  o.mapping = mapping;
  o.split = split;
  o.smoothing_s = smoothing_s;
  o.window_s = window_s;
  // The vehicle as loaded (with its overrides and effects), the logs as `rotorbench diagnose`
  // loads and splits them.
  const rb::diag::DiagnosisResult r = rb::diag::diagnoseData(pv.v, rb::diag::loadLogSet(o), o);
  return rb::diag::diagnosisJson(r);
}

}  // namespace

void bindDiagnose(py::module_& m) {
  m.def("_diagnose_json", &diagnoseJson, py::arg("vehicle"), py::arg("logs"), py::arg("holdout"), py::arg("mapping"),
        py::arg("split"), py::arg("smoothing_s"), py::arg("window_s"));
}

}  // namespace rbpy
