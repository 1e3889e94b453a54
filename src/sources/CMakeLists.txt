# compassd_sources: the SensorSource interface (sensor_source.h), the sim and
# replay sources, and MakeSensorSource (which also builds the hardware
# sources when the hardware module is part of the build).
add_library(compassd_sources
  sim_source.cc       # [sensor] source = "sim" (compassd_sim's handheld stream)
  replay_source.cc    # [sensor] source = "replay" (compassd_io CSV)
  sensor_factory.cc   # MakeSensorSource
)
target_include_directories(compassd_sources PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src>)
target_link_libraries(compassd_sources PUBLIC compassd_core compassd_config compassd_sim
                      compassd_io Eigen3::Eigen)
# The hardware sources (iio, i2c) when that module is built. It is added
# after this one (module order), so test for it by name, not by target.
if("hardware" IN_LIST COMPASSD_MODULES AND
   EXISTS ${PROJECT_SOURCE_DIR}/src/hardware/CMakeLists.txt AND
   EXISTS ${PROJECT_SOURCE_DIR}/src/hardware/hardware_config.h AND
   EXISTS ${PROJECT_SOURCE_DIR}/src/hardware/iio_config.h)
  target_link_libraries(compassd_sources PUBLIC compassd_hardware)
  target_compile_definitions(compassd_sources PRIVATE COMPASSD_HAVE_HARDWARE=1)
endif()

# LCM logs as replay input when the lcm module is built (io/lcm_log_reader.h).
if("lcm" IN_LIST COMPASSD_MODULES)
  target_link_libraries(compassd_sources PUBLIC compassd_io_lcmlog)
  target_compile_definitions(compassd_sources PRIVATE COMPASSD_HAVE_LCMLOG=1)
endif()
