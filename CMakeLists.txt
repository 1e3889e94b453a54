# compassd — sequential hard-iron calibration and tilt-compensated heading
# for embedded Linux. See README.md.
cmake_minimum_required(VERSION 3.25)
project(compassd VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "Compass daemon: RLS hard-iron calibration, heading over LCM")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(COMPASSD_SANITIZE "Build with -fsanitize=address,undefined" OFF)
option(COMPASSD_WERROR "Treat warnings as errors (CI and developer builds: .ci/test turns it on; never forced on a user's or packager's build)" OFF)
option(COMPASSD_BUILD_TESTS "Build the test suite" ON)
set(COMPASSD_MODULES "core;geomag;io;sim;config;lcm;sources;hardware;daemon;tools" CACHE STRING
    "Modules of src/ (and their tests) to build; a subset speeds up work on one module")
option(COMPASSD_BUILD_BENCHMARKS "Build compass-bench and the Google benchmarks" ON)

include(GNUInstallDirs)

add_compile_options(-Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
                    -Wcast-align -Wformat=2 -Wimplicit-fallthrough)
if(COMPASSD_WERROR)
  add_compile_options(-Werror)
endif()
# No contraction of a*b+c into fused multiply-adds (GCC's default for C++
# is -ffp-contract=fast): aarch64 has FMA in its base ISA and GCC fuses there
# by default, while x86-64's and armhf's (VFPv3-D16) baselines have none, so
# the same source rounded differently per target. The calibrator's gates
# compare residuals against thresholds, so one rounding can flip a marginal
# accept/reject and the runs drift apart; without contraction every target
# evaluates the same IEEE-754 operations in the same order (compass-bench's
# tables on arm64/armhf are identical to x86-64's: .ci/cross-test, which
# states what is left below the printed digits, e.g. Eigen's NEON FMA).
# On x86-64 and armhf this changes no instruction.
add_compile_options($<$<COMPILE_LANG_AND_ID:CXX,GNU,Clang>:-ffp-contract=off>
                    $<$<COMPILE_LANG_AND_ID:C,GNU,Clang>:-ffp-contract=off>)
if(COMPASSD_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined -fno-sanitize-recover=all)
endif()

# libFuzzer harnesses of the parsers of untrusted input (test/fuzz/README.md):
# clang only, in a build directory of their own (.ci/fuzz). Every library is
# instrumented for coverage and built with ASan+UBSan; the harnesses link
# libFuzzer's main.
option(COMPASSD_FUZZ "Build the libFuzzer harnesses of test/fuzz (clang; own build dir)" OFF)
if(COMPASSD_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "COMPASSD_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++ "
                        "-DCMAKE_C_COMPILER=clang (Debian: clang, libclang-rt-14-dev)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# ---- Dependencies (all from Debian's packages; see .ci/install-deps) -------
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)

# Headers of the public core API.
set(COMPASSD_INCLUDE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/include)

# Install directories of the unit, udev, sysusers and Python files, and the
# Debian packages (src/packaging/).
include(src/packaging/install_dirs.cmake)

add_subdirectory(src)
# The man pages (after src/: they follow which tools are built).
add_subdirectory(src/man)

if(COMPASSD_BUILD_TESTS)
  enable_testing()
  add_subdirectory(test)
endif()
if(COMPASSD_FUZZ)
  add_subdirectory(test/fuzz)
endif()

# The installed config is config/compassd.toml with [sensor] source = "iio"
# (auto-detection; the demo file in the tree keeps the simulator): an
# installed compassd never publishes simulated headings. Generated at
# configure time, so keys other branches add to the demo file carry over.
include(src/packaging/packaged_config.cmake)
install(FILES ${COMPASSD_PACKAGED_CONFIG}
        DESTINATION ${CMAKE_INSTALL_FULL_SYSCONFDIR}/compassd COMPONENT daemon)

include(src/packaging/debian.cmake)
