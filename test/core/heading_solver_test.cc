// Tests of SolveHeading: analytic cases, the paper's eqs. 1–5, the
// singularities, declination, and a property test over random orientations.
#include "compassd/heading_solver.h"

#include <cmath>
#include <limits>
#include <random>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

namespace compassd {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
constexpr double kG = 9.81;

// World = East-North-Up, magnetic north. Earth field of magnitude F with dip.
Eigen::Vector3d EarthField(double magnitude_uT, double dip_deg) {
  return magnitude_uT *
         Eigen::Vector3d(0.0, std::cos(dip_deg * kDeg), -std::sin(dip_deg * kDeg));
}

Eigen::Matrix3d Rz(double deg) { return Eigen::AngleAxisd(deg * kDeg, Eigen::Vector3d::UnitZ()).toRotationMatrix(); }
Eigen::Matrix3d Rx(double deg) { return Eigen::AngleAxisd(deg * kDeg, Eigen::Vector3d::UnitX()).toRotationMatrix(); }
Eigen::Matrix3d Ry(double deg) { return Eigen::AngleAxisd(deg * kDeg, Eigen::Vector3d::UnitY()).toRotationMatrix(); }

// Heading of +Y: clockwise from north of the horizontal projection.
double TrueHeadingDeg(const Eigen::Matrix3d& R_world_device) {
  const Eigen::Vector3d y = R_world_device.col(1);
  double h = std::atan2(y.x(), y.y()) / kDeg;
  return h < 0 ? h + 360.0 : h;
}

double AngleDiffDeg(double a, double b) {
  double d = std::fmod(a - b, 360.0);
  if (d > 180.0) d -= 360.0;
  if (d < -180.0) d += 360.0;
  return d;
}

struct Reading {
  Eigen::Vector3d mag_uT;
  Eigen::Vector3d accel_mps2;
};

Reading Read(const Eigen::Matrix3d& R_world_device, const Eigen::Vector3d& field_world_uT,
             double g = kG) {
  return {R_world_device.transpose() * field_world_uT,
          R_world_device.transpose() * Eigen::Vector3d(0, 0, g)};
}

void ExpectAllFinite(const HeadingSolution& s) {
  EXPECT_TRUE(std::isfinite(s.magnetic_heading_deg));
  EXPECT_TRUE(std::isfinite(s.true_heading_deg));
  EXPECT_TRUE(std::isfinite(s.pitch_deg));
  EXPECT_TRUE(std::isfinite(s.roll_deg));
  EXPECT_TRUE(std::isfinite(s.inclination_deg));
}

// The paper's eqs. 1–5 written out literally (valid for |r|, |p| < 90°):
// returns the heading of the levelled frame's Y axis.
double PaperEq5HeadingDeg(const Reading& reading, double* roll_deg, double* pitch_deg) {
  const Eigen::Vector3d u = reading.accel_mps2.normalized();
  const double r = std::asin(u.x());
  const double p = std::asin(u.y() / std::sqrt(1.0 - u.x() * u.x()));
  const Eigen::Vector3d m_h =
      Eigen::AngleAxisd(-r, Eigen::Vector3d::UnitY()).toRotationMatrix() *
      Eigen::AngleAxisd(p, Eigen::Vector3d::UnitX()).toRotationMatrix() * reading.mag_uT;
  *roll_deg = r / kDeg;
  *pitch_deg = p / kDeg;
  double h = std::atan2(-m_h.x(), m_h.y()) / kDeg;
  return h < 0 ? h + 360.0 : h;
}

TEST(HeadingSolverTest, FlatFaceUpAtEveryCompassPoint) {
  const HeadingOptions options;
  for (double heading = 0.0; heading < 360.0; heading += 45.0) {
    const Reading reading = Read(Rz(-heading), EarthField(48.0, 65.0));
    const HeadingSolution s = SolveHeading(reading.mag_uT, reading.accel_mps2, options);
    ASSERT_EQ(s.quality, HeadingQuality::kGood) << heading;
    EXPECT_NEAR(AngleDiffDeg(s.magnetic_heading_deg, heading), 0.0, 1e-9) << heading;
    EXPECT_NEAR(s.pitch_deg, 0.0, 1e-9);
    EXPECT_NEAR(s.roll_deg, 0.0, 1e-9);
    EXPECT_NEAR(s.inclination_deg, 65.0, 1e-9);
    EXPECT_GE(s.magnetic_heading_deg, 0.0);
    EXPECT_LT(s.magnetic_heading_deg, 360.0);
  }
}

TEST(HeadingSolverTest, EastIsNinetyDegrees) {
  // +Y pointing east, face up: X points south. Field (north, down) in the
  // device frame: north = −X, so m = (−Bh, 0, −Bv).
  const HeadingSolution s =
      SolveHeading(Eigen::Vector3d(-20.0, 0.0, -40.0), Eigen::Vector3d(0, 0, kG), HeadingOptions{});
  ASSERT_TRUE(s.valid());
  EXPECT_NEAR(s.magnetic_heading_deg, 90.0, 1e-9);
}

// Known tilts, one heading in each quadrant, with R = Rz(−ψ)·Ry(−r)·Rx(p)
// (the paper's rotation order, so eq. 3 must give back r and p).
TEST(HeadingSolverTest, TiltedInAllFourQuadrantsMatchesTruthAndEq3) {
  const HeadingOptions options;
  const double headings[] = {30.0, 120.0, 210.0, 300.0};
  const double tilts[][2] = {{25.0, 15.0}, {-35.0, 20.0}, {40.0, -30.0}, {-20.0, -45.0}};
  for (const double heading : headings) {
    for (const auto& tilt : tilts) {
      const double roll = tilt[0], pitch = tilt[1];
      const Eigen::Matrix3d R = Rz(-heading) * Ry(-roll) * Rx(pitch);
      const Reading reading = Read(R, EarthField(50.0, 60.0));
      const HeadingSolution s = SolveHeading(reading.mag_uT, reading.accel_mps2, options);
      ASSERT_EQ(s.quality, HeadingQuality::kGood);
      EXPECT_NEAR(s.roll_deg, roll, 1e-9) << "roll sign: + = right edge raised";
      EXPECT_NEAR(s.pitch_deg, pitch, 1e-9) << "pitch sign: + = top edge raised";
      EXPECT_NEAR(AngleDiffDeg(s.magnetic_heading_deg, TrueHeadingDeg(R)), 0.0, 1e-9);
      // Eq. 5 gives ψ (levelled frame); +Y is offset by atan2(−sin r sin p, cos p).
      double paper_roll, paper_pitch;
      const double eq5 = PaperEq5HeadingDeg(reading, &paper_roll, &paper_pitch);
      EXPECT_NEAR(AngleDiffDeg(eq5, heading), 0.0, 1e-9);
      const double correction =
          std::atan2(-std::sin(roll * kDeg) * std::sin(pitch * kDeg), std::cos(pitch * kDeg)) /
          kDeg;
      EXPECT_NEAR(AngleDiffDeg(s.magnetic_heading_deg, eq5 + correction), 0.0, 1e-9);
    }
  }
}

TEST(HeadingSolverTest, SignsOfPitchAndRoll) {
  const HeadingOptions options;
  // Top edge raised 30°: gravity reaction has a +Y component.
  HeadingSolution s = SolveHeading(EarthField(48, 60), Rx(30).transpose() * Eigen::Vector3d(0, 0, kG), options);
  EXPECT_NEAR(s.pitch_deg, 30.0, 1e-9);
  EXPECT_NEAR(s.roll_deg, 0.0, 1e-9);
  // Right edge raised 30° (rotation about +Y by −30°): +X component.
  s = SolveHeading(EarthField(48, 60), Ry(-30).transpose() * Eigen::Vector3d(0, 0, kG), options);
  EXPECT_NEAR(s.roll_deg, 30.0, 1e-9);
  EXPECT_NEAR(s.pitch_deg, 0.0, 1e-9);
}

TEST(HeadingSolverTest, ReducesToPaperEq5WhenOnlyPitchOrOnlyRoll) {
  const HeadingOptions options;
  for (double heading = 10.0; heading < 360.0; heading += 50.0) {
    for (const Eigen::Matrix3d& tilt : {Rx(35.0), Ry(-50.0), Rx(-70.0), Ry(60.0)}) {
      const Reading reading = Read(Rz(-heading) * tilt, EarthField(45.0, 70.0));
      double roll, pitch;
      const double eq5 = PaperEq5HeadingDeg(reading, &roll, &pitch);
      const HeadingSolution s = SolveHeading(reading.mag_uT, reading.accel_mps2, options);
      ASSERT_TRUE(s.valid());
      EXPECT_NEAR(AngleDiffDeg(s.magnetic_heading_deg, eq5), 0.0, 1e-9);
      EXPECT_NEAR(AngleDiffDeg(s.magnetic_heading_deg, heading), 0.0, 1e-9);
    }
  }
}

TEST(HeadingSolverTest, DeviceOnItsSideIsValidWhereEq3IsSingular) {
  // X pointing up (rotation about +Y by −90°): Ax = 1, eq. 3's pitch is 0/0,
  // but +Y is horizontal and its heading is well defined.
  for (double heading = 0.0; heading < 360.0; heading += 90.0) {
    const Eigen::Matrix3d R = Rz(-heading) * Ry(-90.0);
    const Reading reading = Read(R, EarthField(48.0, 65.0));
    const HeadingSolution s = SolveHeading(reading.mag_uT, reading.accel_mps2, HeadingOptions{});
    ASSERT_EQ(s.quality, HeadingQuality::kGood);
    ExpectAllFinite(s);
    EXPECT_NEAR(AngleDiffDeg(s.magnetic_heading_deg, heading), 0.0, 1e-9);
    EXPECT_NEAR(s.roll_deg, 90.0, 1e-6);
    EXPECT_EQ(s.pitch_deg, 0.0);
  }
}

TEST(HeadingSolverTest, FaceDownHeadingIsCorrect) {
  for (double heading = 15.0; heading < 360.0; heading += 60.0) {
    // Flipped about +Y: face down, +Y still points along `heading`.
    const Eigen::Matrix3d R = Rz(-heading) * Ry(180.0);
    const Reading reading = Read(R, EarthField(48.0, 65.0));
    const HeadingSolution s = SolveHeading(reading.mag_uT, reading.accel_mps2, HeadingOptions{});
    ASSERT_TRUE(s.valid());
    EXPECT_NEAR(AngleDiffDeg(s.magnetic_heading_deg, heading), 0.0, 1e-9);
  }
}

TEST(HeadingSolverTest, VerticalYIsInvalidNeverNaN) {
  const HeadingOptions options;  // vertical_limit_deg = 5
  for (const double elevation : {90.0, -90.0, 87.0, -86.0}) {
    const Reading reading = Read(Rz(-40.0) * Rx(elevation), EarthField(48.0, 65.0));
    const HeadingSolution s = SolveHeading(reading.mag_uT, reading.accel_mps2, options);
    EXPECT_EQ(s.quality, HeadingQuality::kInvalid) << elevation;
    EXPECT_EQ(s.invalid_reason, HeadingInvalidReason::kVertical);
    EXPECT_EQ(s.magnetic_heading_deg, 0.0);
    ExpectAllFinite(s);
  }
  // 84° is outside the 5° cone: valid and correct.
  const Eigen::Matrix3d R = Rz(-40.0) * Rx(84.0);
  const Reading reading = Read(R, EarthField(48.0, 65.0));
  const HeadingSolution s = SolveHeading(reading.mag_uT, reading.accel_mps2, options);
  ASSERT_TRUE(s.valid());
  EXPECT_NEAR(AngleDiffDeg(s.magnetic_heading_deg, 40.0), 0.0, 1e-7);
}

TEST(HeadingSolverTest, FreeFallIsInvalid) {
  const HeadingOptions options;  // free_fall_mps2 = 3
  for (const Eigen::Vector3d& accel :
       {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.1, -0.2, 0.5), Eigen::Vector3d(0, 0, 2.9)}) {
    const HeadingSolution s = SolveHeading(EarthField(48, 65), accel, options);
    EXPECT_EQ(s.invalid_reason, HeadingInvalidReason::kFreeFall);
    EXPECT_FALSE(s.valid());
    ExpectAllFinite(s);
  }
  // Even with free_fall_mps2 = 0 a zero vector cannot be normalised.
  HeadingOptions zero = options;
  zero.free_fall_mps2 = 0.0;
  const HeadingSolution s = SolveHeading(EarthField(48, 65), Eigen::Vector3d::Zero(), zero);
  EXPECT_EQ(s.invalid_reason, HeadingInvalidReason::kFreeFall);
  ExpectAllFinite(s);
}

