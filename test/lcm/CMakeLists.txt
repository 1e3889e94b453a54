# Unit tests of compassd_lcm (no network: the file:// and memq:// LCM
# providers, and bytes fed straight to the command validator; lcm_sockets_test
# uses loopback UDP sockets, and a udpm:// handle when the host has a
# multicast route, skipping that case otherwise).
compassd_add_test(lcm_messages_test SOURCES lcm_messages_test.cc LIBS compassd_lcm)
compassd_add_test(lcm_rate_limiter_test SOURCES rate_limiter_test.cc LIBS compassd_lcm)
compassd_add_test(lcm_command_listener_test SOURCES command_listener_test.cc LIBS compassd_lcm)
compassd_add_test(lcm_publisher_test SOURCES lcm_publisher_test.cc LIBS compassd_lcm)
compassd_add_test(lcm_sockets_test SOURCES lcm_sockets_test.cc LIBS compassd_lcm)
# Bounded, seeded mutation fuzzing of the command validation (test/fuzz_mutator.h).
compassd_add_test(lcm_command_listener_fuzz_test SOURCES command_listener_fuzz_test.cc
                  LIBS compassd_lcm)
target_include_directories(lcm_command_listener_fuzz_test PRIVATE ${PROJECT_SOURCE_DIR}/test)
# The reference MAC (libsodium's one-shot HMAC) of the fuzz test's oracle.
target_link_libraries(lcm_command_listener_fuzz_test PRIVATE PkgConfig::COMPASSD_SODIUM)

# ---- LCM over real UDP multicast, in a network namespace (label integration:
# needs root and iproute2, like the daemon tests; no daemon involved) --------
# lcm_udpm_peer: a stand-in daemon (LcmPublisher + CommandListener behind the
# daemon's SpscQueue hand-off), also the publish-latency benchmark.
add_executable(lcm_udpm_peer lcm_udpm_peer.cc)
target_link_libraries(lcm_udpm_peer PRIVATE compassd_lcm)

find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  execute_process(COMMAND ${Python3_EXECUTABLE} -c "import lcm"
                  RESULT_VARIABLE _python_lcm_missing OUTPUT_QUIET ERROR_QUIET)
  if(_python_lcm_missing)
    message(WARNING "compassd LCM tests: ${Python3_EXECUTABLE} cannot import 'lcm' "
                    "(pip install lcm); the LCM transport tests will fail")
  endif()
  set(COMPASSD_LCM_TEST_PYTHONPATH
      "${COMPASSD_LCM_PYTHON_DIR}:${CMAKE_CURRENT_SOURCE_DIR}/python" CACHE INTERNAL "")
  add_test(NAME lcm_udpm_transport
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/python/lcm_udpm_transport_test.py
                   $<TARGET_FILE:lcm_udpm_peer> $<TARGET_FILE:compassctl>)
  set_tests_properties(lcm_udpm_transport PROPERTIES
    LABELS integration TIMEOUT 120
    ENVIRONMENT "PYTHONPATH=${COMPASSD_LCM_TEST_PYTHONPATH}")
endif()

# ---- compass-spy: lcm-spy decodes our types (fingerprints; real lcm-spy
# window under Xvfb, label integration) --------------------------------------
if(TARGET compassd_lcmtypes_jar AND Python3_Interpreter_FOUND)
  find_program(COMPASSD_XVFB_RUN xvfb-run)
  if(NOT COMPASSD_XVFB_RUN)
    message(STATUS "compassd LCM tests: no xvfb-run (apt-get install xvfb xauth): "
                   "lcm_compass_spy will fail")
    set(COMPASSD_XVFB_RUN "")
  endif()
  set(_probe_classes ${CMAKE_CURRENT_BINARY_DIR}/spy-probe-classes)
  add_custom_command(
    OUTPUT ${_probe_classes}/compassd/spy/SpyProbe.class
    COMMAND ${Java_JAVAC_EXECUTABLE} -nowarn -cp ${COMPASSD_LCM_JAR}:${COMPASSD_LCMTYPES_JAR}
            -d ${_probe_classes} ${CMAKE_CURRENT_SOURCE_DIR}/java/SpyProbe.java
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/java/SpyProbe.java compassd_lcmtypes_jar
    COMMENT "javac SpyProbe (lcm-spy test probe)"
    VERBATIM)
  add_custom_target(lcm_spy_probe ALL DEPENDS ${_probe_classes}/compassd/spy/SpyProbe.class)
  add_test(NAME lcm_compass_spy
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/python/compass_spy_test.py
                   ${CMAKE_BINARY_DIR}/src/lcm/compass-spy $<TARGET_FILE:lcm_udpm_peer>
                   ${_probe_classes} ${COMPASSD_XVFB_RUN})
  set_tests_properties(lcm_compass_spy PROPERTIES
    LABELS integration TIMEOUT 120
    ENVIRONMENT "PYTHONPATH=${COMPASSD_LCM_TEST_PYTHONPATH}")
endif()
