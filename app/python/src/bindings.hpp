#pragma once
// The pybind11 extension `_rotorbench`: one bind function per part of the engine, called from
// module.cpp, and the helpers they share. The Python package (rotorbench/__init__.py) wraps
// these in the documented API; names starting with "_" here are its building blocks.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <string>
#include <utility>
#include <vector>

#include "rotorbench/physics/vehicle.hpp"

namespace rbpy {

namespace py = pybind11;

/// A loaded vehicle together with what it was loaded from, so that it can be rebuilt (pickled to
/// a Dask worker, reloaded with more fragments) rather than copied field by field.
struct PyVehicle {
  rb::Vehicle v;
  std::string source;                               ///< preset name or file, as given
  std::vector<std::string> sets;                    ///< "dotted.key=value" overrides
  std::vector<std::pair<std::string, bool>> effects;  ///< switched after loading, in order
  std::vector<std::string> fragments;               ///< merged over the preset, in order
};

/// Load a vehicle as `rotorbench run --vehicle S --set ... --fragment ... --effect ...` does,
/// with the same errors. Holds no Python object: callable without the GIL.
PyVehicle loadPyVehicle(const std::string& source, const std::vector<std::string>& sets,
                        const std::vector<std::pair<std::string, bool>>& effects,
                        const std::vector<std::string>& fragments);

/// Exceptions: rb::InputError -> rotorbench.InputError (a ValueError with file, line, key).
void registerErrors(py::module_& m);

/// A copy of a std::vector<double> as a 1-D float64 array.
py::array_t<double> toArray(const std::vector<double>& x);
/// A 3x3 float64 array (row-major in Python) of a matrix.
py::array_t<double> matrix3ToArray(const Eigen::Matrix3d& M);
/// A small Eigen vector as a 1-D float64 array.
py::array_t<double> vector3ToArray(const Eigen::Vector3d& x);

void bindVehicle(py::module_& m);
void bindSim(py::module_& m);
void bindLogs(py::module_& m);
void bindDiagnose(py::module_& m);
void bindIdentify(py::module_& m);
void bindBatch(py::module_& m);  ///< batched stepping (core/batch)

}  // namespace rbpy
