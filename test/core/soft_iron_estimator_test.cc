// Unit tests of the ellipsoid fit and its adoption tests
// (compassd/soft_iron_estimator.h): exact recovery on noiseless data, the
// scale convention (W symmetric positive definite, det W = 1), degenerate
// coverage refused, a sphere not taken for an ellipsoid.
#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include "compassd/soft_iron_estimator.h"

namespace compassd {
namespace {

// A soft-iron matrix S (symmetric, close to I); the true correction is S⁻¹.
Eigen::Matrix3d SoftIron(double a, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-a, a);
  Eigen::Matrix3d e;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) e(r, c) = u(rng);
  return Eigen::Matrix3d::Identity() + 0.5 * (e + e.transpose());
}

// n samples m = S·B + c with B of magnitude field over directions drawn by
// `direction` (unit vectors), plus Gaussian noise σ per axis.
template <typename Direction>
std::vector<Eigen::Vector3d> Samples(const Eigen::Matrix3d& s, const Eigen::Vector3d& c,
                                     double field, int n, double sigma, uint64_t seed,
                                     Direction direction) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<Eigen::Vector3d> out;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d d = direction(&rng, i).normalized();
    // One draw per statement, z first (src/sim/sequenced_draws.h).
    const double nz = noise(rng);
    const double ny = noise(rng);
    const double nx = noise(rng);
    out.push_back(s * (field * d) + c + sigma * Eigen::Vector3d(nx, ny, nz));
  }
  return out;
}

Eigen::Vector3d Everywhere(std::mt19937_64* rng, int) {
  std::normal_distribution<double> g(0.0, 1.0);
  const double z = g(*rng);  // one draw per statement, z first (src/sim/sequenced_draws.h)
  const double y = g(*rng);
  const double x = g(*rng);
  return Eigen::Vector3d(x, y, z);
}

EllipsoidFitResult Fit(const std::vector<Eigen::Vector3d>& m, const Eigen::Vector3d& centre,
                       double scale, double coverage = 1.0) {
  return FitEllipsoid(m.data(), static_cast<int>(m.size()), centre, scale, coverage,
                      SoftIronOptions{}, 22.0, 67.0);
}

TEST(SoftIronFitTest, RecoversANoiselessEllipsoidExactly) {
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    const Eigen::Matrix3d s = SoftIron(0.15, seed);
    const Eigen::Vector3d c(40.0, -25.0, 110.0);
    const auto m = Samples(s, c, 48.0, 300, 0.0, seed, Everywhere);
    // Centred on a poor guess: the fit must not depend on it.
    const EllipsoidFitResult fit = Fit(m, c + Eigen::Vector3d(3, -2, 4), 45.0);
    ASSERT_TRUE(fit.adoptable) << fit.why_not;
    const Eigen::Matrix3d w_true = s.inverse() / std::cbrt(s.inverse().determinant());
    EXPECT_LT((fit.correction - w_true).norm(), 1e-9) << seed;
    EXPECT_LT((fit.offset_uT - c).norm(), 1e-8) << seed;
    // R with det W = 1: |W (m − c)| is constant and equals it.
    for (const Eigen::Vector3d& x : m)
      EXPECT_NEAR((fit.correction * (x - fit.offset_uT)).norm(), fit.field_uT, 1e-8);
    EXPECT_NEAR(fit.field_uT, 48.0 / std::cbrt(s.inverse().determinant()), 1e-8);
    EXPECT_LT(fit.rms_ellipsoid_uT, 1e-5);  // √(Σt² − θᵀg): rounding of a difference
  }
}

TEST(SoftIronFitTest, CorrectionIsSymmetricPositiveDefiniteWithUnitDeterminant) {
  for (uint64_t seed = 1; seed <= 10; ++seed) {
    const Eigen::Matrix3d s = SoftIron(0.15, 100 + seed);
    const Eigen::Vector3d c(-80.0, 15.0, 30.0);
    const auto m = Samples(s, c, 48.0, 400, 0.4, seed, Everywhere);
    const EllipsoidFitResult fit = Fit(m, c, 48.0);
    ASSERT_TRUE(fit.adoptable) << fit.why_not;
    EXPECT_EQ(fit.correction, fit.correction.transpose());
    EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(fit.correction).eigenvalues().minCoeff(), 0.0);
    EXPECT_NEAR(fit.correction.determinant(), 1.0, 1e-12);
    const Eigen::Matrix3d w_true = s.inverse() / std::cbrt(s.inverse().determinant());
    EXPECT_LT((fit.correction - w_true).norm(), 0.01) << seed;
    EXPECT_LT((fit.offset_uT - c).norm(), 0.3) << seed;
  }
}

