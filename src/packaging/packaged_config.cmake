# compassd — the installed /etc/compassd/compassd.toml: config/compassd.toml
# (every key with its default and its comment) with one change, [sensor]
# source = "iio" instead of "sim", and a comment saying so. Sets
# COMPASSD_PACKAGED_CONFIG to the generated file. Rerun by CMake whenever
# config/compassd.toml changes; a change of the demo file's `source` line
# that this no longer recognises stops the configure step (so the package
# can never ship the simulator by accident).
set(_compassd_demo_config ${PROJECT_SOURCE_DIR}/config/compassd.toml)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${_compassd_demo_config})
file(READ ${_compassd_demo_config} _compassd_config_text)
set(_compassd_sim_line_regex "\n\\[sensor\\]\nsource = \"sim\"( *)#")
if(NOT _compassd_config_text MATCHES "${_compassd_sim_line_regex}")
  message(FATAL_ERROR "src/packaging/packaged_config.cmake: config/compassd.toml no longer has "
                      "the line 'source = \"sim\"  # ...' right after '[sensor]'; update the "
                      "replacement here so the installed config selects \"iio\"")
endif()
string(REGEX REPLACE "${_compassd_sim_line_regex}"
       "\n[sensor]\n# Installed default: the first IIO magnetometer and accelerometer the kernel\n# offers ([sensor.iio] below). Until one appears compassd runs with the\n# heading invalid and says so in the journal (journalctl -u compassd). The\n# source tree's config/compassd.toml selects \"sim\" instead, for trying\n# compassd without hardware.\nsource = \"iio\"\\1#"
       _compassd_config_text "${_compassd_config_text}")
set(COMPASSD_PACKAGED_CONFIG ${PROJECT_BINARY_DIR}/packaging/compassd.toml)
file(WRITE ${COMPASSD_PACKAGED_CONFIG}.tmp "${_compassd_config_text}")
configure_file(${COMPASSD_PACKAGED_CONFIG}.tmp ${COMPASSD_PACKAGED_CONFIG} COPYONLY)
