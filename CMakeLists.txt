cmake_minimum_required(VERSION 3.25)
project(rotorbench VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
# -fno-math-errno lets sqrt inline; the model never relies on errno.
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG -fno-math-errno")
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(ROTORBENCH_BUILD_TESTS "Build the GoogleTest suite" ON)
option(ROTORBENCH_BUILD_BENCHMARKS "Build the Google Benchmark executable" ON)
option(ROTORBENCH_BUILD_GUI "Build the interactive workbench (Dear ImGui, GLFW, OpenGL)" ON)
option(ROTORBENCH_SANITIZE "Build everything with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(ROTORBENCH_FUZZ "Build the libFuzzer targets (needs clang: CXX=clang++)" OFF)
option(ROTORBENCH_X86_64_V2 "On x86-64, compile for x86-64-v2 (SSE4.2, POPCNT): every x86-64 CPU since about 2009" ON)
option(ROTORBENCH_BUILD_PYTHON "Build the Python module rotorbench (pybind11, numpy; app/python)" ON)

# The public data sets (thesis doublets, Crazyflie flights, stands, propellers, autopilot logs):
# read by the tests and by the workbench's default diagnosis. Absent data skips those tests.
# The environment variable ROTORBENCH_DATA_DIR overrides it at run time.
set(ROTORBENCH_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH "Directory of the public data sets")

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(Ceres 2.1 REQUIRED)

add_compile_options(-Wall -Wextra -Wpedantic)

# x86-64-v2 rather than the first x86-64 (SSE2): the SSE4.1 blends, rounding and tests on the
# model's rotor arrays take 3-5 % off an all-effects RK4 step (measured, A/B). It changes no
# data layout (Eigen keeps 16-byte alignment up to SSE4.2), so the Debian libraries link as
# they are. -DROTORBENCH_X86_64_V2=OFF for an older CPU; other architectures are not affected.
if(ROTORBENCH_X86_64_V2 AND CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  include(CheckCXXCompilerFlag)
  check_cxx_compiler_flag(-march=x86-64-v2 ROTORBENCH_HAS_X86_64_V2)
  if(ROTORBENCH_HAS_X86_64_V2)
    add_compile_options(-march=x86-64-v2)
  endif()
endif()

# Sanitizer build: every target, the tests included, is instrumented; a UB report
# aborts the test (no recovery) so that CI fails on it instead of printing and passing.
if(ROTORBENCH_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
# libFuzzer build: coverage instrumentation everywhere, the fuzzer's main only in the
# fuzz_* targets (tests/fuzz/CMakeLists.txt). Used with ROTORBENCH_SANITIZE=ON.
if(ROTORBENCH_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "ROTORBENCH_FUZZ needs clang (configure with CXX=clang++)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

# Link-time optimisation lets the small model functions (quaternion algebra, motor equations)
# inline into the derivative across translation units: about 1.4x faster steps.
include(CheckIPOSupported)
check_ipo_supported(RESULT ROTORBENCH_IPO OUTPUT ipo_msg LANGUAGES CXX)
if(ROTORBENCH_IPO AND CMAKE_BUILD_TYPE STREQUAL "Release" AND NOT ROTORBENCH_SANITIZE AND NOT ROTORBENCH_FUZZ)
  set(CMAKE_INTERPROCEDURAL_OPTIMIZATION ON)
  # Model::derivativeN is [[gnu::flatten]] here only: in the sanitizer and fuzz builds the
  # instrumented, fully inlined body takes GCC tens of minutes to compile.
  add_compile_definitions(ROTORBENCH_FLATTEN_HOT_PATH=1)
  # GCC 12 reports false -Wstringop-overflow/-Wrestrict in libstdc++ string code at LTO time.
  add_link_options(-Wno-stringop-overflow -Wno-restrict)
endif()

# The Python extension is a shared object that links the core's static libraries, so they must be
# position-independent code.
if(ROTORBENCH_BUILD_PYTHON)
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
endif()

add_subdirectory(core)
if(ROTORBENCH_BUILD_GUI)
  add_subdirectory(ui)
endif()
add_subdirectory(app)
if(ROTORBENCH_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
  if(TARGET _rotorbench)
    add_subdirectory(tests/python)
  endif()
endif()

