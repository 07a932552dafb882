cmake_minimum_required(VERSION 3.25)
project(autotour VERSION 0.1.0 LANGUAGES CXX)

# One folder = one library target, in layers (see docs/architecture.md):
#   core -> cloud -> io -> camera -> render -> features -> control -> tour -> app
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(AUTOTOUR_WERROR "Treat warnings as errors (CI turns this on)" OFF)
option(AUTOTOUR_BUILD_TESTS "Build the unit tests" ON)
option(AUTOTOUR_BUILD_BENCH "Build the benchmarks in bench/" ON)
option(AUTOTOUR_BENCH_PEERS "Look for the benchmarks' optional peers (Open3D, nanoflann)" ON)
option(AUTOTOUR_WITH_OPENCV "Look for OpenCV, for the test-only Farneback flow check" ON)
# The instruction set everything is compiled for. The default, x86-64-v3 (AVX2, FMA, BMI2: Intel
# since 2013, AMD since 2015), keeps Eigen's AVX2 code and runs on any such CPU; the splat kernels
# for AVX2 and AVX-512 are compiled beside it with their own flags and chosen at run time
# (src/autotour/render/splat_kernels.h), so -DAUTOTOUR_ARCH=x86-64-v2 (or "" for the compiler's
# default) still splats with AVX-512 where the CPU has it. Empty on other architectures.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  set(AUTOTOUR_X86_64 ON)
  set(AUTOTOUR_ARCH "x86-64-v3" CACHE STRING "Target ISA: -march=<this> (x86-64, x86-64-v2, x86-64-v3, ...)")
else()
  set(AUTOTOUR_X86_64 OFF)
  set(AUTOTOUR_ARCH "" CACHE STRING "Target ISA: -march=<this> (empty: the compiler's default)")
endif()
option(AUTOTOUR_NATIVE "Tune for this machine's CPU (-march=native instead of AUTOTOUR_ARCH): a local build, not for packages" OFF)
option(AUTOTOUR_SANITIZE "Build everything with -fsanitize=address,undefined" OFF)
option(AUTOTOUR_FUZZ "Build the libFuzzer targets in fuzz/ (clang only; see scripts/fuzz.sh)" OFF)
set(AUTOTOUR_SANITIZERS "address,undefined" CACHE STRING
    "What AUTOTOUR_SANITIZE and AUTOTOUR_FUZZ compile with: address,undefined, or undefined alone for long fuzzing runs (several times the executions per second; scripts/fuzz.sh with FUZZ_FAST=1)")
option(AUTOTOUR_PYTHON "Build the Python module in python/ (needs pybind11 and Python 3 development files)" ON)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  # Paths under the source tree are hashed relative to it (CCACHE_BASEDIR) and the working
  # directory is left out of the hash of line-table builds (CCACHE_NOHASHDIR), so that a clean
  # clone at another path (CI) hits the cache of an earlier build.
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CMAKE_COMMAND} -E env CCACHE_BASEDIR=${PROJECT_SOURCE_DIR}
      CCACHE_NOHASHDIR=1 ${CCACHE_PROGRAM})
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(PNG REQUIRED)
find_package(pugixml REQUIRED)  # the E57 reader's XML section
find_package(Threads REQUIRED)

# The warnings of the project's own code (linked PRIVATE; exported with the libraries only because
# static libraries list their private links, so they apply to nothing outside this build).
add_library(autotour_warnings INTERFACE)
target_compile_options(autotour_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                       -Wnon-virtual-dtor -Wno-unused-parameter)
# GCC 12 compiling for AVX-512 warns falsely from its own avx512fintrin.h (GCC bug 105593, fixed
# in 13): wherever Eigen vectorises with AUTOTOUR_NATIVE on an AVX-512 machine, and in the AVX-512
# splat kernel always (src/autotour/render/CMakeLists.txt turns both warnings off for that file).
# -Wmaybe-uninitialized stays off everywhere with GCC 12, as when -march=native was the default,
# since what else it would report with -Werror has not been looked at.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  target_compile_options(autotour_warnings INTERFACE -Wno-maybe-uninitialized)
  # With -fsanitize=address the same headers also trip -Wuninitialized ("__m512d __Y = __Y",
  # 113 times in scripts/sanitize.sh's build with -march=native); it must come after -Wall, hence
  # here.
  if(AUTOTOUR_SANITIZE AND AUTOTOUR_NATIVE)
    target_compile_options(autotour_warnings INTERFACE -Wno-uninitialized)
  endif()
