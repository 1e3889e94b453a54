# QEMU VM scenarios (label "kernel"): each boots Debian's own kernel under
# TCG with an initramfs holding compassd, its tools and one scenario script
# (see vm_harness.py), and passes when the VM prints its PASS line.
# Needs the packages and kernels from .ci/kernel-deps; a test reports SKIP
# (exit 77) when qemu or the unpacked kernel is missing.
#   ctest --test-dir build -L kernel --output-on-failure
find_package(Python3 REQUIRED COMPONENTS Interpreter)
set(COMPASSD_KERNEL_CACHE "/work/kernel-cache" CACHE PATH
    "Where .ci/kernel-deps unpacked Debian's kernels (linux-6.1, linux-6.12)")

# Plays a whole motion into the i2c-stub chips from one process (vm_i2c_player.cc).
add_executable(vm_i2c_player vm_i2c_player.cc)

# A cross build boots its own architecture's kernel: arm64 (aarch64) runs
# the scenarios below in qemu-system-aarch64 -M virt on Debian's arm64
# kernel (.ci/kernel-deps-arm64), with the initramfs's libraries from the
# cross sysroot. The polled-IIO calibration and LCM publishing scenarios are
# the arm64 set: the target-specific parts a board has (the arm64 kernel's
# IIO drivers and i2c core, compassd's IIO source and LCM on the target's
# libraries); the rest repeat those parts with other chips, or need gpio-sim,
# which the harness builds for the amd64 kernels only. Other cross targets
# (armhf) register no VM scenario.
set(_vm_target_args "")
set(_vm_target_scenarios "")
if(CMAKE_CROSSCOMPILING)
  if(CMAKE_SYSTEM_PROCESSOR STREQUAL "aarch64")
    set(_vm_target_args --arch arm64 --sysroot ${CMAKE_SYSROOT})
    set(_vm_target_scenarios boot_smoke compassd_sim_lcm iio_polled_mag3110)
  else()
    message(STATUS "kernel: no VM scenarios for ${CMAKE_SYSTEM_PROCESSOR} "
                   "(the native build and arm64 have them)")
    return()
  endif()
endif()

# compassd_add_vm_test(SCENARIO [BINARIES target...] [FILES dest=src...]
#                      [LABELS label...])
# Registers test kernel.SCENARIO for scenarios/SCENARIO.sh with CTest label
# LABELS (default "kernel"); every BINARIES
# target is packed as /usr/bin/<target>. The CTest timeout is the scenario's
# own "# timeout:" plus a margin for building the initramfs (and, once per
# build tree, gpio-sim.ko and the unpacked vmlinux).
function(compassd_add_vm_test scenario)
  cmake_parse_arguments(ARG "" "DISABLED_REASON" "BINARIES;FILES;LABELS" ${ARGN})
  if(_vm_target_args AND NOT scenario IN_LIST _vm_target_scenarios)
    return()
  endif()
  if(NOT ARG_LABELS)
    set(ARG_LABELS kernel)
  endif()
  set(script ${CMAKE_CURRENT_SOURCE_DIR}/scenarios/${scenario}.sh)
  file(STRINGS ${script} timeout_line REGEX "^# timeout: *[0-9]+")
  string(REGEX MATCH "[0-9]+" vm_timeout "${timeout_line}")
  if(NOT vm_timeout)
    set(vm_timeout 120)
  endif()
  if(_vm_target_args)
    math(EXPR vm_timeout "${vm_timeout} * 2")  # vm_harness.py's arm64 timeout_factor
  endif()
  math(EXPR ctest_timeout "${vm_timeout} + 120")
  set(args)
  foreach(target ${ARG_BINARIES})
    list(APPEND args --binary ${target}=$<TARGET_FILE:${target}>)
  endforeach()
  foreach(file ${ARG_FILES})
    list(APPEND args --file ${file})
  endforeach()
  add_test(NAME kernel.${scenario}
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/vm_harness.py
                   --scenario ${script}
                   --kernel-cache ${COMPASSD_KERNEL_CACHE}
                   --work-dir ${CMAKE_CURRENT_BINARY_DIR}/vm
                   --shared-dir ${CMAKE_SOURCE_DIR}/../shared
                   ${_vm_target_args} ${args})
  set_tests_properties(kernel.${scenario} PROPERTIES
    LABELS "${ARG_LABELS}" TIMEOUT ${ctest_timeout} SKIP_RETURN_CODE 77
    # One VM at a time: the scenarios' timing (data-ready edges, sample
    # rates) is set for a VM whose TCG thread has a host core to itself.
    RESOURCE_LOCK compassd_vm)
  if(ARG_DISABLED_REASON)
    # Listed by ctest as "Not Run (Disabled)"; the reason is printed here.
    set_tests_properties(kernel.${scenario} PROPERTIES DISABLED TRUE)
    message(STATUS "kernel: kernel.${scenario} disabled: ${ARG_DISABLED_REASON}")
  endif()
