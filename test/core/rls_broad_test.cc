// The RLS calibrator on real recordings (BROAD, /work/shared/data/broad,
// see its README.md): correctness bounds against the recordings' truth
// offset. The CSV is parsed minimally here so the core tests need no other
// module; compass-bench (src/tools) reports the full numbers.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "compassd/rls_calibrator.h"

namespace compassd {
namespace {

struct Row {
  double time_s = 0;
  Eigen::Vector3d mag_uT = Eigen::Vector3d::Zero();
  double still = 1;
  Eigen::Vector3d truth_offset_uT = Eigen::Vector3d::Zero();
};

// Columns by name; empty cells are NaN.
bool ReadBroad(const std::string& path, std::vector<Row>* rows) {
  std::ifstream in(path);
  if (!in) return false;
  std::string line;
  std::getline(in, line);
  if (!line.empty() && line.back() == '\r') line.pop_back();
  std::vector<std::string> names;
  {
    std::stringstream header(line);
    std::string name;
    while (std::getline(header, name, ',')) names.push_back(name);
  }
  auto index = [&](const char* name) {
    for (size_t i = 0; i < names.size(); ++i)
      if (names[i] == name) return static_cast<int>(i);
    return -1;
  };
  const int t = index("time_s"), mx = index("mag_x_uT"), my = index("mag_y_uT"),
            mz = index("mag_z_uT"), st = index("truth_still"), ox = index("truth_offset_x_uT"),
            oy = index("truth_offset_y_uT"), oz = index("truth_offset_z_uT");
  if (t < 0 || mx < 0 || my < 0 || mz < 0 || st < 0 || ox < 0 || oy < 0 || oz < 0) {
    std::fprintf(stderr, "%s: missing columns in %s\n", path.c_str(), line.c_str());
    return false;
  }
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::vector<double> cells;
    size_t start = 0;
    while (start <= line.size()) {
      const size_t end = std::min(line.find(',', start), line.size());
      const std::string cell = line.substr(start, end - start);
      cells.push_back(cell.empty() ? NAN : std::strtod(cell.c_str(), nullptr));
      start = end + 1;
    }
    if (cells.size() < names.size()) {
      std::fprintf(stderr, "%s: %zu cells, %zu columns: %s\n", path.c_str(), cells.size(), names.size(), line.c_str());
      return false;
    }
    Row row;
    row.time_s = cells[t];
    row.mag_uT = Eigen::Vector3d(cells[mx], cells[my], cells[mz]);
    row.still = cells[st];
    row.truth_offset_uT = Eigen::Vector3d(cells[ox], cells[oy], cells[oz]);
    rows->push_back(row);
  }
  return !rows->empty();
}

struct Result {
  double first_motion_s = NAN;
  double max_error_after_15s_uT = 0;
  double final_error_uT = NAN;
};

Result RunTrial(const std::string& file) {
  std::vector<Row> rows;
  const std::string path = std::string(COMPASSD_SHARED_DIR) + "/data/broad/" + file;
  EXPECT_TRUE(ReadBroad(path, &rows)) << path;
  Result result;
  RlsCalibrator cal({});
  for (const Row& row : rows) {
    cal.AddSample(row.time_s, row.mag_uT);
    if (std::isnan(result.first_motion_s) && row.still == 0.0) result.first_motion_s = row.time_s;
    const double error = (cal.estimate().offset_uT - row.truth_offset_uT).norm();
    if (row.time_s >= result.first_motion_s + 15.0)
      result.max_error_after_15s_uT = std::max(result.max_error_after_15s_uT, error);
    result.final_error_uT = error;
  }
  EXPECT_EQ(cal.estimate().state, CalibrationState::kCalibrated) << file;
  return result;
}

class RlsBroadUndisturbedTest : public ::testing::TestWithParam<const char*> {};

// Within 2 µT of the truth from 15 s after the first motion on, to the end.
TEST_P(RlsBroadUndisturbedTest, ConvergesWithin15sAndStays) {
  const Result r = RunTrial(GetParam());
  EXPECT_LT(r.max_error_after_15s_uT, 2.0) << GetParam();
  EXPECT_LT(r.final_error_uT, 1.0) << GetParam();
}

INSTANTIATE_TEST_SUITE_P(Broad, RlsBroadUndisturbedTest,
                         ::testing::Values("03_undisturbed_slow_rotation_C.csv",
                                           "05_undisturbed_slow_rotation_with_breaks_B.csv",
                                           "21_undisturbed_fast_combined.csv"));

// A magnet standing nearby: within 3 µT at the end, never thrown far off.
TEST(RlsBroadDisturbedTest, StationaryMagnetTrial29) {
  const Result r = RunTrial("29_disturbed_stationary_magnet_B.csv");
  EXPECT_LT(r.final_error_uT, 3.0);
  EXPECT_LT(r.max_error_after_15s_uT, 3.0);
}

// A magnet attached 3 cm from the sensor for the first half of the motion:
// that is a real (temporary) offset of about 12 µT, which the calibrator
// follows; the truth column is one fit over the whole trial. At the end,
// without the magnet, it must be back within 3 µT.
TEST(RlsBroadDisturbedTest, AttachedMagnetTrial34) {
  const Result r = RunTrial("34_disturbed_attached_magnet_3cm.csv");
  EXPECT_LT(r.final_error_uT, 3.0);
  EXPECT_LT(r.max_error_after_15s_uT, 15.0);
}

}  // namespace
}  // namespace compassd
