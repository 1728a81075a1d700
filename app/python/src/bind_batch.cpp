// rotorbench.BatchSim: core/batch's BatchSim with its state as a numpy view of the C++ storage
// (no copy: element j of vehicle i at state[i, j], strides (8, 8 * stride)) and step() running
// n steps in C++ without the GIL.
#include <pybind11/stl.h>

#include <stdexcept>

#include "bindings.hpp"
#include "rotorbench/batch/batch_sim.hpp"

namespace {

namespace py = pybind11;
using rb::batch::BatchSim;

// A (N, cols) view of state elements [first, first + cols) of every vehicle, kept alive by the
// Python BatchSim it belongs to.
py::array_t<double> stateView(BatchSim& b, const py::object& owner, int first, int cols) {
  const py::ssize_t s = static_cast<py::ssize_t>(sizeof(double));
  return py::array_t<double>({static_cast<py::ssize_t>(b.size()), static_cast<py::ssize_t>(cols)},
                             {s, s * static_cast<py::ssize_t>(b.stride())}, b.state() + first * static_cast<long>(b.stride()), owner);
}

std::unique_ptr<BatchSim> makeBatch(const std::vector<rbpy::PyVehicle>& vehicles, double dt, int threads,
                                    const std::string& isa, double max_body_rate, double altitude) {
  rb::batch::BatchOptions o;
  o.dt_s = dt;
  o.threads = threads;
  o.max_body_rate_rad_s = max_body_rate;
  o.altitude_m = altitude;
  if (!rb::batch::isaFromString(isa, &o.isa, &o.auto_isa))
    throw std::invalid_argument("isa \"" + isa + "\": expected auto, avx512, avx2 or baseline");
  std::vector<rb::Vehicle> vs;
  for (const rbpy::PyVehicle& p : vehicles) vs.push_back(p.v);
  auto b = std::make_unique<BatchSim>();
  std::string err;
  {
    py::gil_scoped_release nogil;  // trims every vehicle
    err = b->init(vs, o);
  }
  if (!err.empty()) throw std::invalid_argument(err);
  return b;
}

int step(BatchSim& b, const py::array_t<double, py::array::c_style | py::array::forcecast>& u, long n_steps) {
  if (u.ndim() != 2 || u.shape(0) != b.size() || u.shape(1) != b.inputDim())
    throw std::invalid_argument("inputs: an array of shape (" + std::to_string(b.size()) + ", " +
                                std::to_string(b.inputDim()) + ") expected (vehicles, rotors), got " +
                                std::to_string(u.ndim()) + " dimensions" +
                                (u.ndim() == 2 ? " of shape (" + std::to_string(u.shape(0)) + ", " +
                                                     std::to_string(u.shape(1)) + ")"
                                               : std::string()));
  const double* p = u.data();
  py::gil_scoped_release nogil;
  return b.step(p, static_cast<std::size_t>(b.inputDim()), n_steps);
}

}  // namespace

