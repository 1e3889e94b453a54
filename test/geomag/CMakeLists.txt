# Unit tests of compassd_geomag: the evaluator against NOAA's WMM2025 test
# values, the coefficient file parser, the date / validity / blackout rules.
compassd_add_test(world_magnetic_model_test SOURCES world_magnetic_model_test.cc
                  LIBS compassd_geomag)
