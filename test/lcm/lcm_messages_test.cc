// Record → LCM message conversion, field by field, with units.
#include "lcm/lcm_messages.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

namespace compassd {
namespace {

HeadingRecord MakeHeadingRecord() {
  HeadingRecord r;
  r.utime = 1234567;
  r.raw.utime = 1234567;
  r.raw.mag_device_uT = {171.0, -60.0, 250.0};
  r.raw.accel_device_mps2 = {0.1, -0.2, 9.8};
  r.mag_cal_device_uT = {3.0, 4.0, 12.0};  // |.| = 13 µT
  r.heading.quality = HeadingQuality::kGood;
  r.heading.invalid_reason = HeadingInvalidReason::kNone;
  r.heading.magnetic_heading_deg = 123.5;
  r.heading.true_heading_deg = 126.25;
  r.heading.pitch_deg = -7.5;
  r.heading.roll_deg = 3.25;
  r.heading.inclination_deg = 64.0;
  r.magnetic_heading_raw_deg = 124.75;
  r.heading_rate_dps = -12.5;
  r.heading_sigma_deg = 0.625;
  r.calibration_state = CalibrationState::kCalibrated;
  r.disturbed = true;
  r.sensor_ok = true;
  r.confidence = 0.875;
  r.read_monotonic_us = 99;
  return r;
}

TEST(LcmMessages, HeadingCopiesEveryFieldInItsUnit) {
  const heading_t m = ToHeadingMessage(MakeHeadingRecord());
  EXPECT_EQ(m.utime, 1234567);  // µs, unchanged
  EXPECT_DOUBLE_EQ(m.magnetic_heading_deg, 123.5);
  EXPECT_DOUBLE_EQ(m.true_heading_deg, 126.25);
  EXPECT_DOUBLE_EQ(m.magnetic_heading_raw_deg, 124.75);  // per sample, before the filter
  EXPECT_DOUBLE_EQ(m.heading_rate_dps, -12.5);           // deg/s, + clockwise
  EXPECT_DOUBLE_EQ(m.heading_sigma_deg, 0.625);          // deg, 1σ
  EXPECT_DOUBLE_EQ(m.pitch_deg, -7.5);
  EXPECT_DOUBLE_EQ(m.roll_deg, 3.25);
  EXPECT_DOUBLE_EQ(m.inclination_deg, 64.0);
  EXPECT_DOUBLE_EQ(m.mag_cal_device_uT[0], 3.0);  // µT, device x, y, z in order
  EXPECT_DOUBLE_EQ(m.mag_cal_device_uT[1], 4.0);
  EXPECT_DOUBLE_EQ(m.mag_cal_device_uT[2], 12.0);
  EXPECT_DOUBLE_EQ(m.field_magnitude_uT, 13.0);
  EXPECT_EQ(m.quality, +heading_t::QUALITY_GOOD);
  EXPECT_EQ(m.invalid_reason, +heading_t::INVALID_NONE);
  EXPECT_EQ(m.calibration_state, +calibration_t::STATE_CALIBRATED);
  EXPECT_TRUE(m.disturbed);
  EXPECT_TRUE(m.sensor_ok);
  EXPECT_DOUBLE_EQ(m.confidence, 0.875);
}

TEST(LcmMessages, HeadingAndStatusCarryTheDeclinationAndItsSource) {
  HeadingRecord record;
  record.declination.declination_deg = 4.25;
  record.declination.source = 1;
  record.declination.blackout = true;
  const heading_t heading = ToHeadingMessage(record);
  EXPECT_EQ(heading.declination_deg, 4.25);
  EXPECT_EQ(heading.declination_source, int8_t{heading_t::DECLINATION_WMM});
  EXPECT_TRUE(heading.blackout_zone);
  StatusRecord status;
  status.declination = record.declination;
  const status_t message = ToStatusMessage(status, PublisherStatistics{}, "x");
  EXPECT_EQ(message.declination_deg, 4.25);
  EXPECT_EQ(message.declination_source, int8_t{heading_t::DECLINATION_WMM});
  EXPECT_TRUE(message.blackout_zone);
  EXPECT_EQ(ToHeadingMessage(HeadingRecord{}).declination_source, int8_t{heading_t::DECLINATION_FIXED});
}

TEST(LcmMessages, HeadingEnumsKeepTheirStableValues) {
  HeadingRecord r = MakeHeadingRecord();
  r.heading.quality = HeadingQuality::kAccelerating;
  r.calibration_state = CalibrationState::kDisturbed;
  heading_t m = ToHeadingMessage(r);
  EXPECT_EQ(m.quality, 1);
  EXPECT_EQ(m.calibration_state, 3);
  r.calibration_state = CalibrationState::kConverging;
  EXPECT_EQ(ToHeadingMessage(r).calibration_state, 1);
  r.calibration_state = CalibrationState::kUncalibrated;
  EXPECT_EQ(ToHeadingMessage(r).calibration_state, 0);
}

TEST(LcmMessages, InvalidHeadingHasZeroAnglesButKeepsTilt) {
  HeadingRecord r = MakeHeadingRecord();
  r.heading.quality = HeadingQuality::kInvalid;
  r.heading.invalid_reason = HeadingInvalidReason::kVertical;
  r.heading.magnetic_heading_deg = 200.0;  // must not leak out
  r.heading.true_heading_deg = 202.0;
  r.heading.pitch_deg = 88.0;
  const heading_t m = ToHeadingMessage(r);
  EXPECT_EQ(m.quality, +heading_t::QUALITY_INVALID);
  EXPECT_EQ(m.invalid_reason, +heading_t::INVALID_VERTICAL);
  EXPECT_EQ(m.magnetic_heading_deg, 0.0);
  EXPECT_EQ(m.true_heading_deg, 0.0);
  EXPECT_EQ(m.magnetic_heading_raw_deg, 0.0);
  EXPECT_EQ(m.heading_rate_dps, 0.0);
  EXPECT_EQ(m.heading_sigma_deg, 0.0);
  EXPECT_DOUBLE_EQ(m.pitch_deg, 88.0);
}

TEST(LcmMessages, FailingSensorIsInvalidWithItsOwnReason) {
  HeadingRecord r = MakeHeadingRecord();
  r.sensor_ok = false;
  const heading_t m = ToHeadingMessage(r);
  EXPECT_FALSE(m.sensor_ok);
  EXPECT_EQ(m.quality, +heading_t::QUALITY_INVALID);
  EXPECT_EQ(m.invalid_reason, +heading_t::INVALID_SENSOR_FAILED);
  EXPECT_EQ(m.magnetic_heading_deg, 0.0);
  EXPECT_EQ(m.pitch_deg, 0.0);
  EXPECT_EQ(m.roll_deg, 0.0);
}

TEST(LcmMessages, NonFiniteAnglesNeverGoOut) {
  HeadingRecord r = MakeHeadingRecord();
  r.heading.magnetic_heading_deg = std::numeric_limits<double>::quiet_NaN();
  r.heading.roll_deg = std::numeric_limits<double>::infinity();
  r.heading_rate_dps = std::numeric_limits<double>::infinity();
  r.heading_sigma_deg = std::numeric_limits<double>::quiet_NaN();
  const heading_t m = ToHeadingMessage(r);
  EXPECT_EQ(m.magnetic_heading_deg, 0.0);
  EXPECT_EQ(m.roll_deg, 0.0);
  EXPECT_EQ(m.heading_rate_dps, 0.0);
  EXPECT_EQ(m.heading_sigma_deg, 0.0);
}

TEST(LcmMessages, CalibrationCopiesEveryField) {
  CalibrationRecord r;
  r.utime = 42;
  r.mode = CalibratorMode::kBuffered;
  r.estimate.offset_uT = {152.0, -87.0, 231.0};
  r.estimate.field_uT = 48.5;
  r.estimate.offset_sigma_uT = {0.1, 0.2, 0.3};
  r.estimate.soft_iron_correction << 1, 2, 3, 4, 5, 6, 7, 8, 9;
  r.estimate.residual_rms_uT = 0.9;
  r.estimate.confidence = 0.5;
  r.estimate.state = CalibrationState::kConverging;
  r.estimate.accepted_samples = 1000;
  r.estimate.rejected_samples = 12;
  r.estimate.skipped_samples = std::numeric_limits<uint64_t>::max();  // saturates
  r.cost.fits = 7;
  r.cost.last_fit_cpu_ns = 12345.0;
  r.cost.total_fit_cpu_ns = 99999.0;
  r.update_ns_per_sample = 250.0;
  const calibration_t m = ToCalibrationMessage(r);
  EXPECT_EQ(m.utime, 42);
  EXPECT_EQ(m.mode, +calibration_t::MODE_BUFFERED);
  EXPECT_DOUBLE_EQ(m.offset_uT[0], 152.0);
  EXPECT_DOUBLE_EQ(m.offset_uT[1], -87.0);
  EXPECT_DOUBLE_EQ(m.offset_uT[2], 231.0);
  EXPECT_DOUBLE_EQ(m.field_uT, 48.5);
  EXPECT_DOUBLE_EQ(m.offset_sigma_uT[0], 0.1);
  EXPECT_DOUBLE_EQ(m.offset_sigma_uT[1], 0.2);
  EXPECT_DOUBLE_EQ(m.offset_sigma_uT[2], 0.3);
  for (int row = 0; row < 3; ++row) {
    for (int col = 0; col < 3; ++col) {
      EXPECT_DOUBLE_EQ(m.soft_iron_correction[row][col], 3 * row + col + 1) << row << "," << col;
    }
  }
  EXPECT_DOUBLE_EQ(m.residual_rms_uT, 0.9);
  EXPECT_DOUBLE_EQ(m.confidence, 0.5);
  EXPECT_EQ(m.state, +calibration_t::STATE_CONVERGING);
  EXPECT_EQ(m.accepted_samples, 1000);
  EXPECT_EQ(m.rejected_samples, 12);
  EXPECT_EQ(m.skipped_samples, std::numeric_limits<int64_t>::max());
  EXPECT_EQ(m.fits, 7);
  EXPECT_DOUBLE_EQ(m.last_fit_cpu_ns, 12345.0);
  EXPECT_DOUBLE_EQ(m.total_fit_cpu_ns, 99999.0);
  EXPECT_DOUBLE_EQ(m.update_ns_per_sample, 250.0);
}

TEST(LcmMessages, StatusCombinesLoopAndPublisherNumbers) {
  StatusRecord r;
  r.utime = 7;
  r.loop_rate_hz = 99.5;
  r.loop_jitter_p99_us = 35.0;
  r.overruns = 2;
  r.samples = 10000;
  r.sensor_errors = 3;
  r.rejected_samples = 4;
  r.sensor_ok = false;
  r.uptime_s = 100.25;
  r.cpu_percent = 1.5;
  PublisherStatistics p;
  p.publish_latency_p99_us = 60.0;
  p.publish_latency_max_us = 180.0;
  p.published_messages = 555;
  p.publish_errors = 1;
  p.commands_accepted = 2;
  p.commands_rejected = 9;
  p.last_command_nonce = -77;
  const status_t m = ToStatusMessage(r, p, "0.1.0");
  EXPECT_EQ(m.utime, 7);
  EXPECT_DOUBLE_EQ(m.loop_rate_hz, 99.5);
  EXPECT_DOUBLE_EQ(m.loop_jitter_p99_us, 35.0);
  EXPECT_EQ(m.overruns, 2);
  EXPECT_EQ(m.samples, 10000);
  EXPECT_EQ(m.sensor_errors, 3);
  EXPECT_EQ(m.rejected_samples, 4);
  EXPECT_FALSE(m.sensor_ok);
  EXPECT_DOUBLE_EQ(m.uptime_s, 100.25);
  EXPECT_DOUBLE_EQ(m.cpu_percent, 1.5);
  EXPECT_DOUBLE_EQ(m.publish_latency_p99_us, 60.0);
  EXPECT_DOUBLE_EQ(m.publish_latency_max_us, 180.0);
  EXPECT_EQ(m.published_messages, 555);
  EXPECT_EQ(m.publish_errors, 1);
  EXPECT_EQ(m.commands_accepted, 2);
  EXPECT_EQ(m.commands_rejected, 9);
  EXPECT_EQ(m.last_command_nonce, -77);
  EXPECT_EQ(m.version, "0.1.0");
}

TEST(LcmMessages, RawCopiesDeviceFrameVectors) {
  ImuSample s;
  s.utime = 5;
  s.mag_device_uT = {1.0, 2.0, 3.0};
  s.accel_device_mps2 = {-0.5, 0.25, 9.81};
  const raw_t m = ToRawMessage(s);
  EXPECT_EQ(m.utime, 5);
  EXPECT_DOUBLE_EQ(m.mag_device_uT[0], 1.0);
  EXPECT_DOUBLE_EQ(m.mag_device_uT[1], 2.0);
  EXPECT_DOUBLE_EQ(m.mag_device_uT[2], 3.0);
  EXPECT_DOUBLE_EQ(m.accel_device_mps2[0], -0.5);
  EXPECT_DOUBLE_EQ(m.accel_device_mps2[1], 0.25);
  EXPECT_DOUBLE_EQ(m.accel_device_mps2[2], 9.81);
  EXPECT_EQ(m.sequence, 0);
  EXPECT_EQ(ToRawMessage(s, 42).sequence, 42);  // the publisher's count (lost samples show)
}

TEST(LcmMessages, EncodeDecodeRoundTrip) {
  const heading_t m = ToHeadingMessage(MakeHeadingRecord());
  std::vector<uint8_t> buffer(static_cast<size_t>(m.getEncodedSize()));
  ASSERT_EQ(m.encode(buffer.data(), 0, static_cast<int>(buffer.size())),
            static_cast<int>(buffer.size()));
  heading_t back{};
  ASSERT_EQ(back.decode(buffer.data(), 0, static_cast<int>(buffer.size())),
            static_cast<int>(buffer.size()));
  EXPECT_DOUBLE_EQ(back.magnetic_heading_deg, 123.5);
  EXPECT_DOUBLE_EQ(back.mag_cal_device_uT[2], 12.0);
  EXPECT_TRUE(back.disturbed);
}

}  // namespace
}  // namespace compassd
