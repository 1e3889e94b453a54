compassd_add_test(sources_test SOURCES sources_test.cc LIBS compassd_sources)
# Replay of LCM logs (io/lcm_log_reader.h) when the lcm module is built.
if(TARGET compassd_io_lcmlog)
  target_link_libraries(sources_test PRIVATE compassd_io_lcmlog)
  target_include_directories(sources_test PRIVATE ${PROJECT_SOURCE_DIR}/test/io)
  target_compile_definitions(sources_test PRIVATE COMPASSD_SOURCES_TEST_LCMLOG=1)
endif()
