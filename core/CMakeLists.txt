# The engine and its tools, one static library per module. Dependencies point one way, and each
# module's headers are visible only to the modules that link it:
#
#   physics   <- io <- sim      <- batch
#                 ^ <- logs     <- diagnose <- verify      (diagnose also uses batch)
#                 ^ <- identify              (verify also uses sim and truth)
#   truth  (links only Eigen: shares no code with the engine)
#
# physics links only Eigen; only diagnose links Ceres; nothing here links a GUI library.

# rotorbench_module(NAME SOURCES file... [PUBLIC target...] [PRIVATE target...])
# Sources are under NAME/src, exported headers under NAME/include/rotorbench/NAME.
function(rotorbench_module name)
  cmake_parse_arguments(M "" "" "SOURCES;PUBLIC;PRIVATE" ${ARGN})
  list(TRANSFORM M_SOURCES PREPEND ${name}/src/)
  add_library(rotorbench_${name} STATIC ${M_SOURCES})
  target_include_directories(rotorbench_${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/${name}/include)
  target_link_libraries(rotorbench_${name} PUBLIC ${M_PUBLIC} PRIVATE ${M_PRIVATE})
endfunction()

rotorbench_module(physics
  SOURCES conventions.cpp units.cpp vehicle.cpp effects.cpp motor.cpp model.cpp integrators.cpp
  PUBLIC Eigen3::Eigen)

rotorbench_module(io
  SOURCES input_error.cpp text_file.cpp toml_reader.cpp vehicle_file.cpp log_csv.cpp table_csv.cpp
          log_import.cpp log_import_mapping.cpp log_import_offsets.cpp
  PUBLIC rotorbench_physics tomlplusplus::tomlplusplus)
target_compile_definitions(rotorbench_io PRIVATE ROTORBENCH_SOURCE_PRESETS="${PROJECT_SOURCE_DIR}/presets")

rotorbench_module(sim
  SOURCES control.cpp trim.cpp maneuver.cpp simulation.cpp realtime.cpp metrics.cpp validation.cpp
  PUBLIC rotorbench_io)

# Batched stepping: the lean-path derivative vectorised across vehicles. Its kernel is compiled
# three times (x86-64-v2, -v3 = AVX2, -v4 = AVX-512) and chosen at run time from the CPU; no FMA
# contraction in any variant, so that all three give the same bits as the scalar engine; no LTO
# for them, so that code built for one instruction set is never merged into another's.
rotorbench_module(batch
  SOURCES batch_sim.cpp isa.cpp kernel_baseline.cpp kernel_avx2.cpp kernel_avx512.cpp
  PUBLIC rotorbench_sim)
set(rb_kernel_flags -ffp-contract=off -fno-math-errno -fno-lto -Wno-psabi)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  set_source_files_properties(batch/src/kernel_avx2.cpp PROPERTIES COMPILE_OPTIONS "${rb_kernel_flags};-march=x86-64-v3")
  set_source_files_properties(batch/src/kernel_avx512.cpp PROPERTIES COMPILE_OPTIONS "${rb_kernel_flags};-march=x86-64-v4;-mprefer-vector-width=512")
endif()
set_source_files_properties(batch/src/kernel_baseline.cpp PROPERTIES COMPILE_OPTIONS "${rb_kernel_flags}")

rotorbench_module(logs
  SOURCES autopilot_log.cpp ulog.cpp ulog_parser.cpp ulog_data.cpp dataflash.cpp dataflash_scanner.cpp
          blackbox.cpp blackbox_header.cpp blackbox_frames.cpp blackbox_encoding.cpp channel_map.cpp
  PUBLIC rotorbench_io)

rotorbench_module(identify
  SOURCES estimate.cpp inertia.cpp stand.cpp stand_files.cpp stand_throttle.cpp step.cpp prop.cpp
  PUBLIC rotorbench_io)

rotorbench_module(diagnose
  SOURCES channel.cpp candidates.cpp fit.cpp metrics.cpp scoring.cpp replay.cpp report.cpp report_json.cpp context.cpp evaluate.cpp diagnose.cpp
  PUBLIC rotorbench_logs
  PRIVATE rotorbench_batch Ceres::ceres)

# The independent truth generator: its own rigid body, blade-element rotors, DC motors, controller
# and sensors. It links only Eigen, so that it cannot reuse the engine it is there to check.
rotorbench_module(truth
  SOURCES rigid_body.cpp rotor.cpp motor.cpp controller.cpp sensors.cpp flight.cpp flight_datasheet.cpp
          flight_plan.cpp flight_simulate.cpp
  PUBLIC Eigen3::Eigen)

# Verification tools rather than the product: the diagnosis's validation on the independent
# truth generator, the engine-made regression bench (diagnose-bench) and the long-run soak. They use the engine; nothing in the engine uses them.
rotorbench_module(verify
  SOURCES diagnose_bench.cpp independent_bench.cpp real_flights.cpp soak.cpp
  PUBLIC rotorbench_diagnose rotorbench_sim rotorbench_truth)