namespace rbpy {

void bindBatch(py::module_& m) {
  using rb::State;
  py::class_<BatchSim>(m, "BatchSim",
                       "N vehicles stepped together by fixed RK4 steps (core/batch). The state is a view of "
                       "the C++ storage: writing into it moves the vehicles.")
      .def(py::init(&makeBatch), py::arg("vehicles"), py::arg("dt") = 1e-4, py::arg("threads") = 0,
           py::arg("isa") = "auto", py::arg("max_body_rate") = 200.0, py::arg("altitude") = 10.0)
      .def("step", &step, py::arg("inputs"), py::arg("n_steps") = 1,
           "Hold inputs (vehicles, rotors) for n_steps steps; returns how many vehicles diverged in the call.")
      .def("__len__", &BatchSim::size)
      .def_property_readonly("n_inputs", &BatchSim::inputDim)
      .def_property_readonly("dt", &BatchSim::dt)
      .def_property_readonly("isa", [](const BatchSim& b) { return std::string(rb::batch::toString(b.isa())); })
      .def_property_readonly("threads", &BatchSim::threads)
      .def_property_readonly("vectorised_count", &BatchSim::vectorisedCount)
      .def_property_readonly("last_step_seconds", &BatchSim::lastStepSeconds,
                             "C++ wall time of the last step() call [s] (the rest of a call's time is Python's)")
      .def_property_readonly("state", [](py::object self) {
        BatchSim& b = self.cast<BatchSim&>();
        return stateView(b, self, 0, State::kDim);
      })
      .def_property_readonly("p_W", [](py::object self) { return stateView(self.cast<BatchSim&>(), self, State::kP, 3); })
      .def_property_readonly("v_W", [](py::object self) { return stateView(self.cast<BatchSim&>(), self, State::kV, 3); })
      .def_property_readonly("q_WB", [](py::object self) { return stateView(self.cast<BatchSim&>(), self, State::kQ, 4); })
      .def_property_readonly("omega_B", [](py::object self) { return stateView(self.cast<BatchSim&>(), self, State::kOmega, 3); })
      .def_property_readonly("w", [](py::object self) {
        BatchSim& b = self.cast<BatchSim&>();
        return stateView(b, self, State::kW, b.inputDim());
      })
      .def_property_readonly("trim_inputs", [](const BatchSim& b) {
        py::array_t<double> a({b.size(), b.inputDim()});
        auto r = a.mutable_unchecked<2>();
        for (int i = 0; i < b.size(); ++i)
          for (int k = 0; k < b.inputDim(); ++k) r(i, k) = b.trimInputs(i)[k];
        return a;
      })
      .def_property_readonly("steps", [](const BatchSim& b) {
        py::array_t<long> a(b.size());
        for (int i = 0; i < b.size(); ++i) a.mutable_at(i) = b.steps(i);
        return a;
      })
      .def_property_readonly("time", [](const BatchSim& b) {
        py::array_t<double> a(b.size());
        for (int i = 0; i < b.size(); ++i) a.mutable_at(i) = double(b.steps(i)) * b.dt();
        return a;
      })
      .def_property_readonly("diverged", [](const BatchSim& b) {
        py::array_t<bool> a(b.size());
        for (int i = 0; i < b.size(); ++i) a.mutable_at(i) = b.diverged(i);
        return a;
      })
      .def_property_readonly("reasons", [](const BatchSim& b) {
        std::vector<std::string> r;
        for (int i = 0; i < b.size(); ++i) r.push_back(b.reason(i));
        return r;
      })
      .def_property_readonly("scalar_reasons", [](const BatchSim& b) {
        std::vector<std::string> r;
        for (int i = 0; i < b.size(); ++i) r.push_back(b.scalarReason(i));
        return r;
      })
      .def_property_readonly_static("state_columns", [](const py::object&) {
        // The State layout (physics/model.hpp), one name per column of `state`.
        std::vector<std::string> c(State::kDim, "unused");
        const char* xyz[3] = {"x", "y", "z"};
        for (int a = 0; a < 3; ++a) {
          c[static_cast<std::size_t>(State::kP + a)] = std::string("p_W_") + xyz[a] + "_m";
          c[static_cast<std::size_t>(State::kV + a)] = std::string("v_W_") + xyz[a] + "_m_s";
          c[static_cast<std::size_t>(State::kOmega + a)] = std::string("omega_B_") + xyz[a] + "_rad_s";
        }
        const char* q[4] = {"w", "x", "y", "z"};
        for (int a = 0; a < 4; ++a) c[static_cast<std::size_t>(State::kQ + a)] = std::string("q_WB_") + q[a];
        c[State::kCharge] = "charge_C";
        for (int r = 0; r < rb::kMaxRotors; ++r) {
          c[static_cast<std::size_t>(State::kW + r)] = "w" + std::to_string(r + 1) + "_rad_s";
          c[static_cast<std::size_t>(State::kIq + r)] = "i_q" + std::to_string(r + 1) + "_A";
        }
        return c;
      });
}

}  // namespace rbpy
