# The Python module `rotorbench`: the pybind11 extension `_rotorbench` and the pure-Python
# package around it (rotorbench/__init__.py, rotorbench/distributed.py), laid out in
# <build>/python/rotorbench/ so that PYTHONPATH=<build>/python imports it from the build tree.

# Debian's interpreter, which has numpy, pytest and distributed from apt; another `python3` on
# PATH (a pyenv one, say) may lack them. Overridable: -DROTORBENCH_PYTHON=/path/to/python3.
if(EXISTS /usr/bin/python3)
  set(_rb_default_python /usr/bin/python3)
else()
  find_program(_rb_default_python NAMES python3 REQUIRED)
endif()
set(ROTORBENCH_PYTHON "${_rb_default_python}" CACHE FILEPATH "Python interpreter the module is built for and tested with")
set(PYTHON_EXECUTABLE "${ROTORBENCH_PYTHON}")
set(Python_EXECUTABLE "${ROTORBENCH_PYTHON}")
find_package(pybind11 CONFIG REQUIRED)

execute_process(COMMAND "${ROTORBENCH_PYTHON}" -c "import numpy"
                RESULT_VARIABLE _rb_numpy_missing OUTPUT_QUIET ERROR_QUIET)
if(_rb_numpy_missing)
  message(FATAL_ERROR "${ROTORBENCH_PYTHON} has no numpy (Debian: python3-numpy); "
                      "set ROTORBENCH_PYTHON or configure with -DROTORBENCH_BUILD_PYTHON=OFF")
endif()

set(ROTORBENCH_PYTHON_BUILD_DIR "${PROJECT_BINARY_DIR}/python" CACHE INTERNAL "")
set(_rb_pkg_dir "${ROTORBENCH_PYTHON_BUILD_DIR}/rotorbench")

pybind11_add_module(_rotorbench
  src/module.cpp src/errors.cpp src/bind_vehicle.cpp src/bind_sim.cpp src/bind_logs.cpp
  src/bind_diagnose.cpp src/bind_identify.cpp src/bind_batch.cpp)
target_link_libraries(_rotorbench PRIVATE rotorbench_diagnose rotorbench_identify rotorbench_sim rotorbench_logs
                                          rotorbench_batch Threads::Threads)
set_target_properties(_rotorbench PROPERTIES LIBRARY_OUTPUT_DIRECTORY "${_rb_pkg_dir}")

set(_rb_py_files rotorbench/__init__.py rotorbench/distributed.py)
foreach(f IN LISTS _rb_py_files)
  configure_file(${f} "${ROTORBENCH_PYTHON_BUILD_DIR}/${f}" COPYONLY)
endforeach()

# cmake --install: the package under <prefix>/lib/pythonX.Y/site-packages (or
# ROTORBENCH_PYTHON_INSTALL_DIR); presets are found as in the build tree (ROTORBENCH_PRESETS).
set(ROTORBENCH_PYTHON_INSTALL_DIR "lib/python${PYTHON_VERSION_MAJOR}.${PYTHON_VERSION_MINOR}/site-packages"
    CACHE STRING "Install directory of the Python package, relative to CMAKE_INSTALL_PREFIX")
install(TARGETS _rotorbench LIBRARY DESTINATION "${ROTORBENCH_PYTHON_INSTALL_DIR}/rotorbench")
install(FILES ${_rb_py_files} DESTINATION "${ROTORBENCH_PYTHON_INSTALL_DIR}/rotorbench")