TEST(HeadingSolverTest, NoHorizontalFieldIsInvalid) {
  const HeadingOptions options;
  // Field straight down (magnetic pole), or zero (inside a coil).
  for (const Eigen::Vector3d& mag :
       {Eigen::Vector3d(0, 0, -50), Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.3, 0.2, -50)}) {
    const HeadingSolution s = SolveHeading(mag, Eigen::Vector3d(0, 0, kG), options);
    EXPECT_EQ(s.invalid_reason, HeadingInvalidReason::kNoHorizontalField);
    ExpectAllFinite(s);
  }
}

TEST(HeadingSolverTest, NonFiniteInputIsInvalidNeverNaN) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const HeadingOptions options;
  for (int i = 0; i < 3; ++i) {
    for (const double bad : {nan, inf, -inf}) {
      Eigen::Vector3d mag = EarthField(48, 65);
      Eigen::Vector3d accel(0, 0, kG);
      mag[i] = bad;
      HeadingSolution s = SolveHeading(mag, accel, options);
      EXPECT_EQ(s.invalid_reason, HeadingInvalidReason::kNonFinite);
      ExpectAllFinite(s);
      mag = EarthField(48, 65);
      accel[i] = bad;
      s = SolveHeading(mag, accel, options);
      EXPECT_EQ(s.invalid_reason, HeadingInvalidReason::kNonFinite);
      ExpectAllFinite(s);
    }
  }
}

