# Google Benchmark binaries (built with COMPASSD_BUILD_BENCHMARKS; not run by
# ctest — their numbers are reported, never asserted).
find_package(benchmark REQUIRED)
# (Owners add their add_executable() calls below.)

# --- calibrators (owner: calib) ---
add_executable(calibrator_benchmark calibrator_benchmark.cc)
target_link_libraries(calibrator_benchmark PRIVATE compassd_core benchmark::benchmark)

# --- IIO read cost (owner: iio) ---
if(TARGET compassd_hardware_iio)
  add_executable(iio_read_benchmark iio_read_benchmark.cc)
  target_link_libraries(iio_read_benchmark PRIVATE compassd_hardware_iio benchmark::benchmark)
endif()

# --- raw I²C read cost (owner: i2c) ---
if(TARGET compassd_hardware_fake)
  add_executable(i2c_read_benchmark i2c_read_benchmark.cc)
  target_link_libraries(i2c_read_benchmark PRIVATE compassd_hardware_fake benchmark::benchmark)
endif()

# --- the realtime loop's work per cycle (owner: daemon) ---
if(TARGET compassd_daemon AND TARGET compassd_sources)
  add_executable(realtime_loop_benchmark realtime_loop_benchmark.cc)
  target_link_libraries(realtime_loop_benchmark PRIVATE compassd_daemon compassd_sources
                        benchmark::benchmark)
endif()

# --- the platform's floor under the daemon's CPU figure (owner: daemon) ---
# Plain executable (no Google Benchmark): a 100 Hz timer loop, optionally
# with one LCM-sized multicast send per cycle; daemon_footprint.py runs it.
add_executable(loop_floor loop_floor.cc)

# --- the command listener's verification cost per command (owner: auth) ---
if(TARGET compassd_lcm)
  add_executable(command_auth_benchmark command_auth_benchmark.cc)
  target_link_libraries(command_auth_benchmark PRIVATE compassd_lcm benchmark::benchmark)
endif()
