# compassd_sim: the simulated device (trajectories, Earth field, magnets,
# sensor noise). Eigen only; no I/O.
add_library(compassd_sim
  sim_types.cc            # SimDeviceOptions::Validate
  sensor_model.cc         # truth → sensor readings
  trajectory.cc           # smooth pose curves shared by both generators
  scenario_simulator.cc   # finite scenarios
  handheld_simulator.cc   # endless phone-like stream
)
target_include_directories(compassd_sim PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src>)
target_link_libraries(compassd_sim PUBLIC compassd_core Eigen3::Eigen)
