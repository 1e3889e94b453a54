// compassd — what the realtime loop hands to the publishing side.
//
// Plain, trivially copyable records: the loop fills them without allocating
// and pushes them through bounded lock-free queues; the publisher thread
// turns them into LCM messages (src/lcm). Headings may instead be handed to
// a RealtimeHeadingSink on the loop thread itself (telemetry_sink.h). The
// loop knows nothing of LCM; the LCM code knows nothing of the loop.
#ifndef COMPASSD_DAEMON_TELEMETRY_H_
#define COMPASSD_DAEMON_TELEMETRY_H_

#include <cstdint>

#include <Eigen/Core>

#include "compassd/calibration.h"
#include "compassd/heading_solver.h"
#include "compassd/imu_sample.h"
#include "compassd/soft_iron_status.h"

namespace compassd {

// The declination in use (geomag/true_north.h), resolved once at start-up
// and on reload, carried unchanged in every heading and status record.
struct DeclinationRecord {
  double declination_deg = 0.0;  // true = magnetic + this, east positive
  uint8_t source = 0;            // DeclinationSource: 0 fixed, 1 World Magnetic Model
  bool blackout = false;         // the model's H < 2000 nT here: no usable compass heading
  double model_inclination_deg = 0.0;  // the model's inclination here, degrees (0 when fixed)
};

// The inclination check (compassd/inclination_monitor.h) at a status.
struct InclinationRecord {
  uint8_t state = 0;                 // InclinationCheckState: 0 off, 1 pending, 2 agrees, 3 contradicts
  double measured_deg = 0.0;         // averaged dip of the calibrated field (NaN: none judged yet)
  double model_deg = 0.0;            // the model's inclination
  double allowed_deg = 0.0;          // allowed |measured − model| at the last judged sample
};

// One per processed sample.
struct HeadingRecord {
  int64_t utime = 0;                  // sample time, µs
  ImuSample raw;                      // device frame (mount matrix applied), offset included
  Eigen::Vector3d mag_cal_device_uT = Eigen::Vector3d::Zero();  // corrected field
  HeadingSolution heading;            // the published (filtered) heading
  // The heading filter's view of the sample (compassd/heading_filter.h):
  // the per-sample heading before filtering, the turn-rate estimate (deg/s,
  // + clockwise) and the 1σ of heading.magnetic_heading_deg (deg). With the
  // filter off: raw = published, rate 0, σ the per-sample σ.
  double magnetic_heading_raw_deg = 0.0;
  double heading_rate_dps = 0.0;
  double heading_sigma_deg = 0.0;
  CalibrationState calibration_state = CalibrationState::kUncalibrated;
  bool disturbed = false;             // this sample did not fit the sphere
  bool sensor_ok = true;              // false while the sensor is failing (heading invalid)
  double confidence = 0.0;            // calibration confidence [0, 1]
  // CLOCK_MONOTONIC µs when the sensor read returned: the start of the
  // sample-to-publish latency (0 = not measured).
  int64_t read_monotonic_us = 0;
  // Already published from the loop (RealtimeHeadingSink); the publisher
  // thread only logs it (the first heading of a run).
  bool published_in_loop = false;
  DeclinationRecord declination;      // the declination in true_heading_deg
};

// What a RealtimeHeadingSink reports about its own publishing (read by the
// loop, which owns the sink, and carried to the publisher in StatusRecord).
struct HeadingPublishStatistics {
  double latency_p99_us = 0.0;  // sample read → message sent, since start
  double latency_max_us = 0.0;
  uint64_t published = 0;       // heading (and raw) messages sent
  uint64_t errors = 0;          // sends that failed (e.g. EAGAIN: dropped)
  uint64_t raw_sequence = 0;    // raw_t.sequence of the next raw message
};

// Calibration snapshot, at the calibration publish rate.
struct CalibrationRecord {
  int64_t utime = 0;
  CalibratorMode mode = CalibratorMode::kRls;
  CalibrationEstimate estimate;
  CalibratorCost cost;
  double update_ns_per_sample = 0.0;  // mean wall time of AddSample over the last period
  // W's source, coverage, deviation, fit counters (compassd/soft_iron_status.h).
  SoftIronStatus soft_iron;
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
  // The latest heading (for systemd's STATUS= line).
  bool have_heading = false;
  HeadingSolution heading;
  CalibrationState calibration_state = CalibrationState::kUncalibrated;
  // Set when headings are published from the loop: the publisher thread did
  // not see them, so their statistics travel here.
  bool headings_published_in_loop = false;
  HeadingPublishStatistics heading_publish;
  DeclinationRecord declination;      // the declination in use
  InclinationRecord inclination;      // the calibrated field's dip against the model's
};

}  // namespace compassd

#endif  // COMPASSD_DAEMON_TELEMETRY_H_
