// Python exceptions for the engine's errors, with the text the CLI prints after "error: ".
#include "bindings.hpp"

#include <stdexcept>

#include "rotorbench/io/input_error.hpp"

namespace rbpy {

namespace {
// The exception class outlives every module state (Python may raise it until shutdown), so it is
// kept as a new reference that is never released.
PyObject* g_input_error = nullptr;
}  // namespace

void registerErrors(py::module_& m) {
  g_input_error = PyErr_NewExceptionWithDoc(
      "rotorbench.InputError",
      "Bad input: one line 'FILE:LINE: KEY: reason', as the CLI prints it. Attributes: file, line "
      "(0 when the error has no line), key.",
      PyExc_ValueError, nullptr);
  if (!g_input_error) throw py::error_already_set();
  m.add_object("InputError", py::handle(g_input_error).inc_ref());
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const rb::InputError& e) {
      py::object exc = py::reinterpret_borrow<py::object>(g_input_error)(e.what());
      exc.attr("file") = e.file();
      exc.attr("line") = e.line();
      exc.attr("key") = e.key();
      PyErr_SetObject(g_input_error, exc.ptr());
    }
    // std::invalid_argument -> ValueError and std::runtime_error -> RuntimeError are pybind11's
    // own translations, which run after this one.
  });
}

py::array_t<double> toArray(const std::vector<double>& x) {
  py::array_t<double> a(static_cast<py::ssize_t>(x.size()));
  std::copy(x.begin(), x.end(), a.mutable_data());
  return a;
}

py::array_t<double> matrix3ToArray(const Eigen::Matrix3d& M) {
  py::array_t<double> a({3, 3});
  auto r = a.mutable_unchecked<2>();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r(i, j) = M(i, j);
  return a;
}

py::array_t<double> vector3ToArray(const Eigen::Vector3d& x) {
  py::array_t<double> a(3);
  for (int i = 0; i < 3; ++i) a.mutable_data()[i] = x[i];
  return a;
}

}  // namespace rbpy
