// compassd — IIO mount matrices: how the sensor chip sits on the board.
//
// The kernel exposes the board's "mount-matrix" device-tree property as a
// sysfs attribute, spelled (depending on the driver's sharing level)
//   mount_matrix             IIO_SHARED_BY_ALL   (st_magn, st_accel)
//   in_mount_matrix          IIO_SHARED_BY_DIR   (hmc5843, ak8975, bmc150_magn)
//   in_magn_mount_matrix     IIO_SHARED_BY_TYPE  (combo chips: one per type)
//   in_accel_mount_matrix    IIO_SHARED_BY_TYPE
// as three rows "a, b, c; d, e, f; g, h, i".
//
// Direction (Documentation/devicetree/bindings/iio/mount-matrix.txt and the
// in_mount_matrix entry of Documentation/ABI/testing/sysfs-bus-iio): the
// scaled sensor values are multiplied by the matrix to give values in the
// board ("main hardware") frame,
//   x' = a·x + b·y + c·z,  y' = d·x + e·y + f·z,  z' = g·x + h·y + i·z,
// i.e. with the rows as printed, v_device = R_device_sensor · v_sensor.
// compassd's device frame is the "main hardware" frame of the ABI's
// hand-held example (X right, Y top, Z out of the screen).
#ifndef COMPASSD_HARDWARE_IIO_MOUNT_MATRIX_H_
#define COMPASSD_HARDWARE_IIO_MOUNT_MATRIX_H_

#include <string>
#include <string_view>

#include <Eigen/Core>

namespace compassd {

// Parses "a, b, c; d, e, f; g, h, i" (C locale, whitespace tolerant) into
// R_device_sensor (row-major as written). Rejects anything but 9 finite
// numbers and, because a mount matrix is a rotation (possibly improper: a
// chip on the back of the board mirrors an axis), rows that are not
// orthonormal within 1e-2 (DT values are usually rounded to 3 digits).
bool ParseIioMountMatrix(std::string_view text, Eigen::Matrix3d* R_device_sensor,
                         std::string* error);

// Formats a matrix the way the kernel prints it (for messages and tests).
std::string FormatIioMountMatrix(const Eigen::Matrix3d& R_device_sensor);

// Looks for the mount matrix of channel type `type` ("magn" or "accel") in
// `device_dir`, trying in_<type>_mount_matrix, in_mount_matrix, mount_matrix
// in that order. Sets *found_attribute to the file used (empty when none:
// then *R_device_sensor is the identity). False only for a present but
// malformed matrix (*error names the file and its contents).
bool ReadIioMountMatrix(const std::string& device_dir, std::string_view type,
                        Eigen::Matrix3d* R_device_sensor, std::string* found_attribute,
                        std::string* error);

}  // namespace compassd

#endif  // COMPASSD_HARDWARE_IIO_MOUNT_MATRIX_H_
