// compassd — tilt-compensated heading from the corrected field and gravity.
//
// Frames and conventions (compassd/imu_sample.h): device X to the right, Y
// forward (towards the top edge), Z out of the face. At rest the
// accelerometer reads the specific force a = +g on the axis pointing up, so
// the unit vector u = a/|a| is "up" expressed in the device frame. The
// magnetic field m (hard iron already removed: mag_cal_device_uT) points to
// magnetic north and, in the northern hemisphere, downwards.
//
//   heading = clockwise angle, seen from above, from magnetic north to the
//             horizontal projection of the device's +Y axis, in [0, 360).
//
// The paper's tilt compensation (eqs. 1–5). With the normalised
// accelerometer vector u = (Ax, Ay, Az):
//
//   (3)  roll  r = asin(Ax)                  + when the right edge (+X) is raised
//        pitch p = asin(Ay / √(1 − Ax²))     + when the top edge (+Y) is raised
//
// i.e. R_world_device = Rz(−ψ)·Ry(−r)·Rx(p) with world = East-North-Up; the
// field is rotated back to the horizontal (eq. 4)
//
//        m_h = Ry(−r)·Rx(p)·m,    (a rotation taking u to (0, 0, 1))
//
// and eq. 5 gives the azimuth ψ = atan2(−m_h.x, m_h.y) of the levelled
// frame's Y axis. Two facts make us evaluate that geometry in a closed form
// instead of through the angles:
//   * With both r and p non-zero, the levelled frame's Y axis is not the
//     horizontal projection of +Y (the paper's order puts roll outermost):
//     +Y lies at azimuth atan2(−sin r·sin p, cos p) inside the levelled
//     frame. The heading of +Y is ψ plus that angle.
//   * The angles are singular where the geometry is not: at Ax = ±1 (device
//     on its side, +Y horizontal, heading perfectly defined) eq. 3 divides
//     0 by 0, and asin cannot tell face up from face down (Az < 0).
// Writing the levelled horizontal plane with vectors gives the same heading
// for every orientation with |r|, |p| < 90° (the paper's domain; the tests
// check the agreement with eqs. 1–5 + the azimuth correction) and the
// correct one everywhere else:
//
//   north_h = m − (m·u)·u                    horizontal part of the field
//   east_h  = north_h × u = m × u            (north × up = east)
//   heading = atan2(+Y·east_h, +Y·north_h)
//           = atan2(m_z·u_x − m_x·u_z,  m_y − (m·u)·u_y)
//
// (+Y's own vertical part drops out because east_h and north_h are
// horizontal.) Cost: a dozen multiplications and one atan2; noexcept, no
// allocation, no branches on the data other than the validity checks.
//
// Validity (HeadingSolution::quality / invalid_reason, checked in this order):
//   kNonFinite          any NaN/Inf in either input;
//   kFreeFall           |a| < free_fall_mps2: no gravity reference;
//   kVertical           +Y within vertical_limit_deg of the vertical
//                       (|u_y| > cos(vertical_limit_deg)): +Y has no
//                       horizontal projection to take a heading of;
//   kNoHorizontalField  |north_h| < min_horizontal_field_uT (e.g. inside a
//                       field-cancelling coil, or at the magnetic pole).
// An invalid solution has every angle 0 except the pitch/roll/inclination
// that could be computed (never NaN). A valid solution whose ||a| − g| >
// accel_tolerance_mps2 has quality kAccelerating (the accelerometer sees
// linear acceleration, so the tilt, and the heading, are unreliable).
//
// Reported angles: pitch_deg and roll_deg are eq. 3 (degrees, in
// [−90, 90]); where eq. 3 is 0/0 (Ax = ±1) pitch is reported as 0. They do
// not distinguish face up from face down (the heading does).
// inclination_deg = asin(−m·u/|m|), positive when the field points below the
// horizontal. true_heading_deg = magnetic_heading_deg + declination_deg,
// wrapped into [0, 360).
#ifndef COMPASSD_HEADING_SOLVER_H_
#define COMPASSD_HEADING_SOLVER_H_

#include <cstdint>
#include <string>
#include <string_view>

#include <Eigen/Core>

namespace compassd {

// The [heading] table of the config file.
struct HeadingOptions {
  double declination_deg = 0.0;         // true = magnetic + declination (east positive), [-180, 180]
  double vertical_limit_deg = 5.0;      // +Y within this angle of vertical → invalid, [0, 45]
  double free_fall_mps2 = 3.0;          // |a| below this → invalid (no gravity reference), [0, 9]
  double accel_tolerance_mps2 = 1.0;    // ||a| − g| above this → quality kAccelerating, (0, 20]
  double gravity_mps2 = 9.81;           // g for the tolerance check, [9.7, 9.9]
  double min_horizontal_field_uT = 1.0; // horizontal field below this → invalid, [0, 50]

  // Returns false and explains in *error ("heading.<key>: must be in ...,
  // got ...") if a value is out of range or non-finite.
  bool Validate(std::string* error) const;
};

enum class HeadingQuality : uint8_t {
  kInvalid = 0,      // no heading (see HeadingSolution::invalid_reason)
  kAccelerating = 1, // heading computed, but |a| far from g: tilt is unreliable
  kGood = 2,
};

enum class HeadingInvalidReason : uint8_t {
  kNone = 0,
  kNonFinite = 1,       // NaN/Inf in the input
  kFreeFall = 2,        // |a| far below g
  kVertical = 3,        // +Y near vertical: heading undefined
  kNoHorizontalField = 4,  // horizontal field component vanishes
};

std::string_view ToString(HeadingQuality quality);
std::string_view ToString(HeadingInvalidReason reason);

struct HeadingSolution {
  HeadingQuality quality = HeadingQuality::kInvalid;
  HeadingInvalidReason invalid_reason = HeadingInvalidReason::kNone;
  double magnetic_heading_deg = 0.0;  // [0, 360); 0 when invalid (never NaN)
  double true_heading_deg = 0.0;      // magnetic + declination, [0, 360); 0 when invalid
  double pitch_deg = 0.0;             // eq. 3, + = top edge raised, [-90, 90]
  double roll_deg = 0.0;              // eq. 3, + = right edge raised, [-90, 90]
  double inclination_deg = 0.0;       // dip of the corrected field below horizontal

  bool valid() const { return quality != HeadingQuality::kInvalid; }
};

// Pure function; noexcept, no allocation. `options` is assumed valid
// (Validate() at the API edge that reads it).
HeadingSolution SolveHeading(const Eigen::Vector3d& mag_cal_device_uT,
                             const Eigen::Vector3d& accel_device_mps2,
                             const HeadingOptions& options) noexcept;

// Wraps any finite angle into [0, 360) (exactly 360 never comes out).
double WrapDegrees360(double angle_deg) noexcept;

}  // namespace compassd

#endif  // COMPASSD_HEADING_SOLVER_H_
