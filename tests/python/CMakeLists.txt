# The Python module's pytest suite: one ctest test per file (Python.test_simulate, ...), run by
# the interpreter the module was built for, importing it from the build tree.
set(_rb_py_tests test_vehicle test_simulate test_logs test_identify test_diagnose test_errors test_distributed
                 test_readme test_batch)
foreach(t IN LISTS _rb_py_tests)
  add_test(NAME Python.${t}
    COMMAND "${ROTORBENCH_PYTHON}" -m pytest -q -p no:cacheprovider "${CMAKE_CURRENT_SOURCE_DIR}/${t}.py")
  # ROTORBENCH_DATA_DIR: the configured data root unless the caller's environment overrides it
  # (conftest.py reads $ROTORBENCH_DATA_DIR, then ROTORBENCH_DEFAULT_DATA_DIR).
  set_tests_properties(Python.${t} PROPERTIES
    ENVIRONMENT "PYTHONPATH=${ROTORBENCH_PYTHON_BUILD_DIR};ROTORBENCH_DEFAULT_DATA_DIR=${ROTORBENCH_DATA_DIR};ROTORBENCH_CLI=$<TARGET_FILE:rotorbench>;ROTORBENCH_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
    TIMEOUT 300)
endforeach()
