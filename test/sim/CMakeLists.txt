# Unit tests of compassd_sim.
compassd_add_test(scenario_simulator_test SOURCES scenario_simulator_test.cc
                  LIBS compassd_sim compassd_core)
compassd_add_test(handheld_simulator_test SOURCES handheld_simulator_test.cc
                  LIBS compassd_sim compassd_core)
compassd_add_test(handheld_allocation_test SOURCES handheld_allocation_test.cc
                  LIBS compassd_sim compassd_counting_allocator)
compassd_add_test(handheld_calibration_test SOURCES handheld_calibration_test.cc
                  LIBS compassd_sim compassd_core)
# The soft-iron stage with soft-iron matrices (owner: softiron).
compassd_add_test(soft_iron_sim_test SOURCES soft_iron_sim_test.cc
                  LIBS compassd_sim compassd_core)
# The soft-iron stage on BROAD with an injected soft iron (owner: softiron).
if(TARGET compassd_io)
  compassd_add_test(soft_iron_broad_test SOURCES soft_iron_broad_test.cc
                    LIBS compassd_io compassd_core)
endif()
# Random vectors drawn in the same order on every target (issue 12: ARM).
compassd_add_test(sequenced_draws_test SOURCES sequenced_draws_test.cc
                  LIBS compassd_sim compassd_core)
