find_package(tomlplusplus 3 REQUIRED)

compassd_add_test(config_loader_test
  SOURCES config_loader_test.cc
  LIBS compassd_config tomlplusplus::tomlplusplus)
compassd_add_test(config_ranges_test
  SOURCES config_ranges_test.cc
  LIBS compassd_config tomlplusplus::tomlplusplus)
compassd_add_test(shipped_config_test
  SOURCES shipped_config_test.cc
  LIBS compassd_config compassd_core tomlplusplus::tomlplusplus)

# The [sensor.sim] ranges must agree with the simulator's own Validate()
# (built only when the sim module is).
if(TARGET compassd_sim)
  compassd_add_test(config_sim_agreement_test
    SOURCES config_sim_agreement_test.cc
    LIBS compassd_config compassd_sim)
endif()

# The loader on hostile documents, with the invariants of config_fuzzer
# (config_invariants.h; the fuzzing itself: test/fuzz).
compassd_add_test(config_loader_robustness_test
  SOURCES config_loader_robustness_test.cc
  LIBS compassd_config tomlplusplus::tomlplusplus)
target_include_directories(config_loader_robustness_test PRIVATE ${PROJECT_SOURCE_DIR}/test)
