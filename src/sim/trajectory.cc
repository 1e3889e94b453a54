// compassd — smooth trajectories of the simulated device (see trajectory.h).
#include "sim/trajectory.h"

#include <algorithm>
#include <cmath>

namespace compassd {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegToRad = kPi / 180.0;

// Motion A (figure of eight drawn with the device): angle amplitudes (deg)
// and hand translation (m) at scale 1.
constexpr double kEightHeadingDeg = 75.0;
constexpr double kEightElevationDeg = 55.0;
constexpr double kEightTwistDeg = 45.0;
constexpr double kEightSideM = 0.25;
constexpr double kEightUpM = 0.12;
// Motion B (swung diagonally): main swing about the face diagonal, a
// secondary wobble about Z, translation along a diagonal arc.
constexpr double kSwingDeg = 80.0;
constexpr double kSwingWobbleDeg = 25.0;
constexpr double kSwingM = 0.3;
// Wobble turn: tilt wobble while turning.
constexpr double kWobbleElevationDeg = 25.0;
constexpr double kWobbleTwistDeg = 20.0;

// C²-smooth envelope: rises 0 → 1 over ramp_s, falls over the last ramp_s.
double Envelope(const Segment& segment, double local_s, double ramp_s) noexcept {
  if (local_s <= 0.0 || local_s >= segment.duration_s) return 0.0;
  const double ramp = std::min(ramp_s, 0.5 * segment.duration_s);
  if (ramp <= 0.0) return 1.0;
  return SmoothStep(local_s / ramp) * SmoothStep((segment.duration_s - local_s) / ramp);
}

double PositionRamp(const Segment& segment) noexcept {
  return segment.position_ramp_s > 0.0 ? segment.position_ramp_s : segment.ramp_s;
}

// The device's position (world frame, m) at time_s. Kept apart from its
// orientation because EvaluateSegment needs the position at three times (the
// accelerometer's linear acceleration by central differences) but the
// orientation at one: the trigonometry of OrientationFromAngles is the
// dominant cost of a simulated sample.
Eigen::Vector3d PositionAt(const Segment& segment, double time_s) noexcept {
  const double local = time_s - segment.start_s;
  const double omega = 2.0 * kPi / segment.period_s;
  const double amp = segment.amplitude_scale;
  switch (segment.kind) {
    case SegmentKind::kHold:
    case SegmentKind::kWobbleTurn:
      return segment.p0_world_m;
    case SegmentKind::kBlend: {
      const double s = SmoothStep(local / segment.duration_s);
      return segment.p0_world_m + s * (segment.p1_world_m - segment.p0_world_m);
    }
    case SegmentKind::kFigureEight: {
      const double e_position = Envelope(segment, local, PositionRamp(segment)) * amp;
      const double phase = omega * local;
      const Eigen::Vector3d offset(kEightSideM * std::sin(phase), 0.0,
                                   kEightUpM * std::sin(2.0 * phase));
      return segment.p0_world_m + e_position * offset;
    }
    case SegmentKind::kSwing: {
      const double e_position = Envelope(segment, local, PositionRamp(segment)) * amp;
      const double phase = omega * local;
      const Eigen::Vector3d arc =
          kSwingM * std::sin(phase) * Eigen::Vector3d(1.0, 0.0, 1.0).normalized();
      return segment.p0_world_m + e_position * arc;
    }
  }
  return segment.p0_world_m;
}

// The device's orientation (R_world_device as a quaternion) at time_s.
Eigen::Quaterniond OrientationAt(const Segment& segment, double time_s) noexcept {
  const double local = time_s - segment.start_s;
  const double omega = 2.0 * kPi / segment.period_s;
  const double amp = segment.amplitude_scale;
  switch (segment.kind) {
    case SegmentKind::kHold:
      return OrientationFromAngles(segment.a0);
    case SegmentKind::kBlend: {
      const double s = SmoothStep(local / segment.duration_s);
      const SimAngles a{
          segment.a0.heading_deg + s * (segment.a1.heading_deg - segment.a0.heading_deg),
          segment.a0.elevation_deg + s * (segment.a1.elevation_deg - segment.a0.elevation_deg),
          segment.a0.twist_deg + s * (segment.a1.twist_deg - segment.a0.twist_deg)};
      return OrientationFromAngles(a);
    }
    case SegmentKind::kFigureEight: {
      const double e = Envelope(segment, local, segment.ramp_s) * amp;
      const double phase = omega * local;
      const SimAngles a{
          segment.a0.heading_deg + e * kEightHeadingDeg * std::sin(phase),
          segment.a0.elevation_deg + e * kEightElevationDeg * std::sin(2.0 * phase),
          segment.a0.twist_deg + e * kEightTwistDeg * std::sin(phase + segment.phase_rad)};
      return OrientationFromAngles(a);
    }
    case SegmentKind::kSwing: {
      const double e = Envelope(segment, local, segment.ramp_s) * amp;
      const double phase = omega * local;
      const Eigen::Vector3d diagonal = Eigen::Vector3d(1.0, 1.0, 0.0).normalized();
      const Eigen::Quaterniond q =
          OrientationFromAngles(segment.a0) *
          Eigen::Quaterniond(Eigen::AngleAxisd(e * kSwingDeg * kDegToRad * std::sin(phase),
                                               diagonal)) *
          Eigen::Quaterniond(Eigen::AngleAxisd(
              e * kSwingWobbleDeg * kDegToRad * std::sin(2.0 * phase + segment.phase_rad),
              Eigen::Vector3d::UnitZ()));
      return q.normalized();
    }
    case SegmentKind::kWobbleTurn: {
      const double clamped = std::clamp(local, 0.0, segment.duration_s);
      const double e = Envelope(segment, clamped, segment.ramp_s) * amp;
      const double cycles = segment.duration_s / segment.period_s;
      // Heading advances 360° per period; smoothstep-shaped at both ends so
      // the turn starts and stops without a jerk.
      const double total_deg = 360.0 * cycles;
      const double ramp = std::min(segment.ramp_s, 0.5 * segment.duration_s);
      // Piecewise: accelerate over ramp, constant rate, decelerate.
      const double rate = total_deg / (segment.duration_s - ramp);  // deg/s at full speed
      double heading;
      if (clamped < ramp) {
        // ∫ SmoothStep-like velocity; integrate the quintic ramp: rate·ramp·I(s)
        const double s = clamped / ramp;
        heading = rate * ramp * (s * s * s * s * s * s - 3.0 * s * s * s * s * s +
                                 2.5 * s * s * s * s);
      } else if (clamped > segment.duration_s - ramp) {
        const double s = (segment.duration_s - clamped) / ramp;
        heading = total_deg - rate * ramp * (s * s * s * s * s * s - 3.0 * s * s * s * s * s +
                                              2.5 * s * s * s * s);
      } else {
        heading = rate * ramp * 0.5 + rate * (clamped - ramp);
      }
      const double phase = omega * clamped;
      const SimAngles a{
          segment.a0.heading_deg + heading,
          segment.a0.elevation_deg + e * kWobbleElevationDeg * std::sin(2.0 * phase),
          segment.a0.twist_deg + e * kWobbleTwistDeg * std::sin(3.0 * phase + segment.phase_rad)};
      return OrientationFromAngles(a);
    }
  }
  return Eigen::Quaterniond::Identity();
}

}  // namespace

