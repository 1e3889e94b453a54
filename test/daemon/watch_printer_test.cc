// WatchPrinter (compassd --watch): every record reaches the wrapped sink,
// at most one line per period is printed, and the line says what it must.
#include "daemon/watch_printer.h"

#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace compassd {
namespace {

struct CountingSink final : TelemetrySink {
  int headings = 0, calibrations = 0, statuses = 0;
  void PublishHeading(const HeadingRecord&) override { ++headings; }
  void PublishCalibration(const CalibrationRecord&) override { ++calibrations; }
  void PublishStatus(const StatusRecord&) override { ++statuses; }
};

HeadingRecord ValidRecord() {
  HeadingRecord r;
  r.raw.mag_device_uT = Eigen::Vector3d(45.0 + 20.0, -30.0, 80.0 - 44.0);
  r.mag_cal_device_uT = Eigen::Vector3d(20.0, 0.0, -44.0);
  r.heading.quality = HeadingQuality::kGood;
  r.heading.magnetic_heading_deg = 123.44;
  r.heading.true_heading_deg = 125.56;
  r.heading.pitch_deg = -3.1;
  r.heading.roll_deg = 12.0;
  r.heading_sigma_deg = 0.46;
  r.heading_rate_dps = -2.25;
  r.calibration_state = CalibrationState::kCalibrated;
  r.confidence = 0.97;
  r.declination.declination_deg = 2.12;
  r.declination.source = 1;  // the World Magnetic Model
  return r;
}

TEST(WatchPrinterTest, LineNamesHeadingAttitudeFieldStateOffsetConfidence) {
  const std::string line = WatchPrinter::FormatLine(ValidRecord());
  EXPECT_EQ(line,
            "heading 123.4\u00b0 \u00b1 0.5\u00b0 (true 125.6\u00b0, declination +2.1\u00b0 WMM)  "
            "turning   -2.2\u00b0/s  "
            "pitch   -3.1\u00b0  roll   12.0\u00b0  "
            "field  48.3 \u00b5T  calibrated  offset (45.0, -30.0, 80.0) \u00b5T  conf 0.97");
  HeadingRecord disturbed = ValidRecord();
  disturbed.disturbed = true;
  EXPECT_NE(WatchPrinter::FormatLine(disturbed).find("DISTURBED"), std::string::npos);
  EXPECT_EQ(WatchPrinter::FormatLine(disturbed).find("BLACKOUT"), std::string::npos);
  HeadingRecord fixed = ValidRecord();
  fixed.declination.source = 0;
  EXPECT_NE(WatchPrinter::FormatLine(fixed).find("declination +2.1\u00b0 fixed)"), std::string::npos);
  HeadingRecord polar = ValidRecord();
  polar.declination.blackout = true;
  EXPECT_NE(WatchPrinter::FormatLine(polar).find("BLACKOUT ZONE (horizontal field < 2000 nT)"),
            std::string::npos);
}

TEST(WatchPrinterTest, InvalidHeadingAndFailingSensorSaySo) {
  HeadingRecord invalid = ValidRecord();
  invalid.heading.quality = HeadingQuality::kInvalid;
  invalid.heading.invalid_reason = HeadingInvalidReason::kFreeFall;
  EXPECT_EQ(WatchPrinter::FormatLine(invalid).rfind("heading invalid (free fall)", 0), 0u);
  HeadingRecord failing = ValidRecord();
  failing.sensor_ok = false;
  EXPECT_EQ(WatchPrinter::FormatLine(failing).rfind("sensor failing", 0), 0u);
}

TEST(WatchPrinterTest, ForwardsEveryRecordPrintsAtMostOneLinePerPeriod) {
  std::FILE* out = std::tmpfile();
  ASSERT_NE(out, nullptr);
  auto counting = std::make_unique<CountingSink>();
  CountingSink* sink = counting.get();
  {
    WatchPrinter printer(std::move(counting), out, /*period_s=*/60.0);
    for (int i = 0; i < 100; ++i) printer.PublishHeading(ValidRecord());
    printer.PublishCalibration(CalibrationRecord{});
    printer.PublishStatus(StatusRecord{});
    EXPECT_EQ(sink->headings, 100);
    EXPECT_EQ(sink->calibrations, 1);
    EXPECT_EQ(sink->statuses, 1);
  }
  std::rewind(out);
  int lines = 0;
  for (int c; (c = std::fgetc(out)) != EOF;) lines += c == '\n';
  std::fclose(out);
  EXPECT_EQ(lines, 1) << "the first heading, then none within the period";
}

// The soft-iron stage's state (issue 10): W's source, deviation, coverage,
// fit counters from the latest calibration record, at the end of the line;
// nothing without the stage.
TEST(WatchPrinterTest, SoftIronStateFromTheLatestCalibrationRecord) {
  SoftIronStatus off;
  EXPECT_EQ(WatchPrinter::FormatSoftIron(off), "");
  SoftIronStatus learnt;
  learnt.source = SoftIronSource::kLearnt;
  learnt.deviation = 0.0342;
  learnt.coverage = 0.421;
  learnt.fits = 3;
  learnt.adoptions = 1;
  learnt.fallbacks = 0;
  EXPECT_EQ(WatchPrinter::FormatSoftIron(learnt),
            "  soft iron learnt  deviation 0.0342  coverage 0.42  fits 3 (1 adopted, 0 fallbacks)");

  std::FILE* out = std::tmpfile();
  ASSERT_NE(out, nullptr);
  {
    WatchPrinter printer(std::make_unique<CountingSink>(), out, /*period_s=*/1e-9);
    printer.PublishHeading(ValidRecord());  // before any calibration record: none
    CalibrationRecord calibration;
    calibration.soft_iron = learnt;
    printer.PublishCalibration(calibration);
    printer.PublishHeading(ValidRecord());
    calibration.soft_iron.source = SoftIronSource::kKnown;
    printer.PublishCalibration(calibration);
    printer.PublishHeading(ValidRecord());
  }
  std::rewind(out);
  std::string text;
  for (int c; (c = std::fgetc(out)) != EOF;) text += static_cast<char>(c);
  std::fclose(out);
  std::vector<std::string> lines;
  for (std::size_t pos = 0; pos < text.size();) {
    const std::size_t nl = text.find('\n', pos);
    lines.push_back(text.substr(pos, nl - pos));
    pos = nl + 1;
  }
  ASSERT_EQ(lines.size(), 3u) << text;
  EXPECT_EQ(lines[0].find("soft iron"), std::string::npos) << lines[0];
  EXPECT_NE(lines[1].find("  soft iron learnt  deviation 0.0342  coverage 0.42  fits 3 "
                          "(1 adopted, 0 fallbacks)"),
            std::string::npos)
      << lines[1];
  EXPECT_NE(lines[2].find("soft iron known"), std::string::npos) << lines[2];
}

// With a soft-iron correction the offset shown is still c: raw − W⁻¹ · corrected.
TEST(WatchPrinterTest, OffsetUndoesTheSoftIronCorrection) {
  Eigen::Matrix3d w;
  w << 1.05, 0.02, 0.0, 0.02, 0.97, 0.01, 0.0, 0.01, 1.0;
  w /= std::cbrt(w.determinant());
  const Eigen::Vector3d offset(45.0, -30.0, 80.0), raw(65.0, -30.0, 36.0);
  HeadingRecord r = ValidRecord();
  r.raw.mag_device_uT = raw;
  r.mag_cal_device_uT = w * (raw - offset);
  EXPECT_NE(WatchPrinter::FormatLine(r, w).find("offset (45.0, -30.0, 80.0)"), std::string::npos)
      << WatchPrinter::FormatLine(r, w);
}

}  // namespace
}  // namespace compassd
