#include "lcm/lcm_messages.h"

#include <cmath>

namespace compassd {
namespace {

// The .lcm constants are the published meaning of the enums: keep them equal.
static_assert(heading_t::QUALITY_INVALID == static_cast<int>(HeadingQuality::kInvalid));
static_assert(heading_t::QUALITY_ACCELERATING == static_cast<int>(HeadingQuality::kAccelerating));
static_assert(heading_t::QUALITY_GOOD == static_cast<int>(HeadingQuality::kGood));
static_assert(heading_t::INVALID_NONE == static_cast<int>(HeadingInvalidReason::kNone));
static_assert(heading_t::INVALID_NON_FINITE == static_cast<int>(HeadingInvalidReason::kNonFinite));
static_assert(heading_t::INVALID_FREE_FALL == static_cast<int>(HeadingInvalidReason::kFreeFall));
static_assert(heading_t::INVALID_VERTICAL == static_cast<int>(HeadingInvalidReason::kVertical));
static_assert(heading_t::INVALID_NO_HORIZONTAL_FIELD ==
              static_cast<int>(HeadingInvalidReason::kNoHorizontalField));
static_assert(calibration_t::MODE_RLS == static_cast<int>(CalibratorMode::kRls));
static_assert(calibration_t::MODE_BUFFERED == static_cast<int>(CalibratorMode::kBuffered));
static_assert(calibration_t::STATE_UNCALIBRATED ==
              static_cast<int>(CalibrationState::kUncalibrated));
static_assert(calibration_t::STATE_CONVERGING == static_cast<int>(CalibrationState::kConverging));
static_assert(calibration_t::STATE_CALIBRATED == static_cast<int>(CalibrationState::kCalibrated));
static_assert(calibration_t::STATE_DISTURBED == static_cast<int>(CalibrationState::kDisturbed));
static_assert(calibration_t::SOFT_IRON_OFF == static_cast<int>(SoftIronSource::kOff));
static_assert(calibration_t::SOFT_IRON_IDENTITY == static_cast<int>(SoftIronSource::kIdentity));
static_assert(calibration_t::SOFT_IRON_LEARNT == static_cast<int>(SoftIronSource::kLearnt));
static_assert(calibration_t::SOFT_IRON_KNOWN == static_cast<int>(SoftIronSource::kKnown));

void CopyVector(const Eigen::Vector3d& v, double out[3]) {
  for (int i = 0; i < 3; ++i) out[i] = v[i];
}

double FiniteOrZero(double x) { return std::isfinite(x) ? x : 0.0; }

}  // namespace

heading_t ToHeadingMessage(const HeadingRecord& record) {
  heading_t msg{};
  msg.utime = record.utime;
  const HeadingSolution& h = record.heading;
  const bool valid = record.sensor_ok && h.valid();
  msg.quality = static_cast<int8_t>(record.sensor_ok ? h.quality : HeadingQuality::kInvalid);
  msg.invalid_reason = record.sensor_ok ? static_cast<int8_t>(h.invalid_reason)
                                        : heading_t::INVALID_SENSOR_FAILED;
  msg.magnetic_heading_deg = valid ? FiniteOrZero(h.magnetic_heading_deg) : 0.0;
  msg.true_heading_deg = valid ? FiniteOrZero(h.true_heading_deg) : 0.0;
  msg.magnetic_heading_raw_deg = valid ? FiniteOrZero(record.magnetic_heading_raw_deg) : 0.0;
  msg.heading_rate_dps = valid ? FiniteOrZero(record.heading_rate_dps) : 0.0;
  msg.heading_sigma_deg = valid ? FiniteOrZero(record.heading_sigma_deg) : 0.0;
  // Tilt stays meaningful when only the heading is undefined (+Y vertical).
  msg.pitch_deg = record.sensor_ok ? FiniteOrZero(h.pitch_deg) : 0.0;
  msg.roll_deg = record.sensor_ok ? FiniteOrZero(h.roll_deg) : 0.0;
  msg.inclination_deg = record.sensor_ok ? FiniteOrZero(h.inclination_deg) : 0.0;
  CopyVector(record.mag_cal_device_uT, msg.mag_cal_device_uT);
  msg.field_magnitude_uT = record.mag_cal_device_uT.norm();
  msg.calibration_state = static_cast<int8_t>(record.calibration_state);
  msg.disturbed = record.disturbed;
  msg.sensor_ok = record.sensor_ok;
  msg.confidence = record.confidence;
  msg.declination_deg = record.declination.declination_deg;
  msg.declination_source = static_cast<int8_t>(record.declination.source);
  msg.blackout_zone = record.declination.blackout;
  return msg;
}

calibration_t ToCalibrationMessage(const CalibrationRecord& record) {
  calibration_t msg{};
  const CalibrationEstimate& e = record.estimate;
  msg.utime = record.utime;
  CopyVector(e.offset_uT, msg.offset_uT);
  msg.field_uT = e.field_uT;
  CopyVector(e.offset_sigma_uT, msg.offset_sigma_uT);
  for (int row = 0; row < 3; ++row) {
    for (int col = 0; col < 3; ++col) msg.soft_iron_correction[row][col] = e.soft_iron_correction(row, col);
  }
  msg.confidence = e.confidence;
  msg.residual_rms_uT = e.residual_rms_uT;
  msg.mode = static_cast<int8_t>(record.mode);
  msg.state = static_cast<int8_t>(e.state);
  msg.accepted_samples = ToLcmCount(e.accepted_samples);
  msg.rejected_samples = ToLcmCount(e.rejected_samples);
  msg.skipped_samples = ToLcmCount(e.skipped_samples);
  msg.update_ns_per_sample = record.update_ns_per_sample;
  msg.fits = ToLcmCount(record.cost.fits);
  msg.last_fit_cpu_ns = record.cost.last_fit_cpu_ns;
  msg.total_fit_cpu_ns = record.cost.total_fit_cpu_ns;
  const SoftIronStatus& soft = record.soft_iron;
  msg.soft_iron_source = static_cast<int8_t>(soft.source);
  msg.soft_iron_coverage = FiniteOrZero(soft.coverage);
  msg.soft_iron_deviation = FiniteOrZero(soft.deviation);
  msg.soft_iron_fits = ToLcmCount(soft.fits);
  msg.soft_iron_adoptions = ToLcmCount(soft.adoptions);
  msg.soft_iron_fallbacks = ToLcmCount(soft.fallbacks);
  msg.soft_iron_fit_cpu_ns = FiniteOrZero(soft.fit_cpu_ns);
  return msg;
}

status_t ToStatusMessage(const StatusRecord& record, const PublisherStatistics& publisher,
                         const std::string& version) {
  status_t msg{};
  msg.utime = record.utime;
  msg.loop_rate_hz = record.loop_rate_hz;
  msg.loop_jitter_p99_us = record.loop_jitter_p99_us;
  msg.overruns = ToLcmCount(record.overruns);
  msg.samples = ToLcmCount(record.samples);
  msg.sensor_errors = ToLcmCount(record.sensor_errors);
  msg.rejected_samples = ToLcmCount(record.rejected_samples);
  msg.sensor_ok = record.sensor_ok;
  msg.uptime_s = record.uptime_s;
  msg.cpu_percent = record.cpu_percent;
  msg.publish_latency_p99_us = publisher.publish_latency_p99_us;
  msg.publish_latency_max_us = publisher.publish_latency_max_us;
  msg.published_messages = ToLcmCount(publisher.published_messages);
  msg.publish_errors = ToLcmCount(publisher.publish_errors);
  msg.commands_accepted = ToLcmCount(publisher.commands_accepted);
  msg.commands_rejected = ToLcmCount(publisher.commands_rejected);
  msg.last_command_nonce = publisher.last_command_nonce;
  msg.command_instance_id = publisher.command_instance_id;
  msg.commands_rejected_not_local = ToLcmCount(publisher.commands_rejected_not_local);
  msg.commands_rejected_bad_mac = ToLcmCount(publisher.commands_rejected_bad_mac);
  msg.commands_rejected_wrong_instance = ToLcmCount(publisher.commands_rejected_wrong_instance);
  msg.commands_rejected_stale = ToLcmCount(publisher.commands_rejected_stale);
  msg.commands_rejected_replayed = ToLcmCount(publisher.commands_rejected_replayed);
  msg.commands_rejected_old_version = ToLcmCount(publisher.commands_rejected_old_version);
  msg.commands_rejected_invalid = ToLcmCount(publisher.commands_rejected_invalid);
  msg.last_rejected_nonce = publisher.last_rejected_nonce;
  msg.last_command_rejection = publisher.last_command_rejection;
  msg.version = version;
  msg.declination_deg = record.declination.declination_deg;
  msg.declination_source = static_cast<int8_t>(record.declination.source);
  msg.blackout_zone = record.declination.blackout;
  msg.inclination_check = static_cast<int8_t>(record.inclination.state);
  msg.inclination_measured_deg = record.inclination.measured_deg;
  msg.inclination_model_deg = record.inclination.model_deg;
  msg.inclination_allowed_deg = record.inclination.allowed_deg;
  return msg;
}

raw_t ToRawMessage(const ImuSample& sample, int64_t sequence) {
  raw_t msg{};
  msg.utime = sample.utime;
  msg.sequence = sequence;
  CopyVector(sample.mag_device_uT, msg.mag_device_uT);
  CopyVector(sample.accel_device_mps2, msg.accel_device_mps2);
  return msg;
}

}  // namespace compassd
