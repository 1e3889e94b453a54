// The soft-iron stage (compassd/soft_iron_calibrator.h) on the handheld
// simulator with soft-iron matrices: a configured (known) W gives the true
// correction's accuracy; the learning stage does not invent a soft iron on a
// sphere device, and does not adopt one from flat-only motion.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "compassd/calibrator_options.h"
#include "compassd/soft_iron_calibrator.h"
#include "sim/handheld_simulator.h"
#include "sim/scenario_simulator.h"

namespace compassd {
namespace {

Eigen::Matrix3d SoftIron(double a, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-a, a);
  Eigen::Matrix3d e;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) e(r, c) = u(rng);
  return Eigen::Matrix3d::Identity() + 0.5 * (e + e.transpose());
}

TEST(SoftIronSimTest, KnownCorrectionReachesTheTrueOffset) {
  for (uint64_t seed : {1u, 2u, 3u}) {
    SimDeviceOptions device;
    device.seed = seed;
    device.hard_iron_offset_uT = Eigen::Vector3d(30.0, -20.0, 45.0);
    device.soft_iron = SoftIron(0.15, seed);
    HandheldSimulator sim(device, HandheldOptions{});
    CalibratorOptions sphere_options, known_options;
    sphere_options.soft_iron.enabled = false;
    known_options.soft_iron.use_known_correction = true;
    known_options.soft_iron.known_correction = device.soft_iron.inverse();
    auto sphere = MakeCalibrator(sphere_options);
    auto known = MakeCalibrator(known_options);
    SimSample s;
    double ss_known = 0, ss_sphere = 0;
    long n = 0;
    for (int i = 0; i < 120 * 100; ++i) {
      sim.Next(&s);
      sphere->AddSample(s.time_s, s.imu.mag_device_uT);
      known->AddSample(s.time_s, s.imu.mag_device_uT);
      if (s.time_s < 60.0 || s.truth.disturbed) continue;
      const Eigen::Vector3d truth = s.truth.field_device_uT;  // W (m − c) = S⁻¹ S B = B
      const Eigen::Vector3d k = known->estimate().Correct(s.imu.mag_device_uT);
      const Eigen::Vector3d p = sphere->estimate().Correct(s.imu.mag_device_uT);
      // Angle between the corrected and the true (soft-iron free) field.
      ss_known += std::pow(std::acos(std::clamp(k.normalized().dot(truth.normalized()), -1.0, 1.0)), 2);
      ss_sphere += std::pow(std::acos(std::clamp(p.normalized().dot(truth.normalized()), -1.0, 1.0)), 2);
      ++n;
    }
    const double known_deg = std::sqrt(ss_known / n) * 180 / M_PI;
    const double sphere_deg = std::sqrt(ss_sphere / n) * 180 / M_PI;
    std::printf("seed %lu: field direction RMS known W %.3f deg, sphere %.3f deg; offset error "
                "%.3f / %.3f uT\n", static_cast<unsigned long>(seed), known_deg, sphere_deg,
                (known->estimate().offset_uT - device.hard_iron_offset_uT).norm(),
                (sphere->estimate().offset_uT - device.hard_iron_offset_uT).norm());
    EXPECT_LT((known->estimate().offset_uT - device.hard_iron_offset_uT).norm(), 0.5) << seed;
    EXPECT_LT(known_deg, 1.0) << seed;
    EXPECT_LT(known_deg, 0.5 * sphere_deg) << seed;
  }
}

// The learning stage on the handheld simulator (turns, rests, tilts,
// wobbles, passing magnets) with a = 0.05 and a = 0.15 soft irons over four
// seeds each: after 3 minutes W is adopted and within 0.03 of the true
// correction (Frobenius; measured 0.0017–0.011) and the offset within 1 µT
// (measured 0.08–0.71 µT).
TEST(SoftIronSimTest, LearnsTheSoftIronOnTheHandheldSimulator) {
  for (double a : {0.05, 0.15}) {
    for (uint64_t seed : {11u, 12u, 13u, 14u}) {
      SimDeviceOptions device;
      device.seed = seed;
      device.hard_iron_offset_uT = Eigen::Vector3d(-60.0, 35.0, 120.0);
      device.soft_iron = SoftIron(a, 100 + seed);
      HandheldSimulator sim(device, HandheldOptions{});
      CalibratorOptions options;
      options.soft_iron.enabled = true;
      auto stage = MakeCalibrator(options);
      SimSample s;
      for (int i = 0; i < 180 * 100; ++i) {
        sim.Next(&s);
        stage->AddSample(s.time_s, s.imu.mag_device_uT);
      }
      const Eigen::Matrix3d w_true =
          device.soft_iron.inverse() / std::cbrt(device.soft_iron.inverse().determinant());
      const double w_error = (stage->estimate().soft_iron_correction - w_true).norm();
      const double offset_error = (stage->estimate().offset_uT - device.hard_iron_offset_uT).norm();
      std::printf("a %.2f seed %lu: |W - W_true| %.4f, offset error %.3f uT\n", a,
                  static_cast<unsigned long>(seed), w_error, offset_error);
      EXPECT_TRUE(stage->estimate().soft_iron_adopted) << a << " " << seed;
      EXPECT_LT(w_error, 0.03) << a << " " << seed;
      EXPECT_LT(offset_error, 1.0) << a << " " << seed;
    }
  }
}

TEST(SoftIronSimTest, NoSoftIronIsInventedOnASphereDevice) {
  for (uint64_t seed : {4u, 5u, 6u}) {
    SimDeviceOptions device;
    device.seed = seed;
    HandheldSimulator sim(device, HandheldOptions{});
    CalibratorOptions options;
    options.soft_iron.enabled = true;
    auto calibrator = MakeCalibrator(options);
    SimSample s;
    for (int i = 0; i < 180 * 100; ++i) {
      sim.Next(&s);
      calibrator->AddSample(s.time_s, s.imu.mag_device_uT);
    }
    const auto* stage = dynamic_cast<const SoftIronCalibrator*>(calibrator.get());
    ASSERT_NE(stage, nullptr);
    EXPECT_GT(stage->soft_iron_fits(), 0u) << seed;
    EXPECT_LE(SoftIronDeviation(calibrator->estimate().soft_iron_correction), 0.005) << seed;
  }
}

TEST(SoftIronSimTest, FlatOnlyMotionDoesNotAdopt) {
  for (uint64_t seed : {7u, 8u}) {
    SimScenarioOptions o;
    o.scenario = SimScenario::kFlatTurns;
    o.repetitions = 20;
    o.device.seed = seed;
    o.device.soft_iron = SoftIron(0.15, seed);
    ScenarioSimulator sim(o);
    CalibratorOptions options;
    options.soft_iron.enabled = true;
    auto calibrator = MakeCalibrator(options);
    for (const SimSample& s : sim.GenerateAll()) calibrator->AddSample(s.time_s, s.imu.mag_device_uT);
    EXPECT_FALSE(calibrator->estimate().soft_iron_adopted) << seed;
    EXPECT_TRUE(calibrator->estimate().soft_iron_correction.isIdentity(0.0)) << seed;
  }
}

}  // namespace
}  // namespace compassd
