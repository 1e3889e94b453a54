# Unit tests of compassd_hardware (fast: no kernel, no VM).
# (Owners add their compassd_add_test() calls below.)

# --- raw I²C + data-ready GPIO (owner: i2c) ---
# The register-map SMBus fake, shared with test/bench.
add_library(compassd_hardware_fake STATIC fake_smbus_bus.cc)
target_include_directories(compassd_hardware_fake PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(compassd_hardware_fake PUBLIC compassd_hardware)

compassd_add_test(chip_driver_test SOURCES chip_driver_test.cc
                  LIBS compassd_hardware_fake GTest::gmock)
compassd_add_test(i2c_source_test SOURCES i2c_source_test.cc
                  LIBS compassd_hardware_fake GTest::gmock)
compassd_add_test(i2c_allocation_test SOURCES i2c_allocation_test.cc
                  LIBS compassd_hardware_fake compassd_counting_allocator)
compassd_add_test(data_ready_test SOURCES data_ready_test.cc
                  LIBS compassd_hardware GTest::gmock)
get_target_property(_gpiod_version compassd_hardware COMPASSD_GPIOD_VERSION)
string(REGEX MATCH "^[0-9]+" _gpiod_major "${_gpiod_version}")
target_compile_definitions(data_ready_test PRIVATE
  COMPASSD_TEST_GPIOD_MAJOR="${_gpiod_major}")
# Prints the i2cset commands that preload i2c-stub for a chip (QEMU tests).
add_executable(i2c_stub_preload i2c_stub_preload.cc)
target_link_libraries(i2c_stub_preload PRIVATE compassd_hardware)

# --- IIO (owner: iio): fake sysfs trees (iio_fake_sysfs.h), FIFOs for the
# character device.
foreach(_iio_test iio_sysfs_test iio_mount_matrix_test iio_scan_test iio_source_test
        iio_buffered_test iio_config_test)
  compassd_add_test(${_iio_test} SOURCES ${_iio_test}.cc LIBS compassd_hardware_iio)
endforeach()
compassd_add_test(iio_allocation_test SOURCES iio_allocation_test.cc
                  LIBS compassd_hardware_iio compassd_counting_allocator)
# Regression cases of the IIO text parsers (the fuzzing itself: test/fuzz).
compassd_add_test(iio_parsers_regression_test SOURCES iio_parsers_regression_test.cc
                  LIBS compassd_hardware_iio)