TEST(HeadingSolverTest, AccelerationFarFromGravityLowersQuality) {
  const HeadingOptions options;  // tolerance 1 m/s²
  const Eigen::Vector3d mag = Rz(-100).transpose() * EarthField(48, 65);
  HeadingSolution s = SolveHeading(mag, Eigen::Vector3d(0, 0, 12.0), options);
  EXPECT_EQ(s.quality, HeadingQuality::kAccelerating);
  EXPECT_NEAR(s.magnetic_heading_deg, 100.0, 1e-9);
  s = SolveHeading(mag, Eigen::Vector3d(0, 0, 7.5), options);
  EXPECT_EQ(s.quality, HeadingQuality::kAccelerating);
  s = SolveHeading(mag, Eigen::Vector3d(0, 0, 10.5), options);
  EXPECT_EQ(s.quality, HeadingQuality::kGood);
}

TEST(HeadingSolverTest, DeclinationWrapsAround) {
  HeadingOptions options;
  options.declination_deg = 20.0;
  HeadingSolution s =
      SolveHeading(Rz(-350).transpose() * EarthField(48, 65), Eigen::Vector3d(0, 0, kG), options);
  EXPECT_NEAR(s.magnetic_heading_deg, 350.0, 1e-9);
  EXPECT_NEAR(s.true_heading_deg, 10.0, 1e-9);
  options.declination_deg = -10.0;
  s = SolveHeading(Rz(-5).transpose() * EarthField(48, 65), Eigen::Vector3d(0, 0, kG), options);
  EXPECT_NEAR(s.true_heading_deg, 355.0, 1e-9);
  options.declination_deg = 180.0;
  s = SolveHeading(Rz(-180).transpose() * EarthField(48, 65), Eigen::Vector3d(0, 0, kG), options);
  EXPECT_GE(s.true_heading_deg, 0.0);
  EXPECT_LT(s.true_heading_deg, 360.0);
  EXPECT_NEAR(AngleDiffDeg(s.true_heading_deg, 0.0), 0.0, 1e-9);
}

