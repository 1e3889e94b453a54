// Tests of CsvWriter and ReplayWriter, and the writer → reader round trip.
#include <cmath>
#include <limits>
#include <sstream>

#include <gtest/gtest.h>

#include "io/csv_writer.h"
#include "io/replay_reader.h"
#include "io/replay_writer.h"

namespace compassd {
namespace {

TEST(CsvWriterTest, WritesNumbersIntegersTextAndEmptyNaN) {
  std::ostringstream out;
  CsvWriter writer(out, "o.csv", {"a", "b", "c", "d"});
  std::string error;
  ASSERT_TRUE(writer.WriteHeader(&error)) << error;
  writer.AddNumber(1.23456, 3);
  writer.AddNumber(std::numeric_limits<double>::quiet_NaN(), 3);
  writer.AddInteger(-42);
  writer.AddText("calibrated");
  ASSERT_TRUE(writer.EndRow(&error)) << error;
  writer.AddNumber(-0.0001, 2);
  writer.AddNumber(std::numeric_limits<double>::infinity(), 2);
  writer.AddInteger(0);
  writer.AddText("");
  ASSERT_TRUE(writer.EndRow(&error)) << error;
  EXPECT_EQ(out.str(), "a,b,c,d\n1.235,,-42,calibrated\n0.00,inf,0,\n");
  EXPECT_EQ(writer.rows_written(), 2);
}

TEST(CsvWriterTest, RejectsWrongCellCountAndBadText) {
  std::ostringstream out;
  CsvWriter writer(out, "o.csv", {"a", "b"});
  std::string error;
  ASSERT_TRUE(writer.WriteHeader(&error));
  writer.AddNumber(1, 0);
  EXPECT_FALSE(writer.EndRow(&error));
  EXPECT_EQ(error, "o.csv: row 1 has 1 cells, the header 2");
  writer.AddText("x,y");
  writer.AddText("z");
  EXPECT_FALSE(writer.EndRow(&error));
  EXPECT_NE(error.find("contains ','"), std::string::npos) << error;
  writer.AddNumber(1, 0);
  writer.AddNumber(2, 0);
  EXPECT_TRUE(writer.EndRow(&error));
  EXPECT_EQ(out.str(), "a,b\n1,2\n");
}

TEST(CsvWriterTest, RejectsBadHeaderAndReportsStreamFailure) {
  std::ostringstream out;
  std::string error;
  EXPECT_FALSE(CsvWriter(out, "o.csv", {"a", "a"}).WriteHeader(&error));
  EXPECT_NE(error.find("duplicate"), std::string::npos);
  EXPECT_FALSE(CsvWriter(out, "o.csv", {"a", ""}).WriteHeader(&error));
  std::ostringstream failing;
  failing.setstate(std::ios::badbit);
  CsvWriter writer(failing, "o.csv", {"a"});
  EXPECT_FALSE(writer.WriteHeader(&error));
  EXPECT_NE(error.find("write failed"), std::string::npos);
}

TEST(ReplayWriterTest, RoundTripWithTruth) {
  std::ostringstream out;
  ReplayWriter writer(out, "r.csv", /*with_truth=*/true);
  std::string error;
  ASSERT_TRUE(writer.WriteHeader(&error));
  std::vector<ReplayRow> rows(3);
  for (int i = 0; i < 3; ++i) {
    ReplayRow& row = rows[static_cast<size_t>(i)];
    row.time_s = 0.01 * i + 1e-7;
    row.sample.mag_device_uT = Eigen::Vector3d(12.34567, -200.5, 0.00004 * i);
    row.sample.accel_device_mps2 = Eigen::Vector3d(0.123456, -9.81, 0.5);
    row.truth.heading_deg = i == 1 ? std::numeric_limits<double>::quiet_NaN() : 359.9996;
    row.truth.y_up = 0.25;
    row.truth.still = i % 2;
    row.truth.offset_uT = Eigen::Vector3d(45, -30, 80);
    row.truth.disturbed = 0;
    ASSERT_TRUE(writer.Write(row, &error)) << error;
  }
  std::istringstream in(out.str());
  ReplayRecording recording;
  ASSERT_TRUE(ReadReplayStream(in, "r.csv", &recording, &error)) << error << "\n" << out.str();
  ASSERT_EQ(recording.rows.size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    const ReplayRow& got = recording.rows[i];
    const ReplayRow& want = rows[i];
    EXPECT_NEAR(got.time_s, want.time_s, 5e-7);
    EXPECT_TRUE(got.sample.mag_device_uT.isApprox(want.sample.mag_device_uT, 1e-5) ||
                (got.sample.mag_device_uT - want.sample.mag_device_uT).norm() < 1e-4);
    EXPECT_LT((got.sample.accel_device_mps2 - want.sample.accel_device_mps2).norm(), 1e-5);
    if (std::isnan(want.truth.heading_deg)) {
      EXPECT_TRUE(std::isnan(got.truth.heading_deg));
    } else {
      EXPECT_NEAR(got.truth.heading_deg, want.truth.heading_deg, 5e-4);
    }
    EXPECT_EQ(got.truth.still, want.truth.still);
    EXPECT_EQ(got.truth.offset_uT, want.truth.offset_uT);
    EXPECT_EQ(got.truth.disturbed, 0.0);
  }
  EXPECT_EQ(recording.columns.size(), 14u);
}

TEST(ReplayWriterTest, WithoutTruthWritesTheSevenRequiredColumns) {
  std::ostringstream out;
  ReplayWriter writer(out, "r.csv", false);
  std::string error;
  ASSERT_TRUE(writer.WriteHeader(&error));
  ReplayRow row;
  row.sample.accel_device_mps2 = Eigen::Vector3d(0, 0, 9.81);
  ASSERT_TRUE(writer.Write(row, &error));
  EXPECT_EQ(out.str(),
            "time_s,mag_x_uT,mag_y_uT,mag_z_uT,accel_x_mps2,accel_y_mps2,accel_z_mps2\n"
            "0.000000,0.0000,0.0000,0.0000,0.00000,0.00000,9.81000\n");
}

}  // namespace
}  // namespace compassd
