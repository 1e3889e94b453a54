// compassd — smooth trajectories of the simulated device (internal to
// compassd_sim).
//
// A trajectory is a chain of segments. Each segment is a closed-form pose
// curve on [start_s, start_s + duration_s] that begins and ends at rest
// (zero linear velocity and acceleration: quintic smoothstep blends, and
// hand motions multiplied by a C²-smooth envelope), so consecutive segments
// join without jumps in position, velocity or acceleration. Outside its
// interval a segment continues its end pose, which makes the central
// difference used for the linear acceleration valid at the joints.
//
// Orientation is parametrised by three angles chosen so that the heading
// of +Y is exact: R_world_device = Rz(−heading)·Rx(elevation)·Ry(twist)
// (world East-North-Up): `heading` is the heading of +Y, `elevation` lifts
// the top edge (sin(elevation) = y_up), `twist` turns the device about its
// own +Y axis. These are not the eq. 3 pitch/roll of the heading solver
// (they coincide when one of them is zero).
#ifndef COMPASSD_SIM_TRAJECTORY_H_
#define COMPASSD_SIM_TRAJECTORY_H_

#include <cstdint>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace compassd {

struct SimAngles {
  double heading_deg = 0.0;
  double elevation_deg = 0.0;
  double twist_deg = 0.0;
};

Eigen::Quaterniond OrientationFromAngles(const SimAngles& angles) noexcept;

// Quintic smoothstep 6s⁵ − 15s⁴ + 10s³ on [0, 1], clamped outside: zero
// first and second derivative at both ends.
double SmoothStep(double s) noexcept;

enum class SegmentKind : uint8_t {
  kHold,         // pose a0/p0 held (the device rests)
  kBlend,        // a0 → a1, p0 → p1 by SmoothStep (turns, tilts, carrying)
  kFigureEight,  // the paper's motion A about a0/p0 (period_s per figure)
  kSwing,        // the paper's motion B about a0/p0 (period_s per swing)
  kWobbleTurn,   // continuous 360°-per-period turning with a tilt wobble
};

struct Segment {
  SegmentKind kind = SegmentKind::kHold;
  double start_s = 0.0;
  double duration_s = 1.0;
  SimAngles a0, a1;  // a1 only for kBlend (others end where they start,
                     // except kWobbleTurn which ends at a0 + cycles·360°)
  Eigen::Vector3d p0_world_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d p1_world_m = Eigen::Vector3d::Zero();
  double period_s = 2.0;         // hand motions: one figure / swing / wobble cycle
  double amplitude_scale = 1.0;  // hand motions: scales the angle and position amplitudes
  double ramp_s = 0.3;           // hand motions: envelope rise/fall time of the angles
  // ... of the translation (longer: keeps the linear acceleration hand-like
  // where the motion starts and stops); <= 0 = ramp_s.
  double position_ramp_s = 0.0;
  double phase_rad = 0.0;        // hand motions: seeded variation
  double field_scale0 = 1.0;     // Earth field multiplier at the start (coil: 0)
  double field_scale1 = 1.0;     // ... at the end (kBlend interpolates, others hold field_scale0)

  double end_s() const noexcept { return start_s + duration_s; }
  // The pose where the segment ends (where the next one must start).
  SimAngles EndAngles() const noexcept;
  Eigen::Vector3d EndPosition() const noexcept;
};

struct TrajectoryPoint {
  Eigen::Quaterniond q_world_device = Eigen::Quaterniond::Identity();
  Eigen::Vector3d position_world_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d linear_accel_world_mps2 = Eigen::Vector3d::Zero();
  double field_scale = 1.0;
  bool still = true;
};

// Pose of `segment` at absolute time t (see the continuation rule above).
// Linear acceleration by central difference (h = 1 ms) of the position.
TrajectoryPoint EvaluateSegment(const Segment& segment, double time_s) noexcept;

}  // namespace compassd

#endif  // COMPASSD_SIM_TRAJECTORY_H_