TEST(HeadingSolverTest, WrapDegreesNeverReturns360) {
  EXPECT_EQ(WrapDegrees360(360.0), 0.0);
  EXPECT_EQ(WrapDegrees360(-1e-18), 0.0);
  EXPECT_EQ(WrapDegrees360(-720.0), 0.0);
  EXPECT_NEAR(WrapDegrees360(-90.0), 270.0, 1e-12);
  EXPECT_NEAR(WrapDegrees360(725.0), 5.0, 1e-12);
}

TEST(HeadingSolverTest, PropertyRandomOrientationsAndFields) {
  std::mt19937_64 rng(20261213);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::uniform_real_distribution<double> magnitude(20.0, 70.0);
  std::uniform_real_distribution<double> dip(-80.0, 80.0);
  const HeadingOptions options;
  int checked = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    // One draw per statement, in x86-64's former argument order (z, y, x, w;
    // a call's argument order is unspecified: src/sim/sequenced_draws.h).
    const double qz = unit(rng);
    const double qy = unit(rng);
    const double qx = unit(rng);
    const double qw = unit(rng);
    Eigen::Quaterniond q(qw, qx, qy, qz);
    if (q.norm() < 1e-3) continue;
    q.normalize();
    const Eigen::Matrix3d R = q.toRotationMatrix();
    const double dip_deg = dip(rng);
    const double magnitude_uT = magnitude(rng);
    const Eigen::Vector3d field = EarthField(magnitude_uT, dip_deg);
    const Reading reading = Read(R, field);
    const HeadingSolution s = SolveHeading(reading.mag_uT, reading.accel_mps2, options);
    ExpectAllFinite(s);
    const double y_up = R(2, 1);
    if (std::abs(y_up) > std::cos(options.vertical_limit_deg * kDeg)) {
      EXPECT_EQ(s.invalid_reason, HeadingInvalidReason::kVertical);
      continue;
    }
    ASSERT_EQ(s.quality, HeadingQuality::kGood);
    // Conditioning: error grows as 1/|+Y horizontal|; 1e-7° is far below noise.
    ASSERT_NEAR(AngleDiffDeg(s.magnetic_heading_deg, TrueHeadingDeg(R)), 0.0, 1e-7)
        << "q = " << q.coeffs().transpose();
    const double dip_true = std::asin(-field.z() / field.norm()) / kDeg;
    EXPECT_NEAR(s.inclination_deg, dip_true, 1e-7);
    ++checked;
  }
  EXPECT_GT(checked, 19000);
}

