#include "daemon/watch_printer.h"

#include <cassert>
#include <cstdio>
#include <string>
#include <utility>

#include <Eigen/Core>

#include "compassd/calibration.h"
#include "daemon/realtime_loop.h"

namespace compassd {

WatchPrinter::WatchPrinter(std::unique_ptr<TelemetrySink> inner, std::FILE* out,
                           double period_s)
    : inner_(std::move(inner)),
      out_(out),
      period_us_(static_cast<int64_t>(period_s * 1e6)) {
  assert(inner_ != nullptr && out_ != nullptr && period_s > 0.0);
}

std::string WatchPrinter::FormatLine(const HeadingRecord& record,
                                     const Eigen::Matrix3d& soft_iron_correction) {
  char buffer[512];
  if (!record.sensor_ok) {
    return "sensor failing: heading invalid (re-opening; see the log on stderr)";
  }
  const HeadingSolution& h = record.heading;
  int n;
  if (h.valid()) {
    n = std::snprintf(buffer, sizeof buffer,
                      "heading %5.1f\u00b0 \u00b1 %.1f\u00b0 (true %5.1f\u00b0, declination %+.1f\u00b0 %s)"
                      "  turning %+6.1f\u00b0/s  pitch %6.1f\u00b0  roll %6.1f\u00b0",
                      h.magnetic_heading_deg, record.heading_sigma_deg, h.true_heading_deg,
                      record.declination.declination_deg,
                      record.declination.source == 1 ? "WMM" : "fixed",
                      record.heading_rate_dps, h.pitch_deg, h.roll_deg);
  } else {
    n = std::snprintf(buffer, sizeof buffer, "heading invalid (%s)",
                      std::string(ToString(h.invalid_reason)).c_str());
  }
  std::string line(buffer, n > 0 ? static_cast<std::size_t>(n) : 0);
  const Eigen::Vector3d offset_uT =
      soft_iron_correction.isIdentity(0.0)
          ? Eigen::Vector3d(record.raw.mag_device_uT - record.mag_cal_device_uT)
          : Eigen::Vector3d(record.raw.mag_device_uT -
                            soft_iron_correction.inverse() * record.mag_cal_device_uT);
  n = std::snprintf(buffer, sizeof buffer,
                    "  field %5.1f \u00b5T  %s  offset (%.1f, %.1f, %.1f) \u00b5T  conf %.2f%s",
                    record.mag_cal_device_uT.norm(),
                    std::string(ToString(record.calibration_state)).c_str(), offset_uT.x(), offset_uT.y(),
                    offset_uT.z(), record.confidence, record.disturbed ? "  DISTURBED" : "");
  if (n > 0) line.append(buffer, static_cast<std::size_t>(n));
  n = 0;
  if (record.declination.blackout) {
    n = std::snprintf(buffer, sizeof buffer, "  BLACKOUT ZONE (horizontal field < 2000 nT)");
  }
  if (n > 0) line.append(buffer, static_cast<std::size_t>(n));
  return line;
}

std::string WatchPrinter::FormatSoftIron(const SoftIronStatus& status) {
  if (status.source == SoftIronSource::kOff) return "";
  char buffer[200];
  const int n = std::snprintf(
      buffer, sizeof buffer,
      "  soft iron %s  deviation %.4f  coverage %.2f  fits %llu (%llu adopted, %llu fallbacks)",
      std::string(ToString(status.source)).c_str(), status.deviation, status.coverage,
      static_cast<unsigned long long>(status.fits),
      static_cast<unsigned long long>(status.adoptions),
      static_cast<unsigned long long>(status.fallbacks));
  return std::string(buffer, n > 0 ? static_cast<std::size_t>(n) : 0);
}

void WatchPrinter::PublishHeading(const HeadingRecord& record) {
  inner_->PublishHeading(record);
  const int64_t now_us = MonotonicMicros();
  if (printed_ && now_us - last_print_us_ < period_us_) return;
  printed_ = true;
  last_print_us_ = now_us;
  const std::string line =
      record.sensor_ok ? FormatLine(record, soft_iron_.correction) + FormatSoftIron(soft_iron_)
                       : FormatLine(record);
  std::fprintf(out_, "%s\n", line.c_str());
  std::fflush(out_);
}

void WatchPrinter::PublishCalibration(const CalibrationRecord& record) {
  inner_->PublishCalibration(record);
  soft_iron_ = record.soft_iron;
}

void WatchPrinter::PublishStatus(const StatusRecord& record) { inner_->PublishStatus(record); }

}  // namespace compassd
