# libFuzzer harnesses (README.md here), built with -DCOMPASSD_FUZZ=ON and
# clang in their own build directory; `cmake --build B --target
# compassd_fuzzers` builds them all. One per parser of untrusted input.
add_custom_target(compassd_fuzzers)

# compassd_add_fuzzer(NAME SOURCES a.cc LIBS lib1 ...)
function(compassd_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
                                             ${PROJECT_SOURCE_DIR}/src)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  add_dependencies(compassd_fuzzers ${name})
endfunction()

if(TARGET compassd_config)
  compassd_add_fuzzer(config_fuzzer SOURCES config_fuzzer.cc LIBS compassd_config)
endif()
if(TARGET compassd_io)
  compassd_add_fuzzer(replay_csv_fuzzer SOURCES replay_csv_fuzzer.cc LIBS compassd_io)
endif()
if(TARGET compassd_core AND "daemon" IN_LIST COMPASSD_MODULES)
  # The state file parser alone (not the whole daemon library).
  compassd_add_fuzzer(state_file_fuzzer
    SOURCES state_file_fuzzer.cc ${PROJECT_SOURCE_DIR}/src/daemon/persistence.cc
            ${PROJECT_SOURCE_DIR}/src/daemon/crc32.cc
    LIBS compassd_core)
endif()
if(TARGET compassd_lcm)
  compassd_add_fuzzer(command_fuzzer SOURCES command_fuzzer.cc LIBS compassd_lcm)
endif()
if(TARGET compassd_hardware_iio)
  compassd_add_fuzzer(iio_fuzzer SOURCES iio_fuzzer.cc LIBS compassd_hardware_iio)
endif()
if(TARGET compassd_geomag)
  compassd_add_fuzzer(wmm_cof_fuzzer SOURCES wmm_cof_fuzzer.cc LIBS compassd_geomag)
endif()
if(TARGET compassd_io_lcmlog)
  compassd_add_fuzzer(lcm_log_fuzzer SOURCES lcm_log_fuzzer.cc LIBS compassd_io_lcmlog)
  # Its seed corpus is written in the build (.ci/fuzz runs it): LCM logs
  # follow the message types, so they are not committed as binary files.
  add_executable(lcm_log_seeds lcm_log_seeds.cc)
  target_link_libraries(lcm_log_seeds PRIVATE compassd_io_lcmlog)
  target_include_directories(lcm_log_seeds PRIVATE ${PROJECT_SOURCE_DIR}/test)
  add_dependencies(compassd_fuzzers lcm_log_seeds)
endif()
