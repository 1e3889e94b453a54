# compassd_hardware: real sensors. IIO sources (sysfs polled and buffered,
# iio_*) and raw I²C drivers + data-ready GPIO (i2c_*, gpio_*). Depends only
# on the SensorSource interface header (src/sources) and the core headers
# (Eigen types); it does not need the daemon module.
# ---- IIO (owner: iio): its own static library so that its tests and
# benchmark link only what they exercise; compassd_hardware re-exports it.
add_library(compassd_hardware_iio STATIC
  iio_sysfs.cc              # attribute read/write, C-locale parsing, discovery
  iio_mount_matrix.cc       # mount_matrix parsing (kernel ABI direction)
  iio_scan.cc               # scan_elements types, scan layout and decoding
  iio_channel.cc            # per-axis scale/offset, polled raw attributes
  iio_buffer.cc             # buffered mode setup/teardown (RAII), triggers
  iio_source.cc             # IioSource, MakeIioSource
  iio_config.cc             # [sensor.iio] + [frames] (config/config.h) → IioSourceOptions
)
target_include_directories(compassd_hardware_iio PUBLIC
  $<BUILD_INTERFACE:${COMPASSD_INCLUDE_DIR}>
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src>)
target_link_libraries(compassd_hardware_iio PUBLIC Eigen3::Eigen)

add_library(compassd_hardware
  # raw I²C + data-ready GPIO (owner: i2c)
  i2c_device.cc             # I2cDevice: /dev/i2c-N, ioctl(I2C_SMBUS)
  chip_driver.cc            # ChipDriver: probe, configure, burst read, decode
  chip_registry.cc          # chips by name, i2c-stub images
  chips/qmc5883l.cc         # one file per chip (chip_spec.h)
  chips/hmc5883l.cc
  chips/lis3mdl.cc
  chips/lis3dh.cc
  chips/adxl345.cc
  chips/mpu6050.cc
  i2c_source.cc             # I2cSource, MakeI2cSource
  hardware_config.cc        # [sensor.i2c] / [sensor.data_ready] → options
  data_ready_options.cc     # DataReadyOptions, shared GPIO error messages
  data_ready_source.cc      # DataReadySource decorator
)
target_include_directories(compassd_hardware PUBLIC
  $<BUILD_INTERFACE:${COMPASSD_INCLUDE_DIR}>
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src>)
target_link_libraries(compassd_hardware PUBLIC Eigen3::Eigen compassd_hardware_iio)

# ---- data-ready GPIO (owner: i2c): libgpiod v2 or v1.6, chosen by the
# version pkg-config reports (PKG_CONFIG_PATH may point at another prefix,
# see .ci/gpiod-v2-build); without libgpiod the line fails with a clear error.
pkg_check_modules(COMPASSD_GPIOD IMPORTED_TARGET libgpiod)
if(COMPASSD_GPIOD_FOUND AND COMPASSD_GPIOD_VERSION VERSION_GREATER_EQUAL 2)
  target_sources(compassd_hardware PRIVATE data_ready_line_gpiod2.cc)
  target_link_libraries(compassd_hardware PRIVATE PkgConfig::COMPASSD_GPIOD)
elseif(COMPASSD_GPIOD_FOUND)
  target_sources(compassd_hardware PRIVATE data_ready_line_gpiod1.cc)
  target_link_libraries(compassd_hardware PRIVATE PkgConfig::COMPASSD_GPIOD)
else()
  target_sources(compassd_hardware PRIVATE data_ready_line_none.cc)
  message(STATUS "compassd: libgpiod not found; data-ready GPIO lines disabled")
endif()
message(STATUS "compassd: data-ready GPIO backend: libgpiod ${COMPASSD_GPIOD_VERSION}")
# The tests check that the backend matches the library found.
set_property(TARGET compassd_hardware PROPERTY COMPASSD_GPIOD_VERSION "${COMPASSD_GPIOD_VERSION}")
