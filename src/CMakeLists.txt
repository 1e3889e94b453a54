# One directory per module, one job each:
#   core     calibration + heading math (Eigen only, no I/O)      compassd_core
#   geomag   World Magnetic Model: coefficients, field, declination compassd_geomag
#   io       CSV replay format reader/writer                      compassd_io
#   sim      simulated device (trajectories, field, noise)        compassd_sim
#   config   TOML config file: schema, validation, errors         compassd_config
#   lcm      LCM message types, encoding, publisher thread        compassd_lcm
#   sources  SensorSource interface, sim and replay sources       compassd_sources
#   hardware IIO, raw I²C, data-ready GPIO sources                compassd_hardware
#   daemon   realtime loop, persistence, process, the executable  compassd
#   tools    compass-replay, compass-sim, compass-bench
foreach(module ${COMPASSD_MODULES})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
