// compassd — where the publisher thread hands the loop's records.
//
// The realtime loop knows nothing of LCM: it fills plain records
// (telemetry.h) into lock-free queues, and the publisher thread drains them
// into a TelemetrySink. The LCM implementation adapts compassd_lcm's
// LcmPublisher; without the lcm module the daemon uses NullTelemetrySink.
// Called from the one publisher thread only; may allocate and block.
#ifndef COMPASSD_DAEMON_TELEMETRY_SINK_H_
#define COMPASSD_DAEMON_TELEMETRY_SINK_H_

#include "daemon/telemetry.h"

namespace compassd {

class TelemetrySink {
 public:
  virtual ~TelemetrySink() = default;
  virtual void PublishHeading(const HeadingRecord& record) = 0;
  virtual void PublishCalibration(const CalibrationRecord& record) = 0;
  virtual void PublishStatus(const StatusRecord& record) = 0;
};

class NullTelemetrySink final : public TelemetrySink {
 public:
  void PublishHeading(const HeadingRecord&) override {}
  void PublishCalibration(const CalibrationRecord&) override {}
  void PublishStatus(const StatusRecord&) override {}
};

}  // namespace compassd

#endif  // COMPASSD_DAEMON_TELEMETRY_SINK_H_
