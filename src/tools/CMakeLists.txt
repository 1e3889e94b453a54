# Command-line tools installed beside the daemon.
# compass-replay and compass-sim: see src/tools/compass_replay.cc, compass_sim.cc.
# compass-bench: see src/tools/compass_bench.cc.
# (Owners add their add_executable() calls below.)

# --- compass-replay, compass-sim (owner: sim) ---
if("io" IN_LIST COMPASSD_MODULES AND "sim" IN_LIST COMPASSD_MODULES)
  add_executable(compass-replay compass_replay.cc)
  target_link_libraries(compass-replay PRIVATE compassd_core compassd_io)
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

# --- compass-bench (owner: calib) ---
if(COMPASSD_BUILD_BENCHMARKS AND "sim" IN_LIST COMPASSD_MODULES AND "io" IN_LIST COMPASSD_MODULES)
  # Debian ships OpenCVConfig.cmake only in the big libopencv-dev meta
  # package; the component packages (libopencv-{core,imgproc,imgcodecs}-dev)
  # have the headers and libraries, so fall back to finding those directly.
  find_package(OpenCV QUIET COMPONENTS core imgproc imgcodecs)
  if(OpenCV_FOUND)
    set(_compass_bench_opencv opencv_core opencv_imgproc opencv_imgcodecs)
    set(_compass_bench_opencv_include ${OpenCV_INCLUDE_DIRS})
  else()
    find_path(_compass_bench_opencv_include opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
    set(_compass_bench_opencv)
    foreach(_component core imgproc imgcodecs)
      find_library(_compass_bench_opencv_${_component} opencv_${_component} REQUIRED)
      list(APPEND _compass_bench_opencv ${_compass_bench_opencv_${_component}})
    endforeach()
  endif()
  add_executable(compass-bench compass_bench.cc)
  target_link_libraries(compass-bench PRIVATE compassd_core compassd_sim compassd_io
                        ${_compass_bench_opencv})
  target_include_directories(compass-bench SYSTEM PRIVATE ${_compass_bench_opencv_include})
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
