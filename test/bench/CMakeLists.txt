# Google Benchmark binaries (built with COMPASSD_BUILD_BENCHMARKS; not run by
# ctest — their numbers are reported, never asserted).
find_package(benchmark REQUIRED)
# (Owners add their add_executable() calls below.)

# --- calibrators (owner: calib) ---
add_executable(calibrator_benchmark calibrator_benchmark.cc)
target_link_libraries(calibrator_benchmark PRIVATE compassd_core benchmark::benchmark)
