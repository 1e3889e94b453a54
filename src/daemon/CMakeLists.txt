# compassd (the executable) and compassd_daemon (everything but main, so the
# tests can drive the loop and the persistence code directly).
#   spsc_queue.h, latency_histogram.h   lock-free hand-off, jitter histogram
#   realtime_loop.*                     the realtime loop
#   persistence.*, crc32.*              the calibration state file
#   sd_notify.*, log.*                  systemd notification, log lines
#   daemon.*                            threads, signals, reload, shutdown
#   watch_printer.*                     --watch: live heading lines on stdout
#   wakeup.h                            eventfd wake-ups for the idle threads
#   soft_iron_fit_thread.*              the soft-iron stage's fits, off the loop
add_library(compassd_daemon STATIC
  crc32.cc
  persistence.cc
  realtime_loop.cc
  sd_notify.cc
  log.cc
  daemon.cc
  watch_printer.cc
  soft_iron_fit_thread.cc
)
target_include_directories(compassd_daemon PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src>)
target_link_libraries(compassd_daemon PUBLIC compassd_core compassd_config compassd_sources
                      Threads::Threads)
if(TARGET compassd_lcm AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/lcm_sink.cc
   AND EXISTS ${PROJECT_SOURCE_DIR}/src/lcm/lcm_publisher.h)
  target_sources(compassd_daemon PRIVATE lcm_sink.cc)
  target_link_libraries(compassd_daemon PUBLIC compassd_lcm)
  target_compile_definitions(compassd_daemon PRIVATE COMPASSD_HAVE_LCM=1)
  message(STATUS "compassd: publishing over LCM")
else()
  message(STATUS "compassd: built without LCM (module lcm absent): telemetry not published")
endif()

add_executable(compassd main.cc)
target_link_libraries(compassd PRIVATE compassd_daemon)
target_compile_definitions(compassd PRIVATE
  COMPASSD_VERSION_STRING="${PROJECT_VERSION}"
  COMPASSD_DEFAULT_CONFIG="/etc/compassd/compassd.toml")
install(TARGETS compassd RUNTIME DESTINATION ${CMAKE_INSTALL_SBINDIR} COMPONENT daemon)

# The systemd unit, with the installed binary path substituted.
set(COMPASSD_INSTALLED_BINARY ${CMAKE_INSTALL_FULL_SBINDIR}/compassd)
set(COMPASSD_INSTALLED_CONFIG ${CMAKE_INSTALL_FULL_SYSCONFDIR}/compassd/compassd.toml)
configure_file(${PROJECT_SOURCE_DIR}/systemd/compassd.service
               ${CMAKE_CURRENT_BINARY_DIR}/compassd.service @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/compassd.service
        DESTINATION ${COMPASSD_SYSTEMD_UNIT_DIR} COMPONENT daemon)
# The groups the unit's SupplementaryGroups= names (sysusers.d reads only
# *.conf) and the udev rule giving them the sensor device nodes.
install(FILES ${PROJECT_SOURCE_DIR}/systemd/compassd.sysusers
        DESTINATION ${COMPASSD_SYSUSERS_DIR} RENAME compassd.conf COMPONENT daemon)
install(FILES ${PROJECT_SOURCE_DIR}/systemd/60-compassd.rules
        DESTINATION ${COMPASSD_UDEV_RULES_DIR} COMPONENT daemon)