TEST(HeadingOptionsTest, DefaultsAreValid) {
  std::string error;
  EXPECT_TRUE(HeadingOptions{}.Validate(&error)) << error;
}

TEST(HeadingOptionsTest, EachBadValueIsNamed) {
  struct Case {
    double HeadingOptions::*member;
    double value;
    const char* key;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const Case cases[] = {
      {&HeadingOptions::declination_deg, 181.0, "heading.declination_deg"},
      {&HeadingOptions::declination_deg, nan, "heading.declination_deg"},
      {&HeadingOptions::vertical_limit_deg, -1.0, "heading.vertical_limit_deg"},
      {&HeadingOptions::vertical_limit_deg, 46.0, "heading.vertical_limit_deg"},
      {&HeadingOptions::free_fall_mps2, 9.5, "heading.free_fall_mps2"},
      {&HeadingOptions::accel_tolerance_mps2, 0.0, "heading.accel_tolerance_mps2"},
      {&HeadingOptions::gravity_mps2, 1.0, "heading.gravity_mps2"},
      {&HeadingOptions::min_horizontal_field_uT, -0.5, "heading.min_horizontal_field_uT"},
      {&HeadingOptions::min_horizontal_field_uT,
       std::numeric_limits<double>::infinity(), "heading.min_horizontal_field_uT"},
  };
  for (const Case& c : cases) {
    HeadingOptions options;
    options.*c.member = c.value;
    std::string error;
    EXPECT_FALSE(options.Validate(&error)) << c.key;
    EXPECT_NE(error.find(c.key), std::string::npos) << error;
    EXPECT_NE(error.find("must be in"), std::string::npos) << error;
  }
}

}  // namespace
}  // namespace compassd
