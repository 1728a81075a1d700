find_package(GTest REQUIRED)
include(GoogleTest)

# One test executable per source file under test, as MuJoCo does. A file not yet written is
# skipped so that the list can name the whole plan.
set(ROTORBENCH_TESTS
  test_conventions test_effects test_motor test_model test_integrators test_control test_trim
  test_metrics test_sim test_presets test_vehicle_io test_maneuver test_log_csv test_allocation
  test_cli test_realtime test_table_csv test_identify test_ident_inertia test_ident_stand
  test_ident_step test_ident_prop test_diag_fit test_diag_candidates test_diagnose test_diag_metrics test_log_import
  test_diag_report test_diag_replay test_alog test_alog_ulog test_alog_dataflash test_alog_blackbox test_alog_map
  test_bad_input test_soak)
# A hang guard, not a speed check: the sanitizer build (-O1, ASan + UBSan) runs the end-to-end
# tests (the small diagnose-bench, the soaks) several times slower than the normal one.
if(ROTORBENCH_SANITIZE)
  set(ROTORBENCH_TEST_TIMEOUT 1500)
else()
  set(ROTORBENCH_TEST_TIMEOUT 600)
endif()
foreach(t IN LISTS ROTORBENCH_TESTS)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${t}.cpp)
    add_executable(${t} ${t}.cpp)
    target_link_libraries(${t} PRIVATE rotorbench_core GTest::gtest GTest::gtest_main)
    target_compile_definitions(${t} PRIVATE
      ROTORBENCH_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data"
      ROTORBENCH_CLI="$<TARGET_FILE:rotorbench>"
      ROTORBENCH_TEST_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
    gtest_discover_tests(${t} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${ROTORBENCH_TEST_TIMEOUT})
  endif()
endforeach()

# Fuzz targets: replayed over their regression inputs in every build, fuzzed in the clang one.
add_subdirectory(fuzz)

if(ROTORBENCH_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench_step.cpp)
    add_executable(rotorbench_bench bench_step.cpp)
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench_alog.cpp)
      target_sources(rotorbench_bench PRIVATE bench_alog.cpp)
      target_compile_definitions(rotorbench_bench PRIVATE ROTORBENCH_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data")
    endif()
    target_link_libraries(rotorbench_bench PRIVATE rotorbench_core benchmark::benchmark)
  endif()
endif()

# GUI tests: need rotorbench_ui; the screenshot and scripted tests run under xvfb-run.
if(TARGET rotorbench_ui)
  foreach(t test_plot test_view3d test_platform)
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${t}.cpp)
      add_executable(${t} ${t}.cpp)
      target_link_libraries(${t} PRIVATE rotorbench_ui GTest::gtest GTest::gtest_main)
      gtest_discover_tests(${t} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
    endif()
  endforeach()
  find_program(XVFB_RUN xvfb-run)
  add_executable(gui_screenshot_check gui_screenshot_check.cpp)
  target_link_libraries(gui_screenshot_check PRIVATE PkgConfig::STB)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_gui_scripted.cpp)
    add_executable(test_gui_scripted test_gui_scripted.cpp)
    target_link_libraries(test_gui_scripted PRIVATE rotorbench_ui GTest::gtest)
    target_compile_definitions(test_gui_scripted PRIVATE ROTORBENCH_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data")
  endif()
  if(XVFB_RUN)
    add_test(NAME Gui.ScreenshotRollDoublet
      COMMAND sh -c "'${XVFB_RUN}' -a -s '-screen 0 1600x1000x24' '$<TARGET_FILE:rotorbench>' gui --maneuver roll_doublet --frames 120 --screenshot '${CMAKE_CURRENT_BINARY_DIR}/gui_roll_doublet.png' && '$<TARGET_FILE:gui_screenshot_check>' '${CMAKE_CURRENT_BINARY_DIR}/gui_roll_doublet.png'")
    set_tests_properties(Gui.ScreenshotRollDoublet PROPERTIES TIMEOUT 300)
    add_test(NAME Gui.ScreenshotIdentify
      COMMAND sh -c "'${XVFB_RUN}' -a -s '-screen 0 1600x1000x24' '$<TARGET_FILE:rotorbench>' gui --identify thrust --frames 20 --screenshot '${CMAKE_CURRENT_BINARY_DIR}/gui_identify.png' && '$<TARGET_FILE:gui_screenshot_check>' '${CMAKE_CURRENT_BINARY_DIR}/gui_identify.png' --identify")
    set_tests_properties(Gui.ScreenshotIdentify PROPERTIES TIMEOUT 300)
    set(thesis "${PROJECT_SOURCE_DIR}/../shared/data/thesis_doublets")
    add_test(NAME Gui.ScreenshotDiagnosis
      COMMAND sh -c "'${XVFB_RUN}' -a -s '-screen 0 1600x1000x24' '$<TARGET_FILE:rotorbench>' gui --no-persist --diagnose '${thesis}/roll.csv,${thesis}/pitch.csv' --diagnose-mapping thesis_doublets --frames 10 --screenshot '${CMAKE_CURRENT_BINARY_DIR}/gui_diagnosis.png' && '$<TARGET_FILE:gui_screenshot_check>' '${CMAKE_CURRENT_BINARY_DIR}/gui_diagnosis.png' --diagnosis")
    set_tests_properties(Gui.ScreenshotDiagnosis PROPERTIES TIMEOUT 300)
    if(TARGET test_gui_scripted)
      add_test(NAME Gui.Scripted COMMAND ${XVFB_RUN} -a -s "-screen 0 1600x1000x24" $<TARGET_FILE:test_gui_scripted>)
      set_tests_properties(Gui.Scripted PROPERTIES TIMEOUT 300)
    endif()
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
