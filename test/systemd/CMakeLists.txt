# systemd VM suite (label "systemd"): Debian 12 booted with systemd as PID 1
# on a persistent ext4 disk, the compassd package installed in it with apt;
# see systemd_vm.py. Needs .ci/kernel-deps and .ci/systemd-vm-deps (the
# kernel and the mmdebstrap root file system in $COMPASSD_KERNEL_CACHE).
#   ctest --test-dir build -L systemd --output-on-failure

find_package(Python3 REQUIRED COMPONENTS Interpreter)

# Loads state files the daemon's way (the dm-log-writes crash-state replay).
add_executable(state_check state_check.cc)
target_link_libraries(state_check PRIVATE compassd_daemon)

# The suite: three boots of one disk (install, reload, watchdog | reboot,
# dm-log-writes recording of COMPASSD_SYSTEMD_LOGWRITES_SAVES saves and its
# replay, power cut | power-cut check, upgrade, purge). The package is the
# daemon package (compassd_*.deb) of the package test's Release build in
# <build>/deb (label package, run before this one in .ci/test), else
# cpack -G DEB of this tree; without a CPack configuration the test is
# skipped (77). Full count of the replay:
#   cmake -DCOMPASSD_SYSTEMD_LOGWRITES_SAVES=500 ... && ctest -L systemd
set(COMPASSD_SYSTEMD_LOGWRITES_SAVES 100 CACHE STRING
    "Saves the systemd VM suite records with dm-log-writes (the issue's full count: 500)")
# Scenarios failing for a known, reported reason (reported as KNOWN FAILURE;
# a pass fails the test, so the list cannot go stale). None now: the last
# one, lcm_command, was the unit's IP firewall (see compassd.service).
set(COMPASSD_SYSTEMD_KNOWN_FAILURES "" CACHE STRING
    "systemd VM suite scenarios expected to fail (;-list)")
set(_known_failures "")
foreach(name ${COMPASSD_SYSTEMD_KNOWN_FAILURES})
  list(APPEND _known_failures --known-failure ${name})
endforeach()
if(TARGET vm_i2c_player AND TARGET compassd AND TARGET compassctl)
  add_test(NAME systemd.suite
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/systemd_vm.py
                   --cpack-build-dir ${PROJECT_BINARY_DIR}
                   --player $<TARGET_FILE:vm_i2c_player>
                   --state-check $<TARGET_FILE:state_check>
                   --saves ${COMPASSD_SYSTEMD_LOGWRITES_SAVES}
                   ${_known_failures}
                   --kernel-cache ${COMPASSD_KERNEL_CACHE}
                   --work-dir ${CMAKE_CURRENT_BINARY_DIR}/vm/run)
  # The timeout grows with the saves recorded: the guest waits up to 4 s a
  # save (systemd_vm.py recording_cap_s) and the replay checks about 6
  # crash states a save (~0.1 s each, more under load). 100 saves: 1800 s,
  # the full count of 500: 4200 s. Measured (one run, host loaded): 777 s at
  # 101 saves; see README.md for the full count.
  math(EXPR _suite_timeout "1200 + 6 * ${COMPASSD_SYSTEMD_LOGWRITES_SAVES}")
  set_tests_properties(systemd.suite PROPERTIES
    LABELS systemd TIMEOUT ${_suite_timeout} SKIP_RETURN_CODE 77
    # One VM at a time (shared with the kernel suite).
    RESOURCE_LOCK compassd_vm)
else()
  message(STATUS "systemd: VM suite not registered: needs vm_i2c_player, compassd, compassctl")
endif()
