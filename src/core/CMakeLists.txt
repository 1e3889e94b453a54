# compassd_core: calibration + heading math. Eigen only: no I/O, no OS calls
# beyond the thread CPU clock used for cost accounting.
add_library(compassd_core
  calibration.cc            # ToString/Parse of the shared enums
  calibration_checks.cc     # ValidateCalibrationSnapshot (internal)
  rls_calibrator.cc
  buffered_calibrator.cc
  buffered_ellipsoid_calibrator.cc  # the buffered mode's ellipsoid fit ([calibration.soft_iron])
  calibrator_options.cc     # CalibratorOptions::Validate, MakeCalibrator
  soft_iron_estimator.cc    # SoftIronEstimator: binned samples, ellipsoid fit, adoption tests
  soft_iron_calibrator.cc   # SoftIronCalibrator: the soft-iron stage around a sphere calibrator
  soft_iron_status.cc       # SoftIronStatusOf: W's source, coverage, deviation (telemetry)
  heading_solver.cc
  heading_filter.cc         # HeadingFilter: Kalman smoothing of the heading
  vertical_field_monitor.cc # VerticalFieldMonitor: a field change while the tilt holds
  inclination_monitor.cc    # InclinationMonitor: the calibrated field's dip against the model's
)
target_include_directories(compassd_core PUBLIC
  $<BUILD_INTERFACE:${COMPASSD_INCLUDE_DIR}>)
# Internal headers (core/calibration_checks.h) are included as "core/...".
target_include_directories(compassd_core PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(compassd_core PUBLIC Eigen3::Eigen)
