# Tests of the command-line tools: the built binaries are run through CTest.
if(TARGET compass-replay AND TARGET compass-sim)
  compassd_add_test(tools_test SOURCES tools_test.cc LIBS compassd_io)
  target_compile_definitions(tools_test PRIVATE
    COMPASS_REPLAY="$<TARGET_FILE:compass-replay>"
    COMPASS_SIM="$<TARGET_FILE:compass-sim>")
  add_dependencies(tools_test compass-replay compass-sim)
  # compass-replay reads --config only when the config module is built.
  if(TARGET compassd_config)
    target_compile_definitions(tools_test PRIVATE COMPASSD_TOOLS_HAVE_CONFIG=1)
  endif()
endif()

# The plotting layer and compass-report (owner: lcmlog).
if(TARGET compassd_plot)
  compassd_add_test(plot_test SOURCES plot_test.cc LIBS compassd_plot)
endif()
if(TARGET compass-report)
  compassd_add_test(compass_report_test SOURCES compass_report_test.cc
                    LIBS compassd_lcmtypes compassd_plot)
  target_include_directories(compass_report_test PRIVATE ${PROJECT_SOURCE_DIR}/test/io)
  target_compile_definitions(compass_report_test PRIVATE
    COMPASS_REPORT="$<TARGET_FILE:compass-report>")
  add_dependencies(compass_report_test compass-report)
endif()
# compass-bench's figures: every one is written into an --out-dir it creates
# and keeps the layout rules (COMPASSD_PLOT_CHECK=1).
if(TARGET compass-bench)
  add_test(NAME compass_bench_figures
           COMMAND sh -c "rm -rf \"$1\" && \"$0\" --quick --seeds 1 --out-dir \"$1/new/dir\" >/dev/null 2>\"$1.err\"; if grep '^plot ' \"$1.err\"; then exit 1; fi; for f in fig6_motion_a fig7_motion_b fig8_cpu_cost broad_03; do test -s \"$1/new/dir/$f.png\" || { echo \"missing $f.png\"; exit 1; }; done"
                   $<TARGET_FILE:compass-bench> ${CMAKE_CURRENT_BINARY_DIR}/bench_figures)
  set_tests_properties(compass_bench_figures PROPERTIES
    TIMEOUT 300 ENVIRONMENT "COMPASSD_PLOT_CHECK=1")
endif()
