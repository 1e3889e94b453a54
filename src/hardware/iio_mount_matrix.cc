#include "hardware/iio_mount_matrix.h"

#include <cerrno>
#include <cstring>

#include <Eigen/Dense>

#include "hardware/iio_sysfs.h"

namespace compassd {

bool ParseIioMountMatrix(std::string_view text, Eigen::Matrix3d* R_device_sensor,
                         std::string* error) {
  const std::string original(TrimIioValue(text));
  Eigen::Matrix3d matrix;
  std::string_view rest = TrimIioValue(text);
  for (int row = 0; row < 3; ++row) {
    const size_t row_end = rest.find(';');
    if ((row < 2) != (row_end != std::string_view::npos)) {
      *error = "mount matrix '" + original +
               "' must have 3 rows separated by ';' (\"a, b, c; d, e, f; g, h, i\")";
      return false;
    }
    std::string_view row_text = rest.substr(0, row_end);
    rest = row_end == std::string_view::npos ? std::string_view() : rest.substr(row_end + 1);
    for (int col = 0; col < 3; ++col) {
      const size_t col_end = row_text.find(',');
      if ((col < 2) != (col_end != std::string_view::npos)) {
        *error = "mount matrix '" + original + "' row " + std::to_string(row + 1) +
                 " must have 3 numbers separated by ','";
        return false;
      }
      const std::string_view cell = row_text.substr(0, col_end);
      row_text =
          col_end == std::string_view::npos ? std::string_view() : row_text.substr(col_end + 1);
      if (!ParseIioDouble(cell, &matrix(row, col))) {
        *error = "mount matrix '" + original + "': '" + std::string(TrimIioValue(cell)) +
                 "' (row " + std::to_string(row + 1) + ", column " + std::to_string(col + 1) +
                 ") is not a number";
        return false;
      }
    }
  }
  const double deviation = (matrix * matrix.transpose() - Eigen::Matrix3d::Identity())
                               .cwiseAbs()
                               .maxCoeff();
  if (deviation > 1e-2) {
    *error = "mount matrix '" + original +
             "' is not a rotation (rows must be orthogonal unit vectors; R·Rᵀ deviates from I "
             "by " + FormatIioNumber(deviation) + ")";
    return false;
  }
  *R_device_sensor = matrix;
  return true;
}

std::string FormatIioMountMatrix(const Eigen::Matrix3d& R_device_sensor) {
  std::string text;
  for (int row = 0; row < 3; ++row) {
    for (int col = 0; col < 3; ++col) {
      text += FormatIioNumber(R_device_sensor(row, col));
      if (col < 2) text += ", ";
    }
    if (row < 2) text += "; ";
  }
  return text;
}

bool ReadIioMountMatrix(const std::string& device_dir, std::string_view type,
                        Eigen::Matrix3d* R_device_sensor, std::string* found_attribute,
                        std::string* error) {
  const std::string candidates[] = {"in_" + std::string(type) + "_mount_matrix",
                                    "in_mount_matrix", "mount_matrix"};
  for (const std::string& name : candidates) {
    const std::string path = device_dir + "/" + name;
    std::string text;
    int error_number = 0;
    if (!ReadIioAttribute(path, &text, &error_number)) {
      if (error_number == ENOENT) continue;
      *error = "cannot read " + path + ": " + std::strerror(error_number);
      return false;
    }
    std::string parse_error;
    if (!ParseIioMountMatrix(text, R_device_sensor, &parse_error)) {
      *error = path + ": " + parse_error +
               "; fix the device tree's mount-matrix or override it in [frames]";
      return false;
    }
    *found_attribute = path;
    return true;
  }
  found_attribute->clear();
  *R_device_sensor = Eigen::Matrix3d::Identity();
  return true;
}

}  // namespace compassd
