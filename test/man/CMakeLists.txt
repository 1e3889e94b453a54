# The man pages (src/man): each renders without a warning from man/groff
# (man --warnings, as lintian runs it), and compassd.toml(5) names every key
# of the compiled schema, in its table.
if(COMPASSD_MAN_PAGES)
  add_test(NAME man_pages_render
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/man_render_test.sh ${COMPASSD_MAN_PAGES})
  set_tests_properties(man_pages_render PROPERTIES LABELS man TIMEOUT 60)
endif()
if(TARGET compassd_config AND TARGET compassd_man)
  find_package(tomlplusplus 3 REQUIRED)
  compassd_add_test(config_man_test
    SOURCES config_man_test.cc
    LIBS compassd_config tomlplusplus::tomlplusplus
    LABELS man)
  add_dependencies(config_man_test compassd_man)
  target_compile_definitions(config_man_test PRIVATE
    COMPASSD_CONFIG_MAN_PAGE="${PROJECT_BINARY_DIR}/src/man/compassd.toml.5")
endif()
