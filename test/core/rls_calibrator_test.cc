// Unit tests of RlsCalibrator: convergence, equivalence with batch least
// squares, anti-windup, disturbance gating, re-learning, states,
// plausibility, persistence. They assert correctness, never time.
#include "compassd/rls_calibrator.h"

#include <cmath>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Cholesky>
#include <gtest/gtest.h>

#include "calibration_test_util.h"

namespace compassd {
namespace {

using testing::Stream;
using testing::TumbleOrientation;
using Orientation = std::function<Eigen::Matrix3d(double)>;

struct Run {
  int samples = 0;
  int accepted = 0;
  int disturbed = 0;
  double max_shift_uT = 0.0;  // largest |offset − offset at start| seen
};

// Feeds [t0, t1) at the stream's rate; returns counters.
Run Feed(RlsCalibrator* cal, Stream* stream, const Orientation& orientation, double t0,
         double t1, const std::function<Eigen::Vector3d(double)>& extra = nullptr) {
  Run run;
  const Eigen::Vector3d start = cal->estimate().offset_uT;
  const double dt = 1.0 / stream->rate_hz;
  for (double t = t0; t < t1; t += dt) {
    const Eigen::Vector3d m =
        stream->Sample(orientation(t), extra ? extra(t) : Eigen::Vector3d::Zero());
    const SampleVerdict v = cal->AddSample(t, m);
    ++run.samples;
    run.accepted += v.accepted;
    run.disturbed += v.disturbed;
    run.max_shift_uT = std::max(run.max_shift_uT, (cal->estimate().offset_uT - start).norm());
  }
  return run;
}

Orientation Tumble(double period_s = 4.0) {
  return [period_s](double t) { return TumbleOrientation(t, period_s); };
}

double OffsetError(const RlsCalibrator& cal, const Stream& s) {
  return (cal.estimate().offset_uT - s.offset_uT).norm();
}

TEST(RlsCalibratorTest, NoiseFreeSphereConvergesToTruth) {
  RlsCalibrator cal({});
  Stream s;
  s.offset_uT = Eigen::Vector3d(152.0, -87.0, 231.0);
  Feed(&cal, &s, Tumble(), 0.0, 8.0);
  EXPECT_LT(OffsetError(cal, s), 1e-3);
  EXPECT_NEAR(cal.estimate().field_uT, s.field_world_uT.norm(), 1e-3);
  EXPECT_EQ(cal.estimate().state, CalibrationState::kCalibrated);
  EXPECT_GT(cal.estimate().confidence, 0.9);
}

// With ρ = 1 and every sample accepted the recursion is the batch
// least-squares solution with the α·I prior, in the parametrisation centred
// on the initial offset and scaled by R0 (see the header): checks the
// re-centring is exact as well.
TEST(RlsCalibratorTest, EqualsBatchLeastSquaresWithPrior) {
  RlsCalibratorOptions options;
  options.forgetting_factor = 1.0;
  options.min_sample_spacing_uT = 0.0;
  options.noise_bias_compensation = false;  // the plain LS problem
  options.quarantine_s = 0.0;               // every sample applied at once
  options.initial_covariance = 100.0;  // a prior strong enough to matter
  options.initial_offset_uT = Eigen::Vector3d(10.0, -20.0, 5.0);
  RlsCalibrator cal(options);
  Stream s;
  s.offset_uT = Eigen::Vector3d(120.0, -60.0, 90.0);  // far: forces re-centring
  s.noise_uT = 0.4;
  const double r0 = options.initial_field_uT;
  Eigen::Matrix4d normal = Eigen::Matrix4d::Identity() / options.initial_covariance;
  Eigen::Vector4d rhs = normal * Eigen::Vector4d(0.0, 0.0, 0.0, r0);  // θ0 = (0, R0²/R0)
  for (int i = 0; i < 300; ++i) {
    const double t = 0.05 * i;
    const Eigen::Vector3d m = s.Sample(TumbleOrientation(t, 6.0));
    const SampleVerdict v = cal.AddSample(t, m);
    ASSERT_TRUE(v.accepted) << "sample " << i;
    const Eigen::Vector3d u = m - options.initial_offset_uT;
    Eigen::Vector4d z;
    z << 2.0 * u / r0, 1.0;
    normal += z * z.transpose();
    rhs += z * (u.squaredNorm() / r0);
  }
  const Eigen::Vector4d theta = normal.ldlt().solve(rhs);
  const Eigen::Vector3d batch_offset = options.initial_offset_uT + theta.head<3>();
  const double batch_field = std::sqrt(theta(3) * r0 + theta.head<3>().squaredNorm());
  EXPECT_LT((cal.estimate().offset_uT - batch_offset).norm(), 1e-7);
  EXPECT_NEAR(cal.estimate().field_uT, batch_field, 1e-7);
  // The prior matters here (α = 100 is 10 µT of offset σ): it is not just
  // the truth that both reach.
  EXPECT_GT((batch_offset - s.offset_uT).norm(), 1e-4);
}

// Header invariant: P stays exactly symmetric (bit for bit, not just to
// rounding) and positive definite through updates, noise-bias terms,
// re-centring, a disturbance and a relearned offset step.
TEST(RlsCalibratorTest, CovarianceStaysExactlySymmetricPositiveDefinite) {
  RlsCalibratorOptions options;
  options.min_sample_spacing_uT = 0.0;  // every sample updates
  RlsCalibrator cal(options);
  Stream s;
  s.offset_uT = Eigen::Vector3d(152.0, -87.0, 231.0);  // far: re-centres several times
  s.noise_uT = 0.4;
  int asymmetric = 0;
  int not_positive_definite = 0;
  for (int i = 0; i < 6000; ++i) {
    const double t = 0.01 * i;
    if (i == 3000) s.offset_uT += Eigen::Vector3d(60.0, 0.0, 0.0);  // relearned
    Eigen::Vector3d extra = Eigen::Vector3d::Zero();
    if (i >= 1500 && i < 1700) extra.x() = 80.0 * std::sin(M_PI * (i - 1500) / 200.0);
    cal.AddSample(t, s.Sample(TumbleOrientation(t, 4.0), extra));
    const Eigen::Matrix4d& p = cal.covariance();
    asymmetric += p != p.transpose();
    not_positive_definite += p.llt().info() != Eigen::Success;
  }
  EXPECT_EQ(asymmetric, 0);
  EXPECT_EQ(not_positive_definite, 0);
  EXPECT_GE(cal.relearn_count(), 1u);
  EXPECT_LT(OffsetError(cal, s), 1.0);
}

TEST(RlsCalibratorTest, RestForTenMinutesNeitherWindsUpNorMoves) {
  RlsCalibrator cal({});  // the default ρ (< 1)
  Stream s;
  s.offset_uT = Eigen::Vector3d(40.0, 25.0, -60.0);
  s.noise_uT = 0.4;
  Feed(&cal, &s, Tumble(), 0.0, 8.0);
  ASSERT_EQ(cal.estimate().state, CalibrationState::kCalibrated);
  const double trace_before = cal.covariance().trace();
  const Eigen::Vector3d offset_before = cal.estimate().offset_uT;
  const Eigen::Matrix3d resting = testing::Euler(0.3, 0.1, -0.2);
  double max_trace = 0.0;
  for (double t = 8.0; t < 608.0; t += 0.01) {
    cal.AddSample(t, s.Sample(resting));
    max_trace = std::max(max_trace, cal.covariance().trace());
  }
  EXPECT_LE(max_trace, 1.5 * trace_before);
  EXPECT_LT((cal.estimate().offset_uT - offset_before).norm(), 0.1);
  EXPECT_EQ(cal.estimate().state, CalibrationState::kCalibrated);
}

TEST(RlsCalibratorTest, SlowFlatTurnDoesNotPullEstimateOff) {
  RlsCalibrator cal({});
  Stream s;
  s.offset_uT = Eigen::Vector3d(-150.0, 80.0, 200.0);
  s.noise_uT = 0.4;
  Feed(&cal, &s, Tumble(), 0.0, 8.0);
  ASSERT_EQ(cal.estimate().state, CalibrationState::kCalibrated);
  const double trace_before = cal.covariance().trace();
  const double error_before = OffsetError(cal, s);
  double max_trace = 0.0;
  const double dt = 0.01;
  for (double t = 8.0; t < 608.0; t += dt) {
    cal.AddSample(t, s.Sample(testing::FlatOrientation(t, 30.0)));
    max_trace = std::max(max_trace, cal.covariance().trace());
  }
  EXPECT_LE(max_trace, 2.0 * trace_before);
  EXPECT_LT(OffsetError(cal, s), error_before + 0.3);
}

// The paper's bare update (eq. 8) under the same rest winds up: documents
// why the directional form is used (a reference implementation inline).
TEST(RlsCalibratorTest, BareExponentialForgettingWouldWindUp) {
  Eigen::Matrix4d P = Eigen::Matrix4d::Identity();
  Eigen::Vector4d z(0.5, -0.3, 0.8, 1.0);
  const double rho = 0.995;
  for (int i = 0; i < 10000; ++i) {
    const Eigen::Vector4d pz = P * z;
    P = (P - pz * pz.transpose() / (rho + z.dot(pz))) / rho;
  }
  EXPECT_GT(P.trace(), 1e15);
}

// A magnet's field (world frame, raised cosine, 80 µT peak over 2 s) while
// the device keeps tumbling.
Eigen::Vector3d MagnetBump(double t, double start_s, double peak_uT = 80.0) {
  if (t < start_s || t > start_s + 2.0) return Eigen::Vector3d::Zero();
  const double envelope = 0.5 * (1.0 - std::cos(2.0 * M_PI * (t - start_s) / 2.0));
  return peak_uT * envelope * Eigen::Vector3d(0.6, 0.64, 0.48);
}

TEST(RlsCalibratorTest, PassingMagnetDoesNotMoveConvergedEstimate) {
  RlsCalibrator cal({});
  Stream s;
  s.offset_uT = Eigen::Vector3d(100.0, -50.0, 30.0);
  s.noise_uT = 0.4;
  Feed(&cal, &s, Tumble(), 0.0, 10.0);
  ASSERT_EQ(cal.estimate().state, CalibrationState::kCalibrated);
  const double error_before = OffsetError(cal, s);
  bool saw_disturbed_state = false;
  int disturbed = 0;
  for (double t = 10.0; t < 20.0; t += 0.01) {
    const SampleVerdict v =
        cal.AddSample(t, s.Sample(TumbleOrientation(t, 4.0), MagnetBump(t, 12.0)));
    disturbed += v.disturbed;
    saw_disturbed_state |= cal.estimate().state == CalibrationState::kDisturbed;
  }
  EXPECT_GT(disturbed, 50);
  EXPECT_TRUE(saw_disturbed_state);
  EXPECT_LT(OffsetError(cal, s), error_before + 1.0);
  EXPECT_EQ(cal.relearn_count(), 0u);
  EXPECT_EQ(cal.estimate().state, CalibrationState::kCalibrated);
}

TEST(RlsCalibratorTest, RestInFieldCancellingCoilIsFlaggedAndHarmless) {
  RlsCalibrator cal({});
  Stream s;
  s.offset_uT = Eigen::Vector3d(-80.0, 120.0, 250.0);
  s.noise_uT = 0.4;
  Feed(&cal, &s, Tumble(), 0.0, 10.0);
  ASSERT_EQ(cal.estimate().state, CalibrationState::kCalibrated);
  const Eigen::Vector3d offset_before = cal.estimate().offset_uT;
  s.field_world_uT.setZero();  // inside the coil: the sensor reads the bare offset
  int disturbed = 0;
  int samples = 0;
  for (double t = 10.0; t < 70.0; t += 0.01, ++samples) {
    disturbed += cal.AddSample(t, s.Sample(Eigen::Matrix3d::Identity())).disturbed;
  }
  EXPECT_EQ(disturbed, samples);
  EXPECT_EQ(cal.estimate().state, CalibrationState::kDisturbed);
  EXPECT_LT((cal.estimate().offset_uT - offset_before).norm(), 0.2);
  EXPECT_EQ(cal.relearn_count(), 0u);
}

TEST(RlsCalibratorTest, OffsetStepIsRelearnedWithinAboutOneTurn) {
  RlsCalibrator cal({});
  Stream s;
  s.offset_uT = Eigen::Vector3d(30.0, 40.0, -20.0);
  s.noise_uT = 0.4;
  Feed(&cal, &s, Tumble(), 0.0, 10.0);
  ASSERT_EQ(cal.estimate().state, CalibrationState::kCalibrated);
  s.offset_uT += Eigen::Vector3d(60.0, 0.0, 0.0);
  Feed(&cal, &s, Tumble(), 10.0, 16.0);  // 1.5 turns of 4 s
  EXPECT_EQ(cal.relearn_count(), 1u);
  EXPECT_LT(OffsetError(cal, s), 2.0);
  Feed(&cal, &s, Tumble(), 16.0, 24.0);
  EXPECT_LT(OffsetError(cal, s), 0.5);
  EXPECT_EQ(cal.estimate().state, CalibrationState::kCalibrated);
}

TEST(RlsCalibratorTest, StateMachineTransitions) {
  RlsCalibrator cal({});
  EXPECT_EQ(cal.estimate().state, CalibrationState::kUncalibrated);
  EXPECT_EQ(cal.estimate().confidence, 0.0);
  Stream s;
  s.offset_uT = Eigen::Vector3d(10.0, 20.0, 30.0);
  s.noise_uT = 0.4;
  std::vector<CalibrationState> seen;
  auto record = [&] {
    if (seen.empty() || seen.back() != cal.estimate().state) seen.push_back(cal.estimate().state);
  };
  double t = 0.0;
  for (; t < 10.0; t += 0.01) {
    cal.AddSample(t, s.Sample(TumbleOrientation(t, 4.0)));
    record();
  }
  s.field_world_uT.setZero();  // coil
  for (; t < 12.0; t += 0.01) {
    cal.AddSample(t, s.Sample(Eigen::Matrix3d::Identity()));
    record();
  }
  s.field_world_uT = testing::EarthFieldWorld();
  for (; t < 16.0; t += 0.01) {
    cal.AddSample(t, s.Sample(TumbleOrientation(t, 4.0)));
    record();
  }
  const std::vector<CalibrationState> expected = {
      CalibrationState::kUncalibrated, CalibrationState::kConverging,
      CalibrationState::kCalibrated, CalibrationState::kDisturbed, CalibrationState::kCalibrated};
  EXPECT_EQ(seen, expected);
  cal.Reset();
  EXPECT_EQ(cal.estimate().state, CalibrationState::kUncalibrated);
  EXPECT_EQ(cal.estimate().accepted_samples, 0u);
}

class RlsImplausibleFieldTest : public ::testing::TestWithParam<double> {};

TEST_P(RlsImplausibleFieldTest, IsNeverAdopted) {
  RlsCalibratorOptions options;
  options.initial_offset_uT = Eigen::Vector3d(1.0, 2.0, 3.0);
  RlsCalibrator cal(options);
  Stream s;
  s.offset_uT = Eigen::Vector3d(50.0, -30.0, 70.0);
  s.field_world_uT = s.field_world_uT.normalized() * GetParam();
  s.noise_uT = 0.4;
  for (double t = 0.0; t < 60.0; t += 0.01) {
    cal.AddSample(t, s.Sample(TumbleOrientation(t, 4.0)));
    ASSERT_EQ(cal.estimate().state, CalibrationState::kUncalibrated) << "t=" << t;
    ASSERT_EQ(cal.estimate().offset_uT, options.initial_offset_uT);
    ASSERT_EQ(cal.estimate().confidence, 0.0);
  }
}

INSTANTIATE_TEST_SUITE_P(WeakAndStrong, RlsImplausibleFieldTest, ::testing::Values(15.0, 90.0));

TEST(RlsCalibratorTest, NonFiniteAndAbsurdSamplesAreRejected) {
  RlsCalibrator cal({});
  Stream s;
  s.offset_uT = Eigen::Vector3d(5.0, 6.0, 7.0);
  Feed(&cal, &s, Tumble(), 0.0, 8.0);
  const CalibrationEstimate before = cal.estimate();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(cal.AddSample(8.0, Eigen::Vector3d(nan, 0.0, 0.0)).accepted);
  EXPECT_FALSE(cal.AddSample(8.01, Eigen::Vector3d(0.0, INFINITY, 0.0)).accepted);
  EXPECT_FALSE(cal.AddSample(nan, Eigen::Vector3d(1.0, 0.0, 0.0)).accepted);
  EXPECT_FALSE(cal.AddSample(8.02, Eigen::Vector3d(1e6, 0.0, 0.0)).accepted);
  EXPECT_EQ(cal.estimate().rejected_samples, before.rejected_samples + 4);
  EXPECT_EQ(cal.estimate().offset_uT, before.offset_uT);
  EXPECT_TRUE(cal.covariance().allFinite());
}

// Locks `cal` on a wrong sphere (*wrong: R 56 µT) over 10 s of tumbling and
// sets *truth to the true stream: offset 26.9 µT away, R 48 µT, a field
// difference beyond relearn_field_tolerance_uT. Call it through
// ASSERT_NO_FATAL_FAILURE.
void LockOnAWrongSphere(RlsCalibrator* cal, Stream* wrong, Stream* truth) {
  wrong->offset_uT = Eigen::Vector3d(30.0, -40.0, 60.0);
  wrong->field_world_uT *= 56.0 / wrong->field_world_uT.norm();
  wrong->noise_uT = 0.4;
  Feed(cal, wrong, Tumble(), 0.0, 10.0);
  ASSERT_EQ(cal->estimate().state, CalibrationState::kCalibrated);
  ASSERT_NEAR(cal->estimate().field_uT, 56.0, 0.5);
  *truth = *wrong;
  truth->offset_uT = wrong->offset_uT + Eigen::Vector3d(15.0, -10.0, 20.0);
  truth->field_world_uT *= 48.0 / truth->field_world_uT.norm();
  ASSERT_GT(56.0 - 48.0, cal->options().relearn_field_tolerance_uT);
}

// A locked estimate whose field magnitude is itself wrong (it locked on
// while a magnet passed during the first turns: found by the daemon soak
// test at two magnets a minute) rejects every clean sample, and a challenger
// with the true field differs from it by more than
// relearn_field_tolerance_uT. It must still be replaced once the
// established estimate has explained almost nothing for five re-learning
// periods — but not before: within those periods the field tolerance keeps
// guarding against a "sphere" of some other radius.
TEST(RlsCalibratorTest, LostEstimateWithAWrongFieldIsReplaced) {
  RlsCalibrator cal({});
  Stream wrong;
  Stream truth;
  ASSERT_NO_FATAL_FAILURE(LockOnAWrongSphere(&cal, &wrong, &truth));
  const RlsCalibratorOptions& options = cal.options();
  Feed(&cal, &truth, Tumble(), 10.0, 10.0 + 4.0 * options.relearn_after_s);
  EXPECT_EQ(cal.relearn_count(), 0u) << "within the lost-estimate periods the field must match";
  Feed(&cal, &truth, Tumble(), 10.0 + 4.0 * options.relearn_after_s, 40.0);
  EXPECT_EQ(cal.relearn_count(), 1u);
  EXPECT_LT(OffsetError(cal, truth), 1.0);
  EXPECT_NEAR(cal.estimate().field_uT, 48.0, 0.5);
  EXPECT_EQ(cal.estimate().state, CalibrationState::kCalibrated);
}

// The case the lost rule misses: a wrong sphere that still explains many
// samples, because the device keeps coming to rest where it meets the true
// one (on the simulator, magnets passing during the first turns put the
// first lock there: seed 29 at 2 magnets a minute stayed "calibrated" 10 to
// 20 uT off for minutes). Between short turns the device rests 3 s on the
// circle where the two spheres intersect; the established estimate explains
// those rests, so it is never lost, and its field differs from the true one
// by more than the tolerance. Each rest used to drop the challenger (the
// established estimate explained every sample for 2 s), so it never grew
// old enough to be adopted. A challenger that fits its own samples far
// better than the established estimate does is now kept through the rests
// and, after five re-learning periods, replaces it.
TEST(RlsCalibratorTest, WrongSphereThatMeetsTheTrueOneAtTheRestsIsReplaced) {
  RlsCalibrator cal({});
  Stream wrong;
  Stream truth;
  ASSERT_NO_FATAL_FAILURE(LockOnAWrongSphere(&cal, &wrong, &truth));
  // The circle |m − c_wrong| = 56, |m − c_true| = 48.
  const Eigen::Vector3d d = truth.offset_uT - wrong.offset_uT;
  const Eigen::Vector3d e = d.normalized();
  const double along = (d.squaredNorm() + 56.0 * 56.0 - 48.0 * 48.0) / (2.0 * d.norm());
  const double radius = std::sqrt(56.0 * 56.0 - along * along);
  const Eigen::Vector3d f1 = e.unitOrthogonal();
  const Eigen::Vector3d f2 = e.cross(f1);
  std::mt19937_64 rng{7};
  std::normal_distribution<double> noise(0.0, truth.noise_uT);
  double t = 10.0;
  int rests_explained = 0;
  int rest_samples = 0;
  for (int k = 0; k < 12; ++k) {
    Feed(&cal, &truth, Tumble(), t, t + 1.5);  // a short turn
    t += 1.5;
    const double phi = 0.9 * k;
    const Eigen::Vector3d rest_uT =
        wrong.offset_uT + along * e + radius * (std::cos(phi) * f1 + std::sin(phi) * f2);
    ASSERT_NEAR((rest_uT - truth.offset_uT).norm(), 48.0, 1e-9);
    for (int i = 0; i < 300; ++i, t += 0.01) {  // 3 s at rest on the circle
      // One draw per statement, z first (src/sim/sequenced_draws.h).
      const double nz = noise(rng);
      const double ny = noise(rng);
      const double nx = noise(rng);
      const SampleVerdict v = cal.AddSample(t, rest_uT + Eigen::Vector3d(nx, ny, nz));
      ++rest_samples;
      rests_explained += v.disturbed ? 0 : 1;
    }
    if (k == 0) {
      EXPECT_EQ(cal.relearn_count(), 0u) << "not before five re-learning periods";
    }
  }
  EXPECT_GT(rests_explained, rest_samples / 2) << "the rests are explained: the estimate is not lost";
  EXPECT_EQ(cal.relearn_count(), 1u);
  EXPECT_LT(OffsetError(cal, truth), 1.0);
  EXPECT_NEAR(cal.estimate().field_uT, 48.0, 0.5);
  EXPECT_EQ(cal.estimate().state, CalibrationState::kCalibrated);
}

// A magnet passing while the challenger learns a real offset step stays in
// the challenger's memory (it is fed every sample); a challenger that no
// longer explains its own samples starts afresh, so the step is still
// learned once the magnet has gone.
TEST(RlsCalibratorTest, MagnetDuringRelearningDoesNotBlockIt) {
  RlsCalibrator cal({});
  Stream s;
  s.offset_uT = Eigen::Vector3d(100.0, -50.0, 30.0);
  s.noise_uT = 0.4;
  Feed(&cal, &s, Tumble(), 0.0, 10.0);
  ASSERT_EQ(cal.estimate().state, CalibrationState::kCalibrated);
  s.offset_uT += Eigen::Vector3d(40.0, 25.0, -30.0);  // a part got magnetised
  Feed(&cal, &s, Tumble(), 10.0, 25.0, [](double t) { return MagnetBump(t, 10.5); });
  EXPECT_GE(cal.relearn_count(), 1u);
  EXPECT_LT(OffsetError(cal, s), 1.0);
  EXPECT_EQ(cal.estimate().state, CalibrationState::kCalibrated);
}

TEST(RlsCalibratorTest, SnapshotRestoreRoundTrip) {
  RlsCalibrator cal({});
  Stream s;
  s.offset_uT = Eigen::Vector3d(150.0, -90.0, 230.0);
  s.noise_uT = 0.4;
  Feed(&cal, &s, Tumble(), 0.0, 10.0);
  const CalibrationSnapshot snapshot = cal.Snapshot();
  EXPECT_EQ(snapshot.mode, CalibratorMode::kRls);
  EXPECT_EQ(snapshot.state, CalibrationState::kCalibrated);
  RlsCalibrator restored({});
  std::string error;
  ASSERT_TRUE(restored.Restore(snapshot, &error)) << error;
  EXPECT_LT((restored.estimate().offset_uT - cal.estimate().offset_uT).norm(), 1e-9);
  EXPECT_NEAR(restored.estimate().field_uT, cal.estimate().field_uT, 1e-9);
  EXPECT_EQ(restored.estimate().state, CalibrationState::kCalibrated);
  EXPECT_LT((restored.covariance() - snapshot.covariance).norm(), 1e-12);
  // It keeps calibrating from where the snapshot left off.
  Feed(&restored, &s, Tumble(), 10.0, 12.0);
  EXPECT_LT(OffsetError(restored, s), 0.5);
  EXPECT_EQ(restored.estimate().state, CalibrationState::kCalibrated);
  // A restored calibrated state gates disturbances at once.
  s.field_world_uT.setZero();
  EXPECT_TRUE(restored.AddSample(20.0, s.Sample(Eigen::Matrix3d::Identity())).disturbed);
}

TEST(RlsCalibratorTest, RestoreRejectsBadSnapshotsAndStaysUnchanged) {
  RlsCalibrator cal({});
  Stream s;
  s.offset_uT = Eigen::Vector3d(20.0, 10.0, 0.0);
  Feed(&cal, &s, Tumble(), 0.0, 8.0);
  const CalibrationSnapshot good = cal.Snapshot();
  const CalibrationEstimate before = cal.estimate();
  struct Case {
    const char* expect;
    std::function<void(CalibrationSnapshot*)> spoil;
  };
  const std::vector<Case> cases = {
      {"mode", [](CalibrationSnapshot* x) { x->mode = CalibratorMode::kBuffered; }},
      {"offset", [](CalibrationSnapshot* x) { x->offset_uT.x() = NAN; }},
      {"plausible range", [](CalibrationSnapshot* x) { x->field_uT = 90.0; }},
      {"plausible range", [](CalibrationSnapshot* x) { x->field_uT = NAN; }},
      {"not finite", [](CalibrationSnapshot* x) { x->covariance(1, 1) = INFINITY; }},
      {"symmetric", [](CalibrationSnapshot* x) { x->covariance(0, 1) += 1.0; }},
      {"positive definite", [](CalibrationSnapshot* x) { x->covariance(2, 2) = -1.0; }},
      {"residual", [](CalibrationSnapshot* x) { x->residual_rms_uT = -1.0; }},
      {"confidence", [](CalibrationSnapshot* x) { x->confidence = 1.5; }},
      {"state", [](CalibrationSnapshot* x) { x->state = static_cast<CalibrationState>(9); }},
      // Not det 1: refused (a valid saved W restores as hard iron instead).
      {"soft_iron_correction", [](CalibrationSnapshot* x) { x->soft_iron_correction(0, 0) = 1.1; }},
  };
  for (const Case& c : cases) {
    CalibrationSnapshot bad = good;
    c.spoil(&bad);
    std::string error;
    EXPECT_FALSE(cal.Restore(bad, &error)) << c.expect;
    EXPECT_NE(error.find(c.expect), std::string::npos) << error;
    EXPECT_EQ(cal.estimate().offset_uT, before.offset_uT);
    EXPECT_EQ(cal.estimate().state, before.state);
  }
}

// Property test: random offsets up to 300 µT, random field directions and
// start orientations, σ = 0.4 µT: one 4 s tumble brings the offset within
// 0.5 µT (seeded, so the same cases every run).
TEST(RlsCalibratorTest, PropertyRandomOffsetsAndOrientations) {
  std::mt19937_64 rng(20260613);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::uniform_real_distribution<double> magnitude(25.0, 65.0);
  for (int trial = 0; trial < 40; ++trial) {
    // One draw per statement, z first (src/sim/sequenced_draws.h).
    const auto draw3 = [&] {
      const double z = unit(rng);
      const double y = unit(rng);
      const double x = unit(rng);
      return Eigen::Vector3d(x, y, z);
    };
    Eigen::Vector3d offset = draw3();
    offset = offset.normalized() * 300.0 * std::abs(unit(rng));
    Eigen::Vector3d field = draw3();
    field = field.normalized() * magnitude(rng);
    const double phase = M_PI * unit(rng);
    RlsCalibrator cal({});
    Stream s;
    s.offset_uT = offset;
    s.field_world_uT = field;
    s.noise_uT = 0.4;
    s.rng.seed(static_cast<uint64_t>(trial));
    for (double t = 0.0; t < 6.0; t += 0.01) {
      cal.AddSample(t, s.Sample(TumbleOrientation(t, 4.0, phase)));
    }
    EXPECT_LT(OffsetError(cal, s), 0.5) << "trial " << trial << " offset " << offset.transpose();
    EXPECT_NEAR(cal.estimate().field_uT, field.norm(), 0.5) << "trial " << trial;
    EXPECT_EQ(cal.estimate().state, CalibrationState::kCalibrated) << "trial " << trial;
  }
}

TEST(RlsCalibratorOptionsTest, ValidateExplainsEveryBadValue) {
  struct Case {
    std::function<void(RlsCalibratorOptions*)> spoil;
    const char* message;
  };
  const std::vector<Case> cases = {
      {[](RlsCalibratorOptions* o) { o->forgetting_factor = 1.5; },
       "calibration.rls.forgetting_factor must be in (0, 1], got 1.5"},
      {[](RlsCalibratorOptions* o) { o->forgetting_factor = 0.0; }, "forgetting_factor"},
      {[](RlsCalibratorOptions* o) { o->initial_covariance = -1.0; }, "initial_covariance"},
      {[](RlsCalibratorOptions* o) { o->initial_offset_uT.y() = NAN; }, "initial_offset_uT"},
      {[](RlsCalibratorOptions* o) { o->field_min_uT = 0.0; }, "field_min_uT"},
      {[](RlsCalibratorOptions* o) { o->field_max_uT = 20.0; }, "field_max_uT"},
      {[](RlsCalibratorOptions* o) { o->initial_field_uT = 80.0; }, "initial_field_uT"},
      {[](RlsCalibratorOptions* o) { o->min_sample_spacing_uT = -1.0; }, "min_sample_spacing_uT"},
      {[](RlsCalibratorOptions* o) { o->disturbance_gate_uT = 0.0; }, "disturbance_gate_uT"},
      {[](RlsCalibratorOptions* o) { o->relearn_after_s = NAN; }, "relearn_after_s"},
      {[](RlsCalibratorOptions* o) { o->calibrated_sigma_uT = 0.0; }, "calibrated_sigma_uT"},
      {[](RlsCalibratorOptions* o) { o->disturbed_hold_s = -1.0; }, "disturbed_hold_s"},
      {[](RlsCalibratorOptions* o) { o->relearn_field_tolerance_uT = 0.0; },
       "relearn_field_tolerance_uT"},
      {[](RlsCalibratorOptions* o) { o->relearn_min_samples = 3; }, "relearn_min_samples"},
      {[](RlsCalibratorOptions* o) { o->quarantine_s = -0.1; }, "quarantine_s"},
  };
  std::string error;
  EXPECT_TRUE(RlsCalibratorOptions{}.Validate(&error)) << error;
  for (const Case& c : cases) {
    RlsCalibratorOptions options;
    c.spoil(&options);
    error.clear();
    EXPECT_FALSE(options.Validate(&error)) << c.message;
    EXPECT_NE(error.find(c.message), std::string::npos) << error;
    EXPECT_THROW(RlsCalibrator{options}, std::invalid_argument);
  }
}

}  // namespace
}  // namespace compassd
