# compassd_hardware: real sensors. IIO sources (sysfs polled and buffered,
# iio_*) and raw I²C drivers + data-ready GPIO (i2c_*, gpio_*). Depends only
# on the SensorSource interface header (src/sources) and the core headers
# (Eigen types); it does not need the daemon module.
add_library(compassd_hardware
  # IIO (owner: iio)
  iio_sysfs.cc              # attribute read/write, C-locale parsing, discovery
  iio_mount_matrix.cc       # mount_matrix parsing (kernel ABI direction)
  iio_scan.cc               # scan_elements types, scan layout and decoding
  iio_channel.cc            # per-axis scale/offset, polled raw attributes
  iio_buffer.cc             # buffered mode setup/teardown (RAII), triggers
  iio_source.cc             # IioSource, MakeIioSource
)
target_include_directories(compassd_hardware PUBLIC
  $<BUILD_INTERFACE:${COMPASSD_INCLUDE_DIR}>
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src>)
target_link_libraries(compassd_hardware PUBLIC Eigen3::Eigen)