TEST(SoftIronFitTest, ASphereIsNotTakenForAnEllipsoid) {
  int false_adoptions = 0;
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    const auto m = Samples(Eigen::Matrix3d::Identity(), Eigen::Vector3d(10, 20, 30), 48.0, 400,
                           0.4, seed, Everywhere);
    const EllipsoidFitResult fit = Fit(m, Eigen::Vector3d(10, 20, 30), 48.0);
    EXPECT_TRUE(fit.sphere_suffices) << fit.why_not << " F " << fit.f_ratio;
    if (fit.adoptable) ++false_adoptions;
  }
  EXPECT_EQ(false_adoptions, 0);
}

TEST(SoftIronFitTest, PlanarMotionIsRefused) {
  // Turning flat (10° of wobble at most): the vertical shape is unobservable.
  const Eigen::Matrix3d s = SoftIron(0.15, 7);
  const auto flat = Samples(s, Eigen::Vector3d(5, 5, 5), 48.0, 600, 0.4, 7,
                            [](std::mt19937_64* rng, int i) {
                              std::uniform_real_distribution<double> tilt(-0.17, 0.17);
                              const double yaw = 0.05 * i;
                              const double dip = 1.13 + tilt(*rng);  // 65° dip ± 10°
                              return Eigen::Vector3d(std::cos(dip) * std::cos(yaw),
                                                     std::cos(dip) * std::sin(yaw),
                                                     -std::sin(dip));
                            });
  const EllipsoidFitResult fit = Fit(flat, Eigen::Vector3d(5, 5, 5), 48.0);
  EXPECT_FALSE(fit.adoptable) << "sigma " << fit.shape_sigma << " F " << fit.f_ratio << " cond "
                              << fit.condition << " noise " << fit.noise_uT;
  EXPECT_FALSE(fit.sphere_suffices);  // not "sphere": undecided, W is kept
}

TEST(SoftIronFitTest, AFewPosesAreRefused) {
  const Eigen::Matrix3d s = SoftIron(0.15, 8);
  const auto poses = Samples(s, Eigen::Vector3d(0, 0, 0), 48.0, 600, 0.4, 8,
                             [](std::mt19937_64*, int i) {
                               const int k = i % 6;  // six poses, ±axis
                               Eigen::Vector3d d = Eigen::Vector3d::Zero();
                               d(k / 2) = k % 2 ? -1.0 : 1.0;
                               return d;
                             });
  // Six poses fill six of the direction bins: the estimator's coverage.
  const EllipsoidFitResult fit = Fit(poses, Eigen::Vector3d::Zero(), 48.0,
                                     6.0 / SoftIronEstimator::kBinCount);
  EXPECT_FALSE(fit.adoptable);
  EXPECT_FALSE(fit.sphere_suffices);
}

TEST(SoftIronFitTest, TooLittleCoverageIsRefused) {
  const Eigen::Matrix3d s = SoftIron(0.15, 9);
  const auto m = Samples(s, Eigen::Vector3d(0, 0, 0), 48.0, 400, 0.4, 9, Everywhere);
  const EllipsoidFitResult fit = Fit(m, Eigen::Vector3d::Zero(), 48.0, /*coverage=*/0.05);
  EXPECT_FALSE(fit.adoptable);
  EXPECT_STREQ(fit.why_not, "too little coverage of directions");
}

// Samples binned as the stage bins them: by the direction of the (true)
// corrected field.
SoftIronEstimator Binned(const std::vector<Eigen::Vector3d>& m, const Eigen::Matrix3d& w,
                         const Eigen::Vector3d& c) {
  SoftIronEstimator estimator;
  estimator.SetFrame(c, 48.0);
  for (const Eigen::Vector3d& x : m) estimator.Insert(x, w * (x - c));
  return estimator;
}

