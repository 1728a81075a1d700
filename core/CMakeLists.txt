# rotorbench_core: the flight-dynamics engine. Links no GUI or windowing library.
add_library(rotorbench_core
  src/conventions.cpp
  src/vehicle.cpp
  src/effects.cpp
  src/motor.cpp
  src/model.cpp
  src/integrators.cpp
  src/units.cpp
  src/io_error.cpp
  src/toml_reader.cpp
  src/vehicle_io.cpp
  src/maneuver.cpp
  src/control.cpp
  src/trim.cpp
  src/metrics.cpp
  src/log_csv.cpp
  src/sim.cpp
  src/validation.cpp
  src/realtime.cpp
  src/table_csv.cpp
  src/identify.cpp
  src/diag_candidates.cpp
  src/diag_fit.cpp
  src/diagnose.cpp
  src/diag_bench.cpp
  src/diag_metrics.cpp
  src/diag_report.cpp
  src/diag_replay.cpp
  src/log_import.cpp
)
# Identification tools (issue 5) and autopilot-log readers (issue 7): one source per tool or
# format, added as they are written.
foreach(s ident_inertia ident_stand ident_step ident_prop soak alog alog_ulog alog_dataflash alog_blackbox alog_map)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/src/${s}.cpp)
    target_sources(rotorbench_core PRIVATE src/${s}.cpp)
  endif()
endforeach()
target_include_directories(rotorbench_core PUBLIC include PRIVATE src)
target_link_libraries(rotorbench_core PUBLIC Eigen3::Eigen PRIVATE tomlplusplus::tomlplusplus Ceres::ceres)
target_compile_definitions(rotorbench_core PRIVATE
  ROTORBENCH_SOURCE_PRESETS="${PROJECT_SOURCE_DIR}/presets")
