// compassd — what the realtime loop hands to the publishing side.
//
// Plain, trivially copyable records: the loop fills them without allocating
// and pushes them through a bounded lock-free queue; the publisher thread
// turns them into LCM messages (src/lcm). The loop knows nothing of LCM;
// the LCM code knows nothing of the loop.
#ifndef COMPASSD_DAEMON_TELEMETRY_H_
#define COMPASSD_DAEMON_TELEMETRY_H_

#include <cstdint>

#include <Eigen/Core>

#include "compassd/calibration.h"
#include "compassd/heading_solver.h"
#include "compassd/imu_sample.h"

namespace compassd {

// One per processed sample.
struct HeadingRecord {
  int64_t utime = 0;                  // sample time, µs
  ImuSample raw;                      // device frame (mount matrix applied), offset included
  Eigen::Vector3d mag_cal_device_uT = Eigen::Vector3d::Zero();  // corrected field
  HeadingSolution heading;
  CalibrationState calibration_state = CalibrationState::kUncalibrated;
  bool disturbed = false;             // this sample did not fit the sphere
  bool sensor_ok = true;              // false while the sensor is failing (heading invalid)
  double confidence = 0.0;            // calibration confidence [0, 1]
  int64_t publish_deadline_utime = 0; // CLOCK_MONOTONIC µs when the loop queued it (latency)
};

// Calibration snapshot, at the calibration publish rate.
struct CalibrationRecord {
  int64_t utime = 0;
  CalibratorMode mode = CalibratorMode::kRls;
  CalibrationEstimate estimate;
  CalibratorCost cost;
  double update_ns_per_sample = 0.0;  // mean wall time of AddSample over the last period
};

// Loop health, at the status publish rate.
struct StatusRecord {
  int64_t utime = 0;
  double loop_rate_hz = 0.0;          // achieved
  double loop_jitter_p99_us = 0.0;    // wake-up lateness p99 over the last period
  uint64_t overruns = 0;              // deadline misses since start
  uint64_t samples = 0;               // samples processed since start
  uint64_t sensor_errors = 0;         // failed reads since start
  uint64_t rejected_samples = 0;      // unusable samples (saturated, stuck, non-finite)
  bool sensor_ok = true;
  double uptime_s = 0.0;
  double cpu_percent = 0.0;           // process CPU over the last period, % of one core
};

}  // namespace compassd

#endif  // COMPASSD_DAEMON_TELEMETRY_H_
