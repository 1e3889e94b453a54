# compassd_geomag: the World Magnetic Model — its coefficient file, the field
# synthesis, and the declination the daemon and the tools use for a place and
# date ([heading] declination_source = "wmm"). Depends on the core option
# structs only (ApplyTrueNorth).
add_library(compassd_geomag
  world_magnetic_model.cc   # EvaluateWmm, DecimalYear (math only)
  wmm_coefficients_file.cc  # ParseWmmCoefficients, LoadWmmCoefficientsFile
  true_north.cc             # ResolveTrueNorth: which date, which declination, warnings
  apply_true_north.cc       # ApplyTrueNorth: into HeadingOptions and the calibrators' field range
)
target_include_directories(compassd_geomag PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src>)
target_link_libraries(compassd_geomag PUBLIC compassd_core)
target_compile_definitions(compassd_geomag PRIVATE
  COMPASSD_WMM_FILE="${CMAKE_INSTALL_FULL_DATADIR}/compassd/WMM2025.COF"
  COMPASSD_WMM_SOURCE_FILE="${PROJECT_SOURCE_DIR}/config/wmm/WMM2025.COF")
install(FILES ${PROJECT_SOURCE_DIR}/config/wmm/WMM2025.COF
        DESTINATION ${CMAKE_INSTALL_DATADIR}/compassd)
