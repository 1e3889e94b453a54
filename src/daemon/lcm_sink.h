// compassd — the TelemetrySink that publishes over LCM (compassd_lcm's
// LcmPublisher: heading_t, calibration_t, status_t, raw_t when enabled).
// Built only when the lcm module is part of the build.
#ifndef COMPASSD_DAEMON_LCM_SINK_H_
#define COMPASSD_DAEMON_LCM_SINK_H_

#include <memory>
#include <string>

#include "config/config.h"
#include "daemon/telemetry_sink.h"

namespace compassd {

// Returns nullptr with *error (naming the URL and the fix) if LCM cannot be
// set up, e.g. no multicast route.
std::unique_ptr<TelemetrySink> MakeLcmSink(const LcmConfig& config, std::string* error);

}  // namespace compassd

#endif  // COMPASSD_DAEMON_LCM_SINK_H_
