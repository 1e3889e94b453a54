// The daemon's calibration pipeline (VerticalFieldMonitor in front of the
// RLS calibrator, defaults) on the built-in handheld stream with its shipped
// settings: a fresh device that meets a passing magnet while it rests before
// its first calibration must not lock onto the magnet (seed 16 does exactly
// that: a magnet at 2–4 s of its first rest). Without the vertical check the
// plain RLS reports "calibrated" 9 µT off there and takes minutes to recover
// (printed below for comparison; the assertions are on the pipeline).
// With magnets passing four times as often (2 a minute), some seeds meet
// them during their first turns and the first lock lands on a wrong sphere
// that the challenger must replace (rls_calibrator.h, item 3: lost or
// outfitted).
#include <cstdio>

#include <gtest/gtest.h>

#include "compassd/rls_calibrator.h"
#include "compassd/vertical_field_monitor.h"
#include "sim/handheld_simulator.h"

namespace compassd {
namespace {

struct CalibrationRun {
  double first_within_2uT_s = -1.0;   // calibrated and within 2 µT
  double worst_calibrated_after_60s_uT = 0.0;
  double final_error_uT = 0.0;
  double calibrated_over_5uT_off_s = 0.0;  // time reported "calibrated" while > 5 µT off
  long flagged = 0;
};

CalibrationRun RunSeed(uint64_t seed, double minutes, bool with_vertical_check,
                       double magnets_per_minute = HandheldOptions{}.magnets_per_minute) {
  SimDeviceOptions device;
  device.seed = seed;
  HandheldOptions handheld;
  handheld.magnets_per_minute = magnets_per_minute;
  HandheldSimulator sim(device, handheld);
  RlsCalibrator calibrator{RlsCalibratorOptions{}};
  VerticalFieldMonitor monitor;
  CalibrationRun run;
  SimSample s;
  const long n = static_cast<long>(minutes * 60.0 * device.rate_hz);
  for (long i = 0; i < n; ++i) {
    sim.Next(&s);
    AddMonitored(&calibrator, with_vertical_check ? &monitor : nullptr, s.time_s,
                 s.imu.mag_device_uT, s.imu.accel_device_mps2);
    const CalibrationEstimate& e = calibrator.estimate();
    const double error_uT = (e.offset_uT - s.truth.offset_uT).norm();
    const bool calibrated = e.state == CalibrationState::kCalibrated;
    if (calibrated && error_uT < 2.0 && run.first_within_2uT_s < 0) {
      run.first_within_2uT_s = s.time_s;
    }
    if (calibrated && s.time_s >= 60.0 && error_uT > run.worst_calibrated_after_60s_uT)
      run.worst_calibrated_after_60s_uT = error_uT;
    if (calibrated && error_uT > 5.0) run.calibrated_over_5uT_off_s += 1.0 / device.rate_hz;
    run.final_error_uT = error_uT;
  }
  run.flagged = monitor.flagged_samples();
  return run;
}

TEST(HandheldCalibrationTest, MagnetDuringTheFirstRestIsNotLearned) {
  const CalibrationRun plain = RunSeed(16, 2.0, false);
  const CalibrationRun run = RunSeed(16, 2.0, true);
  std::printf("seed 16, 2 min: with the vertical check: within 2 uT at %.1f s, worst calibrated "
              "error after 60 s %.2f uT, final %.2f uT, %ld samples not fitted; plain RLS: "
              "%.1f s, %.2f uT, %.2f uT\n",
              run.first_within_2uT_s, run.worst_calibrated_after_60s_uT, run.final_error_uT,
              run.flagged, plain.first_within_2uT_s, plain.worst_calibrated_after_60s_uT,
              plain.final_error_uT);
  EXPECT_GT(run.flagged, 50) << "the magnet pass of the first rest";
  EXPECT_GT(run.first_within_2uT_s, 0.0);
  EXPECT_LT(run.first_within_2uT_s, 40.0);
  EXPECT_LT(run.worst_calibrated_after_60s_uT, 1.0);
  EXPECT_LT(run.final_error_uT, 0.5);
}

TEST(HandheldCalibrationTest, TwentySeedsOfTheShippedSimulator) {
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    const CalibrationRun run = RunSeed(seed, 3.0, true);
    EXPECT_GT(run.first_within_2uT_s, 0.0) << "seed " << seed;
    EXPECT_LT(run.worst_calibrated_after_60s_uT, 3.0) << "seed " << seed;
    EXPECT_LT(run.final_error_uT, 1.0) << "seed " << seed;
  }
}

// At 2 magnets a minute, seeds 11, 20 and 29 lock on a wrong sphere during
// their first turns (29: R 66 µT for a true 48, 20 µT off). Before the
// outfitted rule they stayed off for 136 s, 189 s and for good (10.9 µT
// after 5 minutes), 29 of it reported "calibrated" for 200 s; over the 30
// seeds, 247 s were reported "calibrated" while more than 5 µT off.
TEST(HandheldCalibrationTest, MagnetsDuringTheFirstTurnsAreOutlived) {
  double calibrated_over_5uT_off_s = 0.0;
  for (uint64_t seed = 1; seed <= 30; ++seed) {
    const CalibrationRun run = RunSeed(seed, 5.0, true, 2.0);
    calibrated_over_5uT_off_s += run.calibrated_over_5uT_off_s;
    EXPECT_GT(run.first_within_2uT_s, 0.0) << "seed " << seed;
    EXPECT_LT(run.final_error_uT, 1.5) << "seed " << seed;
    if (seed != 11 && seed != 20 && seed != 29) continue;
    std::printf("seed %2lu, 2 magnets/min, 5 min: within 2 uT at %.1f s, calibrated but > 5 uT off "
                "for %.1f s, final %.2f uT\n",
                static_cast<unsigned long>(seed), run.first_within_2uT_s,
                run.calibrated_over_5uT_off_s, run.final_error_uT);
    EXPECT_LT(run.first_within_2uT_s, 90.0) << "seed " << seed;
    EXPECT_LT(run.calibrated_over_5uT_off_s, 30.0) << "seed " << seed;
    EXPECT_LT(run.final_error_uT, 1.0) << "seed " << seed;
  }
  std::printf("30 seeds, 2 magnets/min, 5 min each: calibrated but > 5 uT off for %.1f s in all\n",
              calibrated_over_5uT_off_s);
  EXPECT_LT(calibrated_over_5uT_off_s, 60.0) << "was 247 s before the outfitted rule";
}

}  // namespace
}  // namespace compassd