endif()
if(AUTOTOUR_WERROR)
  target_compile_options(autotour_warnings INTERFACE -Werror)
endif()
set(AUTOTOUR_ARCH_FLAGS "")
if(AUTOTOUR_NATIVE)
  set(AUTOTOUR_ARCH_FLAGS -march=native)
elseif(AUTOTOUR_ARCH)
  set(AUTOTOUR_ARCH_FLAGS -march=${AUTOTOUR_ARCH})
endif()
add_compile_options(${AUTOTOUR_ARCH_FLAGS})

# AUTOTOUR_SANITIZE: every target under AddressSanitizer + UndefinedBehaviorSanitizer (any report
# aborts). AUTOTOUR_FUZZ implies it and adds the libFuzzer targets; one tree then serves both the
# sanitizer test suite and the fuzzers (scripts/sanitize.sh), so CI compiles the project under ASan
# once. The readers and the config parser, which the fuzzers drive, are also instrumented for
# coverage (fuzzer-no-link, in fuzz/CMakeLists.txt); the test executables resolve those hooks to the
# sanitizer runtime's no-op defaults.
if(AUTOTOUR_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "AUTOTOUR_FUZZ needs clang (libFuzzer): configure with "
                        "-DCMAKE_CXX_COMPILER=clang++ (scripts/sanitize.sh does)")
  endif()
  set(AUTOTOUR_SANITIZE ON)
endif()
if(AUTOTOUR_SANITIZE)
  # GCC leaves float-cast-overflow out of -fsanitize=undefined (clang includes it); the readers cast
  # file values to integers. Line tables are enough for the reports' stack traces and compile fast.
  set(_autotour_ub undefined)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    set(_autotour_ub undefined,float-cast-overflow)
  endif()
  string(REPLACE "undefined" "${_autotour_ub}" _autotour_sanitizers "${AUTOTOUR_SANITIZERS}")
  add_compile_options(-fsanitize=${_autotour_sanitizers} -fno-sanitize-recover=all
                      -fno-omit-frame-pointer
                      $<IF:$<CXX_COMPILER_ID:Clang>,-gline-tables-only,-g1>)
  add_link_options(-fsanitize=${_autotour_sanitizers})
endif()

include(cmake/autotour_module.cmake)

if(AUTOTOUR_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)  # gtest_main and shared test helpers
endif()

add_subdirectory(src/autotour/core)
add_subdirectory(src/autotour/cloud)
add_subdirectory(src/autotour/io)
add_subdirectory(src/autotour/synth)
add_subdirectory(src/autotour/camera)
add_subdirectory(src/autotour/render)
add_subdirectory(src/autotour/features)
add_subdirectory(src/autotour/control)
add_subdirectory(src/autotour/tour)
add_subdirectory(src/autotour/pipeline)
add_subdirectory(app)
add_subdirectory(tools)
# python/ writes build/python/module.env when this configuration builds the module (read by
# tests/install_test.sh); a module of an earlier configuration must not count.
file(REMOVE ${PROJECT_BINARY_DIR}/python/module.env)
if(AUTOTOUR_PYTHON)
  add_subdirectory(python)
endif()
if(AUTOTOUR_FUZZ)
  add_subdirectory(fuzz)
endif()
if(AUTOTOUR_BUILD_BENCH)
  add_subdirectory(bench)
endif()
include(cmake/autotour_install.cmake)