endfunction()

# Infrastructure: no compassd needed.
compassd_add_vm_test(boot_smoke)
compassd_add_vm_test(iio_driver_probe)
compassd_add_vm_test(gpio_sim_edge)
compassd_add_vm_test(iio_buffered_probe)
compassd_add_vm_test(iio_motion_readback)
# The harness itself: a guest kernel panic is a failure that names the panic.
# The scenario panics on purpose; the test passes only on the harness's
# "NO VERDICT" line (exit 1) quoting it, never on a PASS.
compassd_add_vm_test(harness_kernel_panic)
if(TEST kernel.harness_kernel_panic)
set_tests_properties(kernel.harness_kernel_panic PROPERTIES
  PASS_REGULAR_EXPRESSION
    "harness_kernel_panic: NO VERDICT the guest kernel died: Kernel panic - not syncing: sysrq triggered crash")
endif()

# Scenarios that run compassd inside the VM and read what it publishes with
# compassctl. They need a compassd that publishes over LCM and, for the
# hardware scenarios, one linked with the hardware sources (compassd_hardware);
# a tree in which the daemon is not wired that far yet gets them reported at
# configure time, not registered.
# _compassd_vm_links(TARGET OUT): every library TARGET links, transitively.
function(_compassd_vm_links target out)
  set(seen ${${out}})
  get_target_property(libs ${target} LINK_LIBRARIES)
  if(libs)
    foreach(lib ${libs})
      if(TARGET ${lib} AND NOT lib IN_LIST seen)
        list(APPEND seen ${lib})
        _compassd_vm_links(${lib} seen)
      endif()
    endforeach()
  endif()
  set(${out} ${seen} PARENT_SCOPE)
endfunction()

set(_vm_missing "")
set(_vm_hw_missing "")
if(NOT TARGET compassd OR NOT TARGET compassctl OR NOT TARGET compassd_daemon)
  set(_vm_missing "the compassd, compassd_daemon and compassctl targets")
else()
  get_target_property(_daemon_defs compassd_daemon COMPILE_DEFINITIONS)
  set(_links "")
  _compassd_vm_links(compassd _links)
  if(NOT "${_daemon_defs}" MATCHES "COMPASSD_HAVE_LCM")
    set(_vm_missing "a compassd built with LCM publishing (COMPASSD_HAVE_LCM)")
  endif()
  if(NOT "${_links}" MATCHES "compassd_hardware")
    set(_vm_hw_missing "a compassd linked with compassd_hardware")
  endif()
endif()
if(_vm_missing)
  message(STATUS "kernel: compassd VM scenarios not registered: need ${_vm_missing}")
else()
  compassd_add_vm_test(compassd_sim_lcm BINARIES compassd compassctl)
  if(_vm_hw_missing)
    message(STATUS "kernel: hardware VM scenarios not registered: need ${_vm_hw_missing}")
  else()
    # iio_polled_hmc5883l: Linux's hmc5843 driver reports in_magn_scale 100x
    # smaller than the datasheet's gauss per count (0.000009174 at 1090 LSB/G);
    # compassd's IIO source corrects it (kIioMagnScaleQuirks, iio_source.h).
    foreach(scenario iio_polled_mag3110 iio_polled_hmc5883l iio_broad_mag3110
                     iio_buffered_mag3110 i2c_raw_qmc5883l gpio_data_ready iio_rebind)
      compassd_add_vm_test(${scenario} BINARIES compassd compassctl vm_i2c_player)
    endforeach()
    # Benchmark (CPU numbers reported, not asserted), label kernel-bench.
    # `ctest -L` takes a regex and "kernel" matches "kernel-bench", so it is
    # registered only on request, keeping it out of CI's `ctest -L kernel`:
    #   cmake -DCOMPASSD_KERNEL_BENCH=ON ... && ctest -L kernel-bench
    option(COMPASSD_KERNEL_BENCH "Register the kernel-bench VM scenarios" OFF)
    if(COMPASSD_KERNEL_BENCH)
      compassd_add_vm_test(iio_cpu_polled_vs_buffered
                           BINARIES compassd compassctl vm_i2c_player LABELS kernel-bench)
    endif()
  endif()
endif()
