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
#ifdef ROTORBENCH_HAVE_BATCH
  bindBatch(m);
#endif
  m.attr("has_batch") =
#ifdef ROTORBENCH_HAVE_BATCH
      true;
#else
      false;
#endif
}
