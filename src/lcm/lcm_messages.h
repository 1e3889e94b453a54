// compassd — conversion of the loop's telemetry records (daemon/telemetry.h)
// into the LCM messages (types/*.lcm, generated into compassd/*.hpp).
//
// The records and the messages use the same units (µs, µT, degrees, m/s²,
// ns) so conversion is a copy, field by field; what needs care:
//   * vectors and the soft-iron matrix are copied component-wise into fixed
//     arrays (the matrix row-major: soft_iron_correction[row][col]);
//   * enums are published as their stable numeric values (the .lcm constants
//     mirror HeadingQuality, HeadingInvalidReason, CalibratorMode,
//     CalibrationState; static_asserts in lcm_messages.cc keep them equal);
//   * a record from a failing sensor (sensor_ok == false) is published with
//     quality QUALITY_INVALID and invalid_reason INVALID_SENSOR_FAILED, and
//     all angles 0, whatever the solution said;
//   * an invalid heading goes out with 0° headings (as HeadingSolution
//     promises) but keeps pitch/roll/inclination (still meaningful when only
//     the heading is undefined, e.g. +Y vertical); a non-finite angle is
//     published as 0, never NaN;
//   * unsigned counters become int64_t, saturating at INT64_MAX.
// All functions are pure (no I/O); status strings aside, no allocation.
#ifndef COMPASSD_LCM_LCM_MESSAGES_H_
#define COMPASSD_LCM_LCM_MESSAGES_H_

#include <cstdint>
#include <string>

#include "compassd/calibration_t.hpp"
#include "compassd/heading_t.hpp"
#include "compassd/imu_sample.h"
#include "compassd/raw_t.hpp"
#include "compassd/status_t.hpp"
#include "daemon/telemetry.h"

namespace compassd {

// What the publisher (not the loop) adds to a status message.
struct PublisherStatistics {
  double publish_latency_p99_us = 0.0;
  double publish_latency_max_us = 0.0;
  uint64_t published_messages = 0;
  uint64_t publish_errors = 0;
  uint64_t commands_accepted = 0;
  uint64_t commands_rejected = 0;
  int64_t last_command_nonce = 0;
  // Command channel access (issue 14): status_t's fields of the same names.
  int64_t command_instance_id = 0;
  uint64_t commands_rejected_not_local = 0;
  uint64_t commands_rejected_bad_mac = 0;
  uint64_t commands_rejected_wrong_instance = 0;
  uint64_t commands_rejected_stale = 0;
  uint64_t commands_rejected_replayed = 0;
  uint64_t commands_rejected_old_version = 0;
  uint64_t commands_rejected_invalid = 0;
  int64_t last_rejected_nonce = 0;
  std::string last_command_rejection;
};

heading_t ToHeadingMessage(const HeadingRecord& record);
calibration_t ToCalibrationMessage(const CalibrationRecord& record);
status_t ToStatusMessage(const StatusRecord& record, const PublisherStatistics& publisher,
                         const std::string& version);
// sequence: raw_t.sequence (the count of raw messages sent before this one).
raw_t ToRawMessage(const ImuSample& sample, int64_t sequence = 0);

// uint64_t → int64_t for LCM (which has no unsigned types), saturating.
inline int64_t ToLcmCount(uint64_t count) {
  return count > static_cast<uint64_t>(INT64_MAX) ? INT64_MAX : static_cast<int64_t>(count);
}

}  // namespace compassd

#endif  // COMPASSD_LCM_LCM_MESSAGES_H_
