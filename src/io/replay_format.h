// compassd — the replay CSV format: one IMU sample per row.
//
// A replay file is plain CSV (RFC 4180 without quoting: no field contains a
// comma, a quote or a line break), UTF-8 with an optional byte-order mark,
// LF or CRLF line ends, and one header row naming the columns. Columns are
// found by name, in any order; these seven are required:
//
//     time_s                                  seconds, any origin, strictly increasing
//     mag_x_uT, mag_y_uT, mag_z_uT            raw magnetometer, device frame, µT
//                                             (hard-iron offset included)
//     accel_x_mps2, accel_y_mps2, accel_z_mps2
//                                             specific force, device frame, m/s²
//                                             (+9.81 on the up axis at rest)
//
// (device frame: see compassd/imu_sample.h.) Every required cell must hold a
// finite number in the C locale ("1.5", "-2e-3"; no thousands separators, no
// decimal comma). Any other column is carried along and can be read by name.
// The truth columns written by compass-sim and found in the BROAD recordings
// (/work/shared/data/broad/README.md) are recognised and decoded into
// ReplayTruth; their cells may be empty (decoded as NaN, "unknown"):
//
//     truth_heading_deg        heading of +Y, clockwise from magnetic north, [0, 360)
//     truth_y_up               vertical component of the unit +Y axis (sin of pitch)
//     truth_still              1 while the device rests, else 0
//     truth_offset_x_uT, truth_offset_y_uT, truth_offset_z_uT
//                              the true hard-iron offset, µT
//     truth_disturbed          (compass-sim only) 1 while a disturbance is active
//
// Blank lines are not allowed (a blank line is "wrong field count"); a final
// line end is optional.
#ifndef COMPASSD_IO_REPLAY_FORMAT_H_
#define COMPASSD_IO_REPLAY_FORMAT_H_

#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "compassd/imu_sample.h"

namespace compassd {

// Names of the required columns, in the order compass-sim writes them.
inline constexpr std::array<std::string_view, 7> kReplayRequiredColumns = {
    "time_s",       "mag_x_uT",     "mag_y_uT",    "mag_z_uT",
    "accel_x_mps2", "accel_y_mps2", "accel_z_mps2"};

// Names of the optional truth columns, in the order compass-sim writes them.
inline constexpr std::array<std::string_view, 7> kReplayTruthColumns = {
    "truth_heading_deg", "truth_y_up",        "truth_still",      "truth_offset_x_uT",
    "truth_offset_y_uT", "truth_offset_z_uT", "truth_disturbed"};

// Ground truth carried by a row. Every member is NaN where the file has no
// such column or the cell is empty.
struct ReplayTruth {
  static constexpr double kUnknown = std::numeric_limits<double>::quiet_NaN();
  double heading_deg = kUnknown;  // +Y clockwise from magnetic north, degrees
  double y_up = kUnknown;         // vertical component of unit +Y, [-1, 1]
  double still = kUnknown;        // 1 = resting, 0 = moving
  Eigen::Vector3d offset_uT = Eigen::Vector3d::Constant(kUnknown);  // hard iron
  double disturbed = kUnknown;    // 1 = disturbance active, 0 = none

  bool has_heading() const { return heading_deg == heading_deg; }  // !NaN
  bool has_offset() const { return offset_uT.allFinite(); }
};

// One decoded row.
struct ReplayRow {
  int64_t line_number = 0;  // 1-based line in the file (the header is line 1)
  double time_s = 0.0;      // as written in the file
  // sample.utime = llround(time_s · 1e6); mag/accel as written.
  ImuSample sample;
  ReplayTruth truth;
};

// A whole file in memory (see ReadReplayFile in io/replay_reader.h).
struct ReplayRecording {
  std::string name;                  // file name used in messages ("<stdin>" for -)
  std::vector<std::string> columns;  // header, in file order
  std::vector<ReplayRow> rows;
  // extra_values[i][k] is the number in column extra_columns[k] of rows[i]
  // (NaN where empty or not a number): every column that is neither required
  // nor a truth column, in file order.
  std::vector<std::string> extra_columns;
  std::vector<std::vector<double>> extra_values;

  // Index into extra_columns, or -1.
  int ExtraColumnIndex(std::string_view column_name) const;
};

}  // namespace compassd

#endif  // COMPASSD_IO_REPLAY_FORMAT_H_
