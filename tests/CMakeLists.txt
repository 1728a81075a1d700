find_package(GTest REQUIRED)
include(GoogleTest)

# One test file per source file, in a folder per module as in core/. The lists are explicit: a
# name without its file is a configure error, not a silently skipped test.
# rotorbench_tests(MODULE LINK target... TESTS name...) adds tests/MODULE/NAME.cpp as the
# executable MODULE_NAME, linked with the module's library and GoogleTest.
function(rotorbench_tests module)
  cmake_parse_arguments(T "" "" "LINK;TESTS" ${ARGN})
  foreach(t IN LISTS T_TESTS)
    set(exe ${module}_${t})
    add_executable(${exe} ${module}/${t}.cpp)
    target_include_directories(${exe} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_link_libraries(${exe} PRIVATE ${T_LINK} GTest::gtest GTest::gtest_main)
    target_compile_definitions(${exe} PRIVATE
      ROTORBENCH_DATA_DIR="${ROTORBENCH_DATA_DIR}"
      ROTORBENCH_CLI="$<TARGET_FILE:rotorbench>"
      ROTORBENCH_TEST_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
    gtest_discover_tests(${exe} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${ROTORBENCH_TEST_TIMEOUT})
  endforeach()
endfunction()

# A hang guard, not a speed check: the sanitizer build (-O1, ASan + UBSan) runs the end-to-end
# tests (the small diagnose-bench, the soaks) several times slower than the normal one.
if(ROTORBENCH_SANITIZE)
  set(ROTORBENCH_TEST_TIMEOUT 1500)
else()
  set(ROTORBENCH_TEST_TIMEOUT 600)
endif()

rotorbench_tests(physics LINK rotorbench_sim
  TESTS test_conventions test_effects test_motor test_model test_integrators)
rotorbench_tests(io LINK rotorbench_io
  TESTS test_vehicle_file test_log_csv test_table_csv test_log_import test_text_file)
rotorbench_tests(sim LINK rotorbench_sim
  TESTS test_control test_trim test_metrics test_simulation test_maneuver test_realtime test_presets
        test_allocation)
rotorbench_tests(batch LINK rotorbench_batch
  TESTS test_batch_sim test_isa test_kernel)
rotorbench_tests(logs LINK rotorbench_logs
  TESTS test_ulog test_dataflash test_blackbox test_channel_map)
rotorbench_tests(identify LINK rotorbench_identify
  TESTS test_estimate test_inertia test_stand test_step test_prop)
rotorbench_tests(diagnose LINK rotorbench_diagnose rotorbench_verify rotorbench_sim
  TESTS test_channel test_candidates test_fit test_metrics test_scoring test_replay test_report test_diagnose)
rotorbench_tests(verify LINK rotorbench_verify
  TESTS test_soak test_independent_bench test_real_flights)
rotorbench_tests(truth LINK rotorbench_truth
  TESTS test_rigid_body test_rotor test_motor test_controller test_sensors test_flight)
rotorbench_tests(app LINK rotorbench_sim
  TESTS test_cli test_bad_input test_docs)

# Fuzz targets: replayed over their regression inputs in every build, fuzzed in the clang one.
add_subdirectory(fuzz)

if(ROTORBENCH_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_executable(rotorbench_bench bench/bench_step.cpp bench/bench_logs.cpp)
  target_include_directories(rotorbench_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(rotorbench_bench PRIVATE ROTORBENCH_DATA_DIR="${ROTORBENCH_DATA_DIR}")
  target_link_libraries(rotorbench_bench PRIVATE rotorbench_sim rotorbench_batch rotorbench_logs rotorbench_diagnose benchmark::benchmark)
endif()

# GUI tests: need rotorbench_ui; the screenshot and scripted tests run under xvfb-run.
if(TARGET rotorbench_ui)
  rotorbench_tests(ui LINK rotorbench_ui TESTS test_plot test_view3d test_platform)
  find_program(XVFB_RUN xvfb-run)
  add_executable(gui_screenshot_check ui/gui_screenshot_check.cpp)
  target_link_libraries(gui_screenshot_check PRIVATE PkgConfig::STB)
  add_executable(test_gui_scripted ui/test_gui_scripted.cpp)
  target_include_directories(test_gui_scripted PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(test_gui_scripted PRIVATE rotorbench_ui GTest::gtest)
  target_compile_definitions(test_gui_scripted PRIVATE ROTORBENCH_DATA_DIR="${ROTORBENCH_DATA_DIR}")
  if(XVFB_RUN)
    add_test(NAME Gui.ScreenshotRollDoublet
      COMMAND sh -c "'${XVFB_RUN}' -a -s '-screen 0 1600x1000x24' '$<TARGET_FILE:rotorbench>' gui --maneuver roll_doublet --frames 120 --screenshot '${CMAKE_CURRENT_BINARY_DIR}/gui_roll_doublet.png' && '$<TARGET_FILE:gui_screenshot_check>' '${CMAKE_CURRENT_BINARY_DIR}/gui_roll_doublet.png'")
    set_tests_properties(Gui.ScreenshotRollDoublet PROPERTIES TIMEOUT 300)
    # The identify panel fits the Crazyflie stand ramp from the data directory; without it the
    # test skips (exit 77) with one line naming the missing file.
    add_test(NAME Gui.ScreenshotIdentify
      COMMAND sh -c "f=\"\${ROTORBENCH_DATA_DIR:-${ROTORBENCH_DATA_DIR}}/thruststand/crazyflie/cf21_bitcraze2021__cf2.1-stock-prop.csv\"; [ -e \"\$f\" ] || { echo \"skipped: data set absent: \$f (Crazyflie stand ramps, IMRCLab/crazyflie-data-collection; set ROTORBENCH_DATA_DIR)\"; exit 77; }; '${XVFB_RUN}' -a -s '-screen 0 1600x1000x24' '$<TARGET_FILE:rotorbench>' gui --identify thrust --frames 20 --screenshot '${CMAKE_CURRENT_BINARY_DIR}/gui_identify.png' && '$<TARGET_FILE:gui_screenshot_check>' '${CMAKE_CURRENT_BINARY_DIR}/gui_identify.png' --identify")
    set_tests_properties(Gui.ScreenshotIdentify PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
    # Reads the thesis doublets from $ROTORBENCH_DATA_DIR (else the configured directory), as the
    # gtest tests do; without them it skips (exit 77) with one line naming the missing file.
    add_test(NAME Gui.ScreenshotDiagnosis
      COMMAND sh -c "d=\"\${ROTORBENCH_DATA_DIR:-${ROTORBENCH_DATA_DIR}}\"; t=\"\$d/thesis_doublets\"; for f in \"\$t/roll.csv\" \"\$t/pitch.csv\"; do [ -e \"\$f\" ] || { echo \"skipped: data set absent: \$f (thesis doublets: roll and pitch doublets of the QC730 thesis, yibochallinger/quadcoptersimulator; set ROTORBENCH_DATA_DIR)\"; exit 77; }; done; '${XVFB_RUN}' -a -s '-screen 0 1600x1000x24' '$<TARGET_FILE:rotorbench>' gui --no-persist --diagnose \"\$t/roll.csv,\$t/pitch.csv\" --diagnose-mapping thesis_doublets --frames 10 --screenshot '${CMAKE_CURRENT_BINARY_DIR}/gui_diagnosis.png' && '$<TARGET_FILE:gui_screenshot_check>' '${CMAKE_CURRENT_BINARY_DIR}/gui_diagnosis.png' --diagnosis")
    set_tests_properties(Gui.ScreenshotDiagnosis PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
    add_test(NAME Gui.Scripted COMMAND ${XVFB_RUN} -a -s "-screen 0 1600x1000x24" $<TARGET_FILE:test_gui_scripted>)
    set_tests_properties(Gui.Scripted PROPERTIES TIMEOUT 300)
    if(ROTORBENCH_SANITIZE)
      # Mesa's GL driver is dlopen()ed and unloaded at exit, so its few once-only allocations
      # reach LeakSanitizer with unsymbolisable frames ("<unknown module>") that no suppression
      # can name. The GUI tests keep AddressSanitizer and UBSan; leak checking stays on for every
      # other test, which covers all of core.
      set_tests_properties(Gui.ScreenshotRollDoublet Gui.ScreenshotIdentify Gui.ScreenshotDiagnosis Gui.Scripted
        PROPERTIES ENVIRONMENT "ASAN_OPTIONS=detect_leaks=0:abort_on_error=1:strict_string_checks=1")
    endif()
  else()
    message(WARNING "xvfb-run not found: the GUI screenshot and scripted tests are not registered")
  endif()
endif()