Eigen::Quaterniond OrientationFromAngles(const SimAngles& angles) noexcept {
  return Eigen::Quaterniond(
             Eigen::AngleAxisd(-angles.heading_deg * kDegToRad, Eigen::Vector3d::UnitZ()) *
             Eigen::AngleAxisd(angles.elevation_deg * kDegToRad, Eigen::Vector3d::UnitX()) *
             Eigen::AngleAxisd(angles.twist_deg * kDegToRad, Eigen::Vector3d::UnitY()))
      .normalized();
}

double SmoothStep(double s) noexcept {
  if (s <= 0.0) return 0.0;
  if (s >= 1.0) return 1.0;
  return s * s * s * (s * (6.0 * s - 15.0) + 10.0);
}

SimAngles Segment::EndAngles() const noexcept {
  switch (kind) {
    case SegmentKind::kBlend:
      return a1;
    case SegmentKind::kWobbleTurn:
      return {a0.heading_deg + 360.0 * duration_s / period_s, a0.elevation_deg, a0.twist_deg};
    default:
      return a0;
  }
}

Eigen::Vector3d Segment::EndPosition() const noexcept {
  return kind == SegmentKind::kBlend ? p1_world_m : p0_world_m;
}

TrajectoryPoint EvaluateSegment(const Segment& segment, double time_s) noexcept {
  TrajectoryPoint point;
  point.q_world_device = OrientationAt(segment, time_s);
  point.position_world_m = PositionAt(segment, time_s);
  constexpr double kStep = 1e-3;
  const Eigen::Vector3d before = PositionAt(segment, time_s - kStep);
  const Eigen::Vector3d after = PositionAt(segment, time_s + kStep);
  point.linear_accel_world_mps2 =
      (after - 2.0 * point.position_world_m + before) / (kStep * kStep);
  if (segment.kind == SegmentKind::kBlend) {
    const double s = SmoothStep((time_s - segment.start_s) / segment.duration_s);
    point.field_scale = segment.field_scale0 + s * (segment.field_scale1 - segment.field_scale0);
  } else {
    point.field_scale = segment.field_scale0;
  }
  point.still = segment.kind == SegmentKind::kHold;
  return point;
}

}  // namespace compassd
