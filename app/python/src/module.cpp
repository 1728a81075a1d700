// The extension `_rotorbench` behind the Python package `rotorbench` (rotorbench/__init__.py).
// Every call into the engine runs without the GIL, so that Python threads (a Dask worker's
// threads, say) simulate in parallel.
#include "bindings.hpp"

PYBIND11_MODULE(_rotorbench, m) {
  m.doc() = "Rotorbench engine bindings; use the package `rotorbench`, which wraps them.";
  rbpy::registerErrors(m);
  rbpy::bindVehicle(m);
  rbpy::bindSim(m);
  rbpy::bindLogs(m);
  rbpy::bindDiagnose(m);
  rbpy::bindIdentify(m);
  rbpy::bindBatch(m);
}