TEST(SoftIronEstimatorTest, FlatTurnsWithWobbleStayBelowTheCoverageFloor) {
  // A flat turn with ±10° of wobble at 65° of dip, binned as the stage bins
  // it (by the corrected field's direction): a ring across the face below
  // fills 12 of the 96 bins, 0.125. The coverage floor (0.14: 14 bins) is
  // what refuses it; the conditioning test would too, but with a thin
  // margin that shrinks with the sensor's noise (shape σ 0.036 on these
  // bins against 0.03 at σ = 0.4 µT per axis). So min_coverage must stay
  // above the ring's share (soft_iron_estimator.h, adoption test 2).
  const Eigen::Matrix3d s = SoftIron(0.15, 7);
  const Eigen::Vector3d c(5, 5, 5);
  const auto flat = Samples(s, c, 48.0, 3000, 0.4, 7, [](std::mt19937_64* rng, int i) {
    std::uniform_real_distribution<double> tilt(-0.17, 0.17);
    const double yaw = 0.05 * i;
    const double dip = 1.13 + tilt(*rng);  // 65° dip ± 10°
    return Eigen::Vector3d(std::cos(dip) * std::cos(yaw), std::cos(dip) * std::sin(yaw),
                           -std::sin(dip));
  });
  const SoftIronEstimator estimator =
      Binned(flat, s.inverse() / std::cbrt(s.inverse().determinant()), c);
  EXPECT_EQ(estimator.filled_bins(), 12);
  EXPECT_LT(estimator.coverage(), SoftIronOptions{}.min_coverage);
  const EllipsoidFitResult fit =
      estimator.Fit(Eigen::Vector3d::Zero(), 48.0, SoftIronOptions{}, 22.0, 67.0);
  EXPECT_FALSE(fit.adoptable) << fit.why_not << " coverage " << fit.coverage << " sigma "
                              << fit.shape_sigma;
  EXPECT_FALSE(fit.sphere_suffices);
  EXPECT_STREQ(fit.why_not, "too little coverage of directions");
  // The second guard, conditioning, refuses the same bins at this noise.
  SoftIronOptions no_floor;
  no_floor.min_coverage = 0.01;
  const EllipsoidFitResult unfloored =
      estimator.Fit(Eigen::Vector3d::Zero(), 48.0, no_floor, 22.0, 67.0);
  EXPECT_FALSE(unfloored.adoptable) << unfloored.why_not << " sigma " << unfloored.shape_sigma;
}

TEST(SoftIronEstimatorTest, BinsAreBoundedAndBalanced) {
  SoftIronEstimator estimator;
  // A resting device: one direction, many samples: one bin, kPerBin samples.
  for (int i = 0; i < 1000; ++i)
    estimator.Insert(Eigen::Vector3d(1, 2, 3), Eigen::Vector3d(0.1, 0.2, 1.0));
  EXPECT_EQ(estimator.filled_bins(), 1);
  EXPECT_EQ(estimator.samples(), SoftIronEstimator::kPerBin);
  std::mt19937_64 rng(3);
  for (int i = 0; i < 100000; ++i) {
    const Eigen::Vector3d d = Everywhere(&rng, i);
    estimator.Insert(48.0 * d.normalized(), d);
  }
  EXPECT_EQ(estimator.filled_bins(), SoftIronEstimator::kBinCount);
  EXPECT_EQ(estimator.samples(), SoftIronEstimator::kCapacity);
  EXPECT_DOUBLE_EQ(estimator.coverage(), 1.0);
  const EllipsoidFitResult fit =
      estimator.Fit(Eigen::Vector3d::Zero(), 48.0, SoftIronOptions{}, 22.0, 67.0);
  EXPECT_TRUE(fit.sphere_suffices);
  EXPECT_LT(SoftIronDeviation(fit.correction), 1e-9);
  estimator.Clear();
  EXPECT_EQ(estimator.samples(), 0);
  EXPECT_EQ(estimator.filled_bins(), 0);
}

