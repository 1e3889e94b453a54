# Command-line tools installed beside the daemon.
# compass-replay and compass-sim: see src/tools/compass_replay.cc, compass_sim.cc.
# compass-bench: see src/tools/compass_bench.cc.
# (Owners add their add_executable() calls below.)

# --- compass-replay, compass-sim (owner: sim) ---
if("io" IN_LIST COMPASSD_MODULES AND "sim" IN_LIST COMPASSD_MODULES)
  add_executable(compass-replay compass_replay.cc)
  target_link_libraries(compass-replay PRIVATE compassd_core compassd_io)
  # LCM logs as input (src/io/lcm_log_reader.h).
  if("lcm" IN_LIST COMPASSD_MODULES)
    target_link_libraries(compass-replay PRIVATE compassd_io_lcmlog)
    target_compile_definitions(compass-replay PRIVATE COMPASSD_REPLAY_HAS_LCMLOG=1)
  endif()
  # --config reads the daemon's TOML file when the config module is built.
  if(TARGET compassd_config)
    target_link_libraries(compass-replay PRIVATE compassd_config)
    target_compile_definitions(compass-replay PRIVATE COMPASSD_REPLAY_HAS_CONFIG=1)
  endif()
  add_executable(compass-sim compass_sim.cc)
  target_link_libraries(compass-sim PRIVATE compassd_sim compassd_io)
  install(TARGETS compass-replay compass-sim RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
          COMPONENT tools)
endif()

# --- the plotting layer (plot/plot.h) and compass-report (owner: lcmlog) ---
# Debian ships OpenCVConfig.cmake only in the big libopencv-dev meta
# package; the component packages (libopencv-{core,imgproc,imgcodecs}-dev)
# have the headers and libraries, so fall back to finding those directly.
find_package(OpenCV QUIET COMPONENTS core imgproc imgcodecs)
if(OpenCV_FOUND)
  set(COMPASSD_OPENCV_LIBRARIES opencv_core opencv_imgproc opencv_imgcodecs)
  set(COMPASSD_OPENCV_INCLUDE ${OpenCV_INCLUDE_DIRS})
else()
  find_path(COMPASSD_OPENCV_INCLUDE opencv2/core.hpp PATH_SUFFIXES opencv4)
  set(COMPASSD_OPENCV_LIBRARIES)
  foreach(_component core imgproc imgcodecs)
    find_library(_compassd_opencv_${_component} opencv_${_component})
    if(_compassd_opencv_${_component})
      list(APPEND COMPASSD_OPENCV_LIBRARIES ${_compassd_opencv_${_component}})
    endif()
  endforeach()
endif()
list(LENGTH COMPASSD_OPENCV_LIBRARIES _compassd_opencv_count)
if(COMPASSD_OPENCV_INCLUDE AND _compassd_opencv_count EQUAL 3)
  add_library(compassd_plot plot/plot.cc)
  target_include_directories(compassd_plot PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src>)
  target_include_directories(compassd_plot SYSTEM PUBLIC ${COMPASSD_OPENCV_INCLUDE})
  target_link_libraries(compassd_plot PUBLIC ${COMPASSD_OPENCV_LIBRARIES})
  if("lcm" IN_LIST COMPASSD_MODULES AND "io" IN_LIST COMPASSD_MODULES)
    add_executable(compass-report compass_report.cc)
    target_link_libraries(compass-report PRIVATE compassd_plot compassd_io_lcmlog compassd_core)
    install(TARGETS compass-report RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  endif()
else()
  message(STATUS "compassd tools: OpenCV (core, imgproc, imgcodecs) not found: no plots, "
                 "no compass-report, no compass-bench (Debian: libopencv-imgcodecs-dev)")
endif()

# --- compass-bench (owner: calib) ---
if(TARGET compassd_plot AND COMPASSD_BUILD_BENCHMARKS AND "sim" IN_LIST COMPASSD_MODULES AND "io" IN_LIST COMPASSD_MODULES)
  add_executable(compass-bench compass_bench.cc)
  target_link_libraries(compass-bench PRIVATE compassd_core compassd_sim compassd_io
                        compassd_plot)
  # --config reads the daemon's TOML file when the config module is built.
  if(TARGET compassd_config)
    target_link_libraries(compass-bench PRIVATE compassd_config)
    target_compile_definitions(compass-bench PRIVATE COMPASSD_BENCH_HAS_CONFIG=1)
  endif()
  # Default --broad-dir: the shared data next to the source tree at build
  # time; an installed copy can be pointed elsewhere with --broad-dir.
  target_compile_definitions(compass-bench PRIVATE
    COMPASSD_BROAD_DIR="${PROJECT_SOURCE_DIR}/../shared/data/broad")
  install(TARGETS compass-bench RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT tools)
endif()
