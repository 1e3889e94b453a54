# Unit tests of compassd_hardware (fast: no kernel, no VM).
# (Owners add their compassd_add_test() calls below.)

# --- IIO (owner: iio): fake sysfs trees (iio_fake_sysfs.h), FIFOs for the
# character device. iio_allocation_test replaces operator new, so it is its
# own binary.
foreach(_iio_test iio_sysfs_test iio_mount_matrix_test iio_scan_test iio_source_test
        iio_buffered_test iio_allocation_test)
  compassd_add_test(${_iio_test} SOURCES ${_iio_test}.cc LIBS compassd_hardware_iio)
endforeach()
# GCC flags free() in the replaced operator delete as mismatched once inlined
# (a false positive for replaced global allocation functions).
target_compile_options(iio_allocation_test PRIVATE -Wno-mismatched-new-delete)