// The log (see the header): the sums are the same to the bit however the
// samples' monomials reach them — each at once (a batch per sample), in
// batches of a refit interval, through a log that fills up and is folded
// in Insert(), or by TakeMoments() — with a Clear() in between and bins
// that fade (more than kPerBin samples of a direction).
TEST(SoftIronEstimatorTest, FoldingTheLogInAnyBatchesGivesTheSameSums) {
  const Eigen::Matrix3d s = SoftIron(0.1, 5);
  const Eigen::Vector3d c(30.0, -12.0, 45.0);
  const std::vector<Eigen::Vector3d> m = Samples(s, c, 48.0, 9000, 0.4, 6, Everywhere);
  auto each = std::make_unique<SoftIronEstimator>();
  auto batched = std::make_unique<SoftIronEstimator>();
  auto unfolded = std::make_unique<SoftIronEstimator>();
  SoftIronMoments from_each, from_batches, from_take;
  for (int i = 0; i < static_cast<int>(m.size()); ++i) {
    if (i == 4000) {
      each->Clear(), batched->Clear(), unfolded->Clear();
    }
    for (SoftIronEstimator* e : {each.get(), batched.get(), unfolded.get()})
      e->Insert(m[i], m[i] - c);
    each->FoldLog(each->TakeLog(), &from_each);
    each->LogReturned();
    if (i % 200 == 199 || i + 1 == static_cast<int>(m.size())) {
      batched->FoldLog(batched->TakeLog(), &from_batches);
      batched->LogReturned();
      ASSERT_EQ(from_batches.moments, from_each.moments) << "sample " << i;
      ASSERT_EQ(from_batches.weight, from_each.weight) << "sample " << i;
    }
  }
  unfolded->TakeMoments(&from_take);
  EXPECT_EQ(from_take.moments, from_each.moments);
  EXPECT_EQ(from_take.weight, from_each.weight);
  EXPECT_EQ(from_take.coverage, from_each.coverage);
  EXPECT_EQ(from_take.frame_centre_uT, from_each.frame_centre_uT);
  EXPECT_EQ(unfolded->log_overflows(), 0u);
  EXPECT_GT(from_each.moments(9, 9), 0.0);
}

// A log that fills up while the other is out (a fit thread behind): the
// samples that do not fit are not binned at all (neither weight nor sums)
// and counted; once the batch is back a full log is folded in Insert().
TEST(SoftIronEstimatorTest, AFullLogWhileABatchIsOutDropsAndCounts) {
  auto estimator = std::make_unique<SoftIronEstimator>();
  std::mt19937_64 rng(8);
  auto direction = [&] { return Everywhere(&rng, 0); };
  estimator->Insert(48.0 * direction(), direction());
  const SoftIronLogBatch out = estimator->TakeLog();
  EXPECT_EQ(out.count, 1);
  for (int i = 0; i < SoftIronEstimator::kLogCapacity + 5; ++i) {
    const Eigen::Vector3d d = direction();
    estimator->Insert(48.0 * d, d);
  }
  EXPECT_EQ(estimator->log_overflows(), 5u);
  const int binned = estimator->samples();
  estimator->FoldLog(out, nullptr);
  estimator->LogReturned();
  const Eigen::Vector3d d = direction();
  estimator->Insert(48.0 * d, d);  // folds the full log, then logs this one
  EXPECT_EQ(estimator->log_overflows(), 5u);
  EXPECT_EQ(estimator->samples(), binned + 1);
  SoftIronMoments moments;
  estimator->TakeMoments(&moments);
  // Σ 1 over the bins (the fading keeps it equal to the total weight).
  EXPECT_NEAR(moments.moments(9, 9), moments.weight, 1e-9 * moments.weight);
  EXPECT_EQ(static_cast<int>(moments.weight + 0.5), binned + 1);
}

TEST(SoftIronOptionsTest, ValidateNamesTheKey) {
  SoftIronOptions o;
  std::string error;
  EXPECT_TRUE(o.Validate(&error));
  o.min_coverage = 0.0;
  EXPECT_FALSE(o.Validate(&error));
  EXPECT_NE(error.find("calibration.soft_iron.min_coverage"), std::string::npos);
  o = SoftIronOptions{};
  o.use_known_correction = true;
  o.known_correction << 1, 0.1, 0, 0, 1, 0, 0, 0, 1;  // not symmetric
  EXPECT_FALSE(o.Validate(&error));
  EXPECT_NE(error.find("calibration.soft_iron.correction"), std::string::npos);
  o.known_correction = Eigen::Vector3d(1.0, 1.0, -1.0).asDiagonal();
  EXPECT_FALSE(o.Validate(&error));
}

}  // namespace
}  // namespace compassd
