# compassd_geomag: the World Magnetic Model — its coefficient file, the field
# synthesis, and the declination the daemon and the tools use for a place and
# date ([heading] declination_source = "wmm"). No dependency beyond the C++
# library.
add_library(compassd_geomag
  world_magnetic_model.cc   # EvaluateWmm, DecimalYear (math only)
  wmm_coefficients_file.cc  # ParseWmmCoefficients, LoadWmmCoefficientsFile
  true_north.cc             # ResolveTrueNorth: which date, which declination, warnings
)
target_include_directories(compassd_geomag PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src>)
target_compile_definitions(compassd_geomag PRIVATE
  COMPASSD_WMM_FILE="${CMAKE_INSTALL_FULL_DATADIR}/compassd/WMM2025.COF")
install(FILES ${PROJECT_SOURCE_DIR}/config/wmm/WMM2025.COF
        DESTINATION ${CMAKE_INSTALL_DATADIR}/compassd)
