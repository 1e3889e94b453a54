// compassd — `compassd --watch`: live heading in the terminal.
//
// WatchPrinter is a TelemetrySink decorator: every record goes on to the
// wrapped sink (LCM) unchanged, and at most one heading record per
// `period_s` of wall time (CLOCK_MONOTONIC) is also printed as one
// human-readable line to `out` (stdout; log lines stay on stderr):
//
//   heading 123.4° (true 125.6°)  pitch  -3.1°  roll  12.0°  field 48.1 µT
//     calibrated  offset (45.0, -30.0, 80.0) µT  conf 0.97  [disturbed]
//
// (one line; "field" is |corrected field|, "offset" = raw − W⁻¹ · corrected,
// the hard-iron offset the calibrator applied to that sample, W the
// soft-iron correction of the latest calibration record). With
// the soft-iron stage ([calibration.soft_iron]) the line ends with its
// state from the latest calibration record (FormatSoftIron):
//
//     soft iron learnt  deviation 0.0342  coverage 0.42  fits 3 (1 adopted, 0 fallbacks)
//
// (W's source: identity / learnt / known; deviation ‖W/∛det W − I‖_F;
// coverage the share of direction bins holding samples; nothing is added
// without the stage). While the heading
// is invalid the line says why; while the sensor fails it says so.
//
// Runs on the publisher thread only (TelemetrySink contract), never on the
// realtime loop: it may format, write and flush. A write error on `out`
// (e.g. a closed pipe) is ignored — the daemon's job is publishing.
#ifndef COMPASSD_DAEMON_WATCH_PRINTER_H_
#define COMPASSD_DAEMON_WATCH_PRINTER_H_

#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>

#include <Eigen/Core>
#include <Eigen/LU>

#include "compassd/soft_iron_status.h"
#include "daemon/telemetry_sink.h"

namespace compassd {

class WatchPrinter final : public TelemetrySink {
 public:
  // `inner` must not be null; `out` is not owned; `period_s` > 0.
  WatchPrinter(std::unique_ptr<TelemetrySink> inner, std::FILE* out, double period_s = 0.5);

  void PublishHeading(const HeadingRecord& record) override;
  void PublishCalibration(const CalibrationRecord& record) override;
  void PublishStatus(const StatusRecord& record) override;

  // The line printed for `record` (without the newline); public for tests.
  // `soft_iron_correction` is the W the record was corrected with (the
  // offset shown is raw − W⁻¹ · corrected).
  static std::string FormatLine(const HeadingRecord& record,
                                const Eigen::Matrix3d& soft_iron_correction =
                                    Eigen::Matrix3d::Identity());
  // The soft-iron part ("" when the stage is off); public for tests.
  static std::string FormatSoftIron(const SoftIronStatus& status);

 private:
  std::unique_ptr<TelemetrySink> inner_;
  std::FILE* out_;
  int64_t period_us_;
  int64_t last_print_us_ = 0;
  bool printed_ = false;
  SoftIronStatus soft_iron_;  // of the latest calibration record
};

}  // namespace compassd

#endif  // COMPASSD_DAEMON_WATCH_PRINTER_H_
