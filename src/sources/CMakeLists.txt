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
