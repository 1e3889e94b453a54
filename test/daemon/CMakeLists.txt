# Unit tests of the daemon module (no real daemon process: see test/integration).
compassd_add_test(daemon_spsc_queue_test SOURCES spsc_queue_test.cc LIBS compassd_daemon)
compassd_add_test(daemon_persistence_test SOURCES persistence_test.cc
                  LIBS compassd_daemon compassd_sim)
compassd_add_test(daemon_realtime_loop_test SOURCES realtime_loop_test.cc
                  LIBS compassd_daemon compassd_sources compassd_sim compassd_counting_allocator)
if(TARGET compassd_lcm)
  # The loop with the real LCM heading sink (daemon/lcm_sink.h).
  target_compile_definitions(daemon_realtime_loop_test PRIVATE COMPASSD_HAVE_LCM=1)
endif()
# The soft-iron stage's fits on the daemon's thread: the inline numbers, no allocation.
compassd_add_test(daemon_soft_iron_fit_thread_test SOURCES soft_iron_fit_thread_test.cc
                  LIBS compassd_daemon compassd_counting_allocator)
compassd_add_test(daemon_watch_printer_test SOURCES watch_printer_test.cc LIBS compassd_daemon)
compassd_add_test(daemon_wakeup_test SOURCES wakeup_test.cc LIBS compassd_daemon)

# The systemd unit, checked by systemd-analyze (verify + security exposure),
# and its sysusers.d file and udev rules (systemd-sysusers --root).
add_test(NAME daemon_systemd_unit
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/systemd_unit_test.sh
                 ${PROJECT_BINARY_DIR}/src/daemon/compassd.service $<TARGET_FILE:compassd>
                 ${PROJECT_SOURCE_DIR}/systemd)
set_tests_properties(daemon_systemd_unit PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 60)
# The state file loader against hostile files (the fuzzing itself: test/fuzz).
compassd_add_test(daemon_persistence_robustness_test SOURCES persistence_robustness_test.cc
                  LIBS compassd_daemon compassd_sim)
