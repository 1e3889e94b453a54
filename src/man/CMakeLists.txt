# compassd — the man pages. compassd(8), compassctl(1), compass-spy(1),
# compass-replay(1), compass-sim(1), compass-bench(1) are written by hand
# (*.in, @VERSION@ substituted); compassd.toml(5) is generated at build time
# by gen_config_man.py from the schema (src/config/config_schema.cc) and
# the shipped config (defaults and comments), read as text: no program built
# for the host, so cross builds make the same page. Added by the top-level
# CMakeLists.txt after src/ (it looks at which tools were built).
#
# Installed twice over: plainly under share/man by `cmake --install`
# (component "man"), and gzip'ed (-9n, as Debian wants) into the Debian
# packages' components (EXCLUDE_FROM_ALL: only the packages get them).
find_package(Python3 COMPONENTS Interpreter REQUIRED)
find_program(COMPASSD_MAN_GZIP gzip REQUIRED)

set(_man_dir ${CMAKE_CURRENT_BINARY_DIR})
set(COMPASSD_MAN_PAGES "" CACHE INTERNAL "Built man pages (for test/man)")
set(_pages "")
# page|section|component
set(_hand_written
    "compassd|8|daemon" "compassctl|1|daemon" "compass-replay|1|tools" "compass-sim|1|tools")
if(TARGET compass-bench)
  list(APPEND _hand_written "compass-bench|1|tools")
endif()
if(COMPASSD_LCMTYPES_JAR)
  list(APPEND _hand_written "compass-spy|1|tools")
endif()
set(VERSION ${PROJECT_VERSION})
foreach(_entry ${_hand_written})
  string(REPLACE "|" ";" _e "${_entry}")
  list(GET _e 0 _name)
  list(GET _e 1 _section)
  list(GET _e 2 _component)
  configure_file(${_name}.${_section}.in ${_man_dir}/${_name}.${_section} @ONLY)
  list(APPEND _pages "${_name}.${_section}|${_section}|${_component}")
endforeach()

add_custom_command(
  OUTPUT ${_man_dir}/compassd.toml.5
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/gen_config_man.py
          ${PROJECT_SOURCE_DIR}/src/config/config_schema.cc
          ${PROJECT_SOURCE_DIR}/config/compassd.toml
          ${CMAKE_CURRENT_SOURCE_DIR}/compassd.toml.5.head
          ${CMAKE_CURRENT_SOURCE_DIR}/compassd.toml.5.tail
          ${PROJECT_VERSION} ${_man_dir}/compassd.toml.5
  DEPENDS gen_config_man.py compassd.toml.5.head compassd.toml.5.tail
          ${PROJECT_SOURCE_DIR}/src/config/config_schema.cc
          ${PROJECT_SOURCE_DIR}/src/config/config.h
          ${PROJECT_SOURCE_DIR}/config/compassd.toml
  COMMENT "compassd.toml(5) from the config schema"
  VERBATIM)
list(APPEND _pages "compassd.toml.5|5|daemon")

set(_outputs ${_man_dir}/compassd.toml.5)
set(_built "")
foreach(_entry ${_pages})
  string(REPLACE "|" ";" _e "${_entry}")
  list(GET _e 0 _file)
  list(GET _e 1 _section)
  list(GET _e 2 _component)
  add_custom_command(
    OUTPUT ${_man_dir}/gz/${_file}.gz
    COMMAND ${CMAKE_COMMAND} -E make_directory ${_man_dir}/gz
    COMMAND ${CMAKE_COMMAND} -E copy ${_man_dir}/${_file} ${_man_dir}/gz/${_file}
    COMMAND ${COMPASSD_MAN_GZIP} -9nf ${_man_dir}/gz/${_file}
    DEPENDS ${_man_dir}/${_file}
    VERBATIM)
  list(APPEND _outputs ${_man_dir}/gz/${_file}.gz)
  list(APPEND _built ${_man_dir}/${_file})
  install(FILES ${_man_dir}/${_file} DESTINATION ${CMAKE_INSTALL_MANDIR}/man${_section}
          COMPONENT man)
  install(FILES ${_man_dir}/gz/${_file}.gz DESTINATION ${CMAKE_INSTALL_MANDIR}/man${_section}
          COMPONENT ${_component} EXCLUDE_FROM_ALL)
endforeach()
add_custom_target(compassd_man ALL DEPENDS ${_outputs})
set(COMPASSD_MAN_PAGES "${_built}" CACHE INTERNAL "Built man pages (for test/man)")
