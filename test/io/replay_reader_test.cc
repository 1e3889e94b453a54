// Tests of the replay CSV reader: valid variants, every kind of malformed
// input with its FILE:LINE:COLUMN, streaming from FILE*, the BROAD files.
#include "io/replay_reader.h"

#include <clocale>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

namespace compassd {
namespace {

const char kHeader[] = "time_s,mag_x_uT,mag_y_uT,mag_z_uT,accel_x_mps2,accel_y_mps2,accel_z_mps2";

bool ReadText(const std::string& text, ReplayRecording* recording, std::string* error) {
  std::istringstream in(text);
  return ReadReplayStream(in, "t.csv", recording, error);
}

// The error of reading `text`, which must fail.
std::string ErrorOf(const std::string& text) {
  ReplayRecording recording;
  std::string error;
  EXPECT_FALSE(ReadText(text, &recording, &error)) << text;
  return error;
}

TEST(ReplayReaderTest, ReadsMinimalFile) {
  ReplayRecording recording;
  std::string error;
  ASSERT_TRUE(ReadText(std::string(kHeader) + "\n0.5,1,2,3,0.1,0.2,9.8\n1.0,-1.5e1,+2,3e-1,0,0,9.81\n",
                       &recording, &error))
      << error;
  ASSERT_EQ(recording.rows.size(), 2u);
  const ReplayRow& row = recording.rows[1];
  EXPECT_EQ(row.line_number, 3);
  EXPECT_DOUBLE_EQ(row.time_s, 1.0);
  EXPECT_EQ(row.sample.utime, 1000000);
  EXPECT_EQ(recording.rows[0].sample.utime, 500000);
  EXPECT_EQ(row.sample.mag_device_uT, Eigen::Vector3d(-15.0, 2.0, 0.3));
  EXPECT_EQ(row.sample.accel_device_mps2, Eigen::Vector3d(0.0, 0.0, 9.81));
  EXPECT_FALSE(row.truth.has_heading());
  EXPECT_FALSE(row.truth.has_offset());
}

TEST(ReplayReaderTest, ColumnsByNameInAnyOrderWithExtrasAndTruth) {
  const std::string text =
      "note,accel_z_mps2,truth_heading_deg,mag_z_uT,mag_y_uT,mag_x_uT,time_s,accel_y_mps2,"
      "accel_x_mps2,truth_offset_x_uT,truth_offset_y_uT,truth_offset_z_uT,temp_C\n"
      "a,9.8,123.5,3,2,1,0.01,0.2,0.1,10,20,30,21.5\n"
      "b,9.7,,6,5,4,0.02,0.3,0.4,,,,\n";
  ReplayRecording recording;
  std::string error;
  ASSERT_TRUE(ReadText(text, &recording, &error)) << error;
  ASSERT_EQ(recording.rows.size(), 2u);
  EXPECT_EQ(recording.rows[0].sample.mag_device_uT, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(recording.rows[0].sample.accel_device_mps2, Eigen::Vector3d(0.1, 0.2, 9.8));
  EXPECT_DOUBLE_EQ(recording.rows[0].truth.heading_deg, 123.5);
  EXPECT_EQ(recording.rows[0].truth.offset_uT, Eigen::Vector3d(10, 20, 30));
  EXPECT_TRUE(std::isnan(recording.rows[1].truth.heading_deg));
  EXPECT_FALSE(recording.rows[1].truth.has_offset());
  ASSERT_EQ(recording.extra_columns.size(), 2u);
  EXPECT_EQ(recording.extra_columns[0], "note");
  const int temp = recording.ExtraColumnIndex("temp_C");
  ASSERT_EQ(temp, 1);
  EXPECT_DOUBLE_EQ(recording.extra_values[0][1], 21.5);
  EXPECT_TRUE(std::isnan(recording.extra_values[1][1]));  // empty
  EXPECT_TRUE(std::isnan(recording.extra_values[0][0]));  // "a" is text
  EXPECT_EQ(recording.ExtraColumnIndex("nope"), -1);
}

TEST(ReplayReaderTest, StreamingGivesFieldsByName) {
  std::istringstream in(std::string(kHeader) + ",label\n0,1,2,3,4,5,6,hello\n");
  ReplayReader reader(in, "s.csv");
  std::string error;
  ASSERT_TRUE(reader.Open(&error)) << error;
  EXPECT_EQ(reader.columns().size(), 8u);
  ReplayRow row;
  ASSERT_EQ(reader.Next(&row, &error), ReplayReader::Status::kRow) << error;
  EXPECT_EQ(reader.Field(reader.ColumnIndex("label")), "hello");
  EXPECT_TRUE(std::isnan(reader.Number(reader.ColumnIndex("label"))));
  EXPECT_EQ(reader.Number(reader.ColumnIndex("mag_z_uT")), 3.0);
  EXPECT_EQ(reader.Field(99), "");
  EXPECT_EQ(reader.Next(&row, &error), ReplayReader::Status::kEnd);
  EXPECT_EQ(reader.Next(&row, &error), ReplayReader::Status::kEnd);
}

TEST(ReplayReaderTest, AcceptsCrlfBomAndMissingFinalNewline) {
  ReplayRecording recording;
  std::string error;
  ASSERT_TRUE(ReadText("\xEF\xBB\xBF" + std::string(kHeader) +
                           ",truth_still\r\n0,1,2,3,4,5,6,1\r\n0.1,1,2,3,4,5,6,0",
                       &recording, &error))
      << error;
  ASSERT_EQ(recording.rows.size(), 2u);
  EXPECT_EQ(recording.columns[0], "time_s");
  EXPECT_EQ(recording.rows[0].truth.still, 1.0);
  EXPECT_EQ(recording.rows[1].truth.still, 0.0);
  EXPECT_EQ(recording.rows[1].sample.accel_device_mps2.z(), 6.0);
}

TEST(ReplayReaderTest, HeaderOnlyIsZeroRows) {
  ReplayRecording recording;
  std::string error;
  ASSERT_TRUE(ReadText(std::string(kHeader) + "\n", &recording, &error)) << error;
  EXPECT_TRUE(recording.rows.empty());
}

TEST(ReplayReaderTest, RejectsEmptyFile) {
  EXPECT_EQ(ErrorOf("").rfind("t.csv:1:1: empty file", 0), 0u) << ErrorOf("");
}

TEST(ReplayReaderTest, RejectsMissingColumnNamingIt) {
  for (const char* column : {"time_s", "mag_x_uT", "mag_y_uT", "mag_z_uT", "accel_x_mps2",
                             "accel_y_mps2", "accel_z_mps2"}) {
    std::string header = kHeader;
    const size_t at = header.find(column);
    header.replace(at, std::string(column).size(), "other");
    const std::string error = ErrorOf(header + "\n");
    EXPECT_EQ(error.rfind("t.csv:1:1: missing required column '" + std::string(column) + "'", 0),
              0u)
        << error;
  }
  const std::string error = ErrorOf(
      "time_s,Mag_X_uT,mag_y_uT,mag_z_uT,accel_x_mps2,accel_y_mps2,accel_z_mps2\n");
  EXPECT_NE(error.find("case-sensitive"), std::string::npos) << error;
}

TEST(ReplayReaderTest, RejectsDuplicateAndEmptyColumnNames) {
  std::string error = ErrorOf(std::string(kHeader) + ",mag_y_uT\n");
  EXPECT_EQ(error.rfind("t.csv:1:74: duplicate column 'mag_y_uT' (first at column 17)", 0), 0u)
      << error;
  error = ErrorOf(std::string(kHeader) + ",,x\n");
  EXPECT_EQ(error.rfind("t.csv:1:74: empty column name", 0), 0u) << error;
}

TEST(ReplayReaderTest, RejectsWrongFieldCount) {
  std::string error = ErrorOf(std::string(kHeader) + "\n0,1,2,3,4,5,6\n1,1,2,3,4,5,6,7\n");
  EXPECT_EQ(error.rfind("t.csv:3:15: wrong field count: 8 fields, the header has 7", 0), 0u)
      << error;
  error = ErrorOf(std::string(kHeader) + "\n0,1,2,3,4,5\n");
  EXPECT_EQ(error.rfind("t.csv:2:12: wrong field count: 6 fields, the header has 7", 0), 0u)
      << error;
  error = ErrorOf(std::string(kHeader) + "\n0,1,2,3,4,5,6\n\n1,1,2,3,4,5,6\n");
  EXPECT_EQ(error.rfind("t.csv:3:1: empty line", 0), 0u) << error;
}

TEST(ReplayReaderTest, RejectsEmptyOrNonNumericRequiredValueAtItsColumn) {
  std::string error = ErrorOf(std::string(kHeader) + "\n0,1,,3,4,5,6\n");
  EXPECT_EQ(error, "t.csv:2:5: mag_y_uT: empty value (a number is required)");
  for (const char* bad : {"abc", "1.5x", " 1", "1 ", "0x10", "1,5e", "--1", "++1", "1e"}) {
    const std::string text = std::string(kHeader) + "\n0,1,2,3," + bad + ",5,6\n";
    error = ErrorOf(text);
    if (std::string(bad).find(',') != std::string::npos) {
      EXPECT_NE(error.find("wrong field count"), std::string::npos) << error;
      continue;
    }
    EXPECT_EQ(error.rfind("t.csv:2:9: accel_x_mps2: '", 0), 0u) << bad << ": " << error;
    EXPECT_NE(error.find("is not a number"), std::string::npos) << bad << ": " << error;
  }
}

TEST(ReplayReaderTest, RejectsNonFiniteValues) {
  for (const char* bad : {"nan", "NaN", "inf", "-inf", "infinity", "1e999", "-1e400"}) {
    const std::string error = ErrorOf(std::string(kHeader) + "\n0,1,2," + bad + ",4,5,6\n");
    EXPECT_EQ(error.rfind("t.csv:2:7: mag_z_uT: '", 0), 0u) << bad << ": " << error;
    EXPECT_NE(error.find("not a finite number"), std::string::npos) << bad << ": " << error;
  }
}

TEST(ReplayReaderTest, RejectsNonIncreasingTime) {
  std::string error =
      ErrorOf(std::string(kHeader) + "\n0.5,1,2,3,4,5,6\n0.5,1,2,3,4,5,6\n");
  EXPECT_EQ(error.rfind("t.csv:3:1: time_s: '0.5' is not after the previous row's 0.5", 0), 0u)
      << error;
  error = ErrorOf(std::string(kHeader) + "\n1,1,2,3,4,5,6\n0.9,1,2,3,4,5,6\n");
  EXPECT_EQ(error.rfind("t.csv:3:1: time_s:", 0), 0u) << error;
  // time_s is found by name: the column reported is where it is.
  error = ErrorOf(
      "mag_x_uT,mag_y_uT,mag_z_uT,accel_x_mps2,accel_y_mps2,accel_z_mps2,time_s\n"
      "1,2,3,4,5,6,2\n1,2,3,4,5,6,1\n");
  EXPECT_EQ(error.rfind("t.csv:3:13: time_s:", 0), 0u) << error;
}

TEST(ReplayReaderTest, RejectsBadTruthButAcceptsEmptyTruth) {
  const std::string header = std::string(kHeader) + ",truth_heading_deg,truth_y_up";
  ReplayRecording recording;
  std::string error;
  ASSERT_TRUE(ReadText(header + "\n0,1,2,3,4,5,6,,\n", &recording, &error)) << error;
  error = ErrorOf(header + "\n0,1,2,3,4,5,6,north,0\n");
  EXPECT_EQ(error.rfind("t.csv:2:15: truth_heading_deg: 'north' is not a number", 0), 0u)
      << error;
  error = ErrorOf(header + "\n0,1,2,3,4,5,6,1,inf\n");
  EXPECT_EQ(error.rfind("t.csv:2:17: truth_y_up: 'inf' is not a finite number", 0), 0u) << error;
}

TEST(ReplayReaderTest, RejectsQuotesAndNul) {
  std::string error = ErrorOf(std::string(kHeader) + "\n0,\"1\",2,3,4,5,6\n");
  EXPECT_EQ(error.rfind("t.csv:2:3: quoted fields are not supported", 0), 0u) << error;
  error = ErrorOf(std::string(kHeader) + "\n0,1,2" + std::string(1, '\0') + ",3,4,5,6\n");
  EXPECT_EQ(error.rfind("t.csv:2:6: NUL byte", 0), 0u) << error;
}

TEST(ReplayReaderTest, RejectsOverLongLineAndContinues) {
  const std::string long_line = "0," + std::string(ReplayReader::kMaxLineLength + 100, '1');
  std::istringstream in(std::string(kHeader) + "\n" + long_line + "\n0,1,2,3,4,5,6\n");
  ReplayReader reader(in, "s.csv");
  std::string error;
  ASSERT_TRUE(reader.Open(&error));
  ReplayRow row;
  EXPECT_EQ(reader.Next(&row, &error), ReplayReader::Status::kBadRow);
  EXPECT_EQ(error.rfind("s.csv:2:" + std::to_string(ReplayReader::kMaxLineLength + 1) +
                            ": line longer than",
                        0),
            0u)
      << error.substr(0, 100);
  ASSERT_EQ(reader.Next(&row, &error), ReplayReader::Status::kRow) << error;
  EXPECT_EQ(row.line_number, 3);
}

TEST(ReplayReaderTest, BadRowDoesNotEndTheStream) {
  std::istringstream in(std::string(kHeader) +
                        "\n0,1,2,3,4,5,6\nx,1,2,3,4,5,6\n0,1,2,3,4,5,6\n1,1,2,3,4,5,6\n");
  ReplayReader reader(in, "s.csv");
  std::string error;
  ASSERT_TRUE(reader.Open(&error));
  ReplayRow row;
  EXPECT_EQ(reader.Next(&row, &error), ReplayReader::Status::kRow);
  EXPECT_EQ(reader.Next(&row, &error), ReplayReader::Status::kBadRow);
  EXPECT_EQ(error.rfind("s.csv:3:1:", 0), 0u) << error;
  EXPECT_EQ(reader.Next(&row, &error), ReplayReader::Status::kBadRow);  // time 0 again
  EXPECT_EQ(error.rfind("s.csv:4:1: time_s", 0), 0u) << error;
  ASSERT_EQ(reader.Next(&row, &error), ReplayReader::Status::kRow);
  EXPECT_EQ(row.line_number, 5);
  EXPECT_EQ(reader.Next(&row, &error), ReplayReader::Status::kEnd);
}

TEST(ReplayReaderTest, ReadsFromFilePointer) {
  std::FILE* file = std::tmpfile();
  ASSERT_NE(file, nullptr);
  const std::string text = std::string(kHeader) + "\r\n0,1,2,3,4,5,6\r\n0.01,7,8,9,1,2,3\n";
  std::fwrite(text.data(), 1, text.size(), file);
  std::rewind(file);
  ReplayReader reader(file, "<stdin>");
  std::string error;
  ASSERT_TRUE(reader.Open(&error)) << error;
  ReplayRow row;
  ASSERT_EQ(reader.Next(&row, &error), ReplayReader::Status::kRow) << error;
  ASSERT_EQ(reader.Next(&row, &error), ReplayReader::Status::kRow) << error;
  EXPECT_EQ(row.sample.mag_device_uT, Eigen::Vector3d(7, 8, 9));
  EXPECT_EQ(row.sample.utime, 10000);
  EXPECT_EQ(reader.Next(&row, &error), ReplayReader::Status::kEnd);
  std::fclose(file);
}

TEST(ReplayReaderTest, NumbersIgnoreTheProcessLocale) {
  // A decimal-comma locale must not change parsing (if one is installed).
  const char* locales[] = {"de_DE.UTF-8", "de_DE.utf8", "fr_FR.UTF-8"};
  std::string previous = std::setlocale(LC_ALL, nullptr);
  for (const char* name : locales) {
    if (std::setlocale(LC_ALL, name) != nullptr) break;
  }
  ReplayRecording recording;
  std::string error;
  const bool ok = ReadText(std::string(kHeader) + "\n0.25,1.5,2,3,4,5,6\n", &recording, &error);
  std::setlocale(LC_ALL, previous.c_str());
  ASSERT_TRUE(ok) << error;
  EXPECT_EQ(recording.rows[0].sample.mag_device_uT.x(), 1.5);
}

TEST(ReplayReaderTest, MissingFileNamesThePath) {
  ReplayRecording recording;
  std::string error;
  EXPECT_FALSE(ReadReplayFile("/nonexistent/dir/x.csv", &recording, &error));
  EXPECT_EQ(error.rfind("/nonexistent/dir/x.csv: cannot open:", 0), 0u) << error;
}

TEST(ReplayReaderTest, TheFiveBroadRecordingsParse) {
  const char* files[] = {"03_undisturbed_slow_rotation_C.csv",
                         "05_undisturbed_slow_rotation_with_breaks_B.csv",
                         "21_undisturbed_fast_combined.csv",
                         "29_disturbed_stationary_magnet_B.csv",
                         "34_disturbed_attached_magnet_3cm.csv"};
  for (const char* file : files) {
    const std::string path = std::string(COMPASSD_SHARED_DIR) + "/data/broad/" + file;
    ReplayRecording recording;
    std::string error;
    ASSERT_TRUE(ReadReplayFile(path, &recording, &error)) << error;
    EXPECT_GT(recording.rows.size(), 1000u) << file;
    EXPECT_TRUE(recording.extra_columns.empty()) << file;
    size_t with_heading = 0;
    for (const ReplayRow& row : recording.rows) {
      ASSERT_TRUE(row.truth.has_offset()) << file << ":" << row.line_number;
      with_heading += row.truth.has_heading();
    }
    EXPECT_GT(with_heading, recording.rows.size() / 2) << file;
    // The README's added offset is (152, −87, 231) µT: the truth is near it.
    EXPECT_NEAR(recording.rows[0].truth.offset_uT.x(), 152.0, 3.0) << file;
    EXPECT_NEAR(recording.rows[0].truth.offset_uT.y(), -87.0, 3.0) << file;
    EXPECT_NEAR(recording.rows[0].truth.offset_uT.z(), 231.0, 3.0) << file;
  }
}

// Regression (from the retired mutation test replay_reader_fuzz_test, now
// libFuzzer's replay_csv_fuzzer): "+-1" was read as -1 (the two-sign hole
// the IIO number parser had; this reader had it too). Every cell, required
// or truth, with two signs is rejected at its column.
TEST(ReplayReaderTest, TwoSignsAreNotANumber) {
  const std::string header = std::string(kHeader) + ",truth_heading_deg";
  for (const char* bad : {"+-1", "+-0.5", "-+1", "+-inf"}) {
    for (int column = 0; column < 8; ++column) {
      std::string row;
      for (int c = 0; c < 8; ++c) row += std::string(c ? "," : "") + (c == column ? bad : "1");
      const std::string text = header + "\n" + row + "\n";
      EXPECT_EQ(ErrorOf(text).rfind("t.csv:2:" + std::to_string(1 + 2 * column) + ": ", 0), 0u)
          << text << ErrorOf(text);
    }
  }
}

}  // namespace
}  // namespace compassd
