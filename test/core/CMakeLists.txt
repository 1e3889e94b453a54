# Unit tests of compassd_core, one file per piece.
# (Owners add their compassd_add_test() calls below.)

# --- calibrators (owner: calib) ---
compassd_add_test(calibration_test SOURCES calibration_test.cc LIBS compassd_core)
compassd_add_test(rls_calibrator_test SOURCES rls_calibrator_test.cc LIBS compassd_core)
compassd_add_test(buffered_calibrator_test SOURCES buffered_calibrator_test.cc LIBS compassd_core)
compassd_add_test(calibrator_allocation_test SOURCES calibrator_allocation_test.cc
                  LIBS compassd_core compassd_counting_allocator)

# --- heading solver (owner: sim) ---
compassd_add_test(heading_solver_test SOURCES heading_solver_test.cc LIBS compassd_core)
compassd_add_test(rls_broad_test SOURCES rls_broad_test.cc LIBS compassd_core)

# --- heading filter (owner: heading) ---
compassd_add_test(heading_filter_test SOURCES heading_filter_test.cc
                  LIBS compassd_core compassd_counting_allocator)

# --- vertical field check ---
compassd_add_test(vertical_field_monitor_test SOURCES vertical_field_monitor_test.cc
                  LIBS compassd_core compassd_counting_allocator)

# --- soft-iron stage (owner: softiron) ---
compassd_add_test(soft_iron_estimator_test SOURCES soft_iron_estimator_test.cc LIBS compassd_core)
# The stage's fit schedule: due and applied at fixed sample counts, inline or on an executor.
compassd_add_test(soft_iron_fit_schedule_test SOURCES soft_iron_fit_schedule_test.cc
                  LIBS compassd_core)
# SoftIronStatusOf: W's source, coverage, deviation as published (issue 10).
compassd_add_test(soft_iron_status_test SOURCES soft_iron_status_test.cc LIBS compassd_core)
# The buffered mode's ellipsoid fit (issue 10).
compassd_add_test(buffered_ellipsoid_calibrator_test SOURCES buffered_ellipsoid_calibrator_test.cc
                  LIBS compassd_core)

# --- inclination check against the World Magnetic Model ---
compassd_add_test(inclination_monitor_test SOURCES inclination_monitor_test.cc
                  LIBS compassd_core compassd_counting_allocator)
