# Integration tests: the real daemon (label "integration"; root: network
# namespaces). Each owner adds their lines in their own section.

# ---- lcm: compassd over real LCM UDP multicast in a network namespace,
# a Python client (PyPI lcm + lcm-gen types) checks it against a recording's
# truth; compassctl status/watch/reset/save/mode against it (owner: lcm) ----
if(TARGET compassd AND TARGET compassctl AND COMPASSD_LCM_TEST_PYTHONPATH)
  find_package(Python3 COMPONENTS Interpreter)
  add_test(NAME lcm_daemon_replay
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/lcm_daemon_replay_test.py
                   $<TARGET_FILE:compassd> $<TARGET_FILE:compassctl>
                   ${CMAKE_SOURCE_DIR}/../shared/data/broad/03_undisturbed_slow_rotation_C.csv)
  set_tests_properties(lcm_daemon_replay PROPERTIES
    LABELS integration TIMEOUT 300
    ENVIRONMENT "PYTHONPATH=${COMPASSD_LCM_TEST_PYTHONPATH}")
  # The soft-iron correction through the real daemon: a format-2 state file
  # with a learnt W restores and is published (calibration_t version 2),
  # printed (compassctl status, --watch), saved as format 3 with the mount,
  # and not applied under another mount (issue 10).
  add_test(NAME lcm_daemon_soft_iron
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/lcm_daemon_soft_iron_test.py
                   $<TARGET_FILE:compassd> $<TARGET_FILE:compassctl>)
  set_tests_properties(lcm_daemon_soft_iron PROPERTIES
    LABELS integration TIMEOUT 120
    ENVIRONMENT "PYTHONPATH=${COMPASSD_LCM_TEST_PYTHONPATH}")
endif()

# ---- daemon: the process (command line, config errors, restart with the
# saved calibration, SIGHUP), sd_notify/watchdog, kill -9 while saving
# (owner: daemon). Python 3 standard library only. ----
if(TARGET compassd)
  find_package(Python3 COMPONENTS Interpreter)
  foreach(_test daemon_lifecycle daemon_notify persistence_kill9 daemon_waits_for_sensor)
    add_test(NAME ${_test}
             COMMAND ${Python3_EXECUTABLE} -m unittest -v ${_test}_test
             WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
    set_tests_properties(${_test} PROPERTIES
      LABELS integration TIMEOUT 120
      ENVIRONMENT "COMPASSD_BINARY=$<TARGET_FILE:compassd>;COMPASSD_SHARED_DIR=${CMAKE_SOURCE_DIR}/../shared;PYTHONDONTWRITEBYTECODE=1")
  endforeach()
endif()

# ---- soak: the real daemon on the sim sensor at 500 Hz over udpm:// for
# COMPASSD_SOAK_SECONDS (default 60) of reloads, commands, garbage and a
# read-only state directory; RSS, fds, threads, watchdog, heading flow
# checked (network + mount namespace: root) ----
if(TARGET compassd AND TARGET compassctl AND COMPASSD_LCM_TEST_PYTHONPATH)
  find_package(Python3 COMPONENTS Interpreter)
  add_test(NAME daemon_soak
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/daemon_soak_test.py
                   $<TARGET_FILE:compassd> $<TARGET_FILE:compassctl>)
  set_tests_properties(daemon_soak PROPERTIES
    LABELS integration TIMEOUT 240
    ENVIRONMENT "PYTHONPATH=${COMPASSD_LCM_TEST_PYTHONPATH};PYTHONDONTWRITEBYTECODE=1")
endif()

# ---- lcmlog: lcm-logger records a running daemon (sim sensor, no state
# file); the log lost no raw sample (raw_t.sequence); compass-replay and the
# daemon's replay source read it back and equal the live run's offsets and
# headings within rounding; compass-report renders it (owner: lcmlog) ----
if(TARGET compassd AND TARGET compass-replay AND COMPASSD_LCM_TEST_PYTHONPATH)
  find_package(Python3 COMPONENTS Interpreter)
  set(_lcmlog_report "")
  if(TARGET compass-report)
    set(_lcmlog_report $<TARGET_FILE:compass-report>)
  endif()
  add_test(NAME lcm_log_roundtrip
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/lcm_log_roundtrip_test.py
                   $<TARGET_FILE:compassd> $<TARGET_FILE:compass-replay> ${_lcmlog_report})
  set_tests_properties(lcm_log_roundtrip PROPERTIES
    LABELS integration TIMEOUT 180
    ENVIRONMENT "PYTHONPATH=${COMPASSD_LCM_TEST_PYTHONPATH};PYTHONDONTWRITEBYTECODE=1")
endif()

# ---- auth: who may command (issue 14) — the real daemon in one network
# namespace, a Python LCM client and compassctl in another, joined by a veth
# pair (a "LAN"); unsigned / wrongly signed / replayed / stale / version-1
# commands refused and counted, signed ones accepted only under
# "authenticated" (root: network namespaces; setpriv for the unreadable key) ----
if(TARGET compassd AND TARGET compassctl AND COMPASSD_LCM_TEST_PYTHONPATH)
  find_package(Python3 COMPONENTS Interpreter)
  add_test(NAME command_auth
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/command_auth_test.py
                   $<TARGET_FILE:compassd> $<TARGET_FILE:compassctl>)
  set_tests_properties(command_auth PROPERTIES
    LABELS integration TIMEOUT 120
    ENVIRONMENT "PYTHONPATH=${COMPASSD_LCM_TEST_PYTHONPATH};PYTHONDONTWRITEBYTECODE=1")
endif()

# ---- wmm: true north from the World Magnetic Model at the daemon level:
# the sim sensor over udpm:// with declination_source = "wmm" at NOAA test
# value places and dates; heading_t/status_t/compassctl/--watch show the
# declination and its source; the inclination check agrees and contradicts;
# a 1970 clock (libfaketime) uses the model's epoch; the blackout zone
# (network namespace: root) ----
if(TARGET compassd AND TARGET compassctl AND COMPASSD_LCM_TEST_PYTHONPATH)
  find_package(Python3 COMPONENTS Interpreter)
  add_test(NAME daemon_wmm
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/daemon_wmm_test.py
                   $<TARGET_FILE:compassd> $<TARGET_FILE:compassctl>
                   ${PROJECT_SOURCE_DIR}/test/geomag/data/wmm2025_test_values.csv)
  set_tests_properties(daemon_wmm PROPERTIES
    LABELS integration TIMEOUT 300
    ENVIRONMENT "PYTHONPATH=${COMPASSD_LCM_TEST_PYTHONPATH};PYTHONDONTWRITEBYTECODE=1")
endif()
