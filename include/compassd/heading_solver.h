// compassd — tilt-compensated heading from the corrected field and gravity.
//
// OWNER NOTE (remove when written): long-prose comment with the paper's
// eqs. 1–5, the frame convention (see imu_sample.h), the singularities and
// the validity/quality rules.
//
// heading = clockwise angle from magnetic north to the horizontal projection
// of the device's +Y axis, in [0, 360) degrees.
#ifndef COMPASSD_HEADING_SOLVER_H_
#define COMPASSD_HEADING_SOLVER_H_

#include <cstdint>
#include <string>

#include <Eigen/Core>

namespace compassd {

// The [heading] table of the config file.
struct HeadingOptions {
  double declination_deg = 0.0;         // true = magnetic + declination (east positive)
  double vertical_limit_deg = 5.0;      // |pitch| within this of 90° → invalid (+Y near vertical)
  double free_fall_mps2 = 3.0;          // |a| below this → invalid (no gravity reference)
  double accel_tolerance_mps2 = 1.0;    // ||a| − g| above this → quality lowered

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

struct HeadingSolution {
  HeadingQuality quality = HeadingQuality::kInvalid;
  HeadingInvalidReason invalid_reason = HeadingInvalidReason::kNone;
  double magnetic_heading_deg = 0.0;  // [0, 360); 0 when invalid (never NaN)
  double true_heading_deg = 0.0;      // magnetic + declination, [0, 360)
  double pitch_deg = 0.0;             // eq. 3 convention (see above)
  double roll_deg = 0.0;
  double inclination_deg = 0.0;       // dip of the corrected field below horizontal

  bool valid() const { return quality != HeadingQuality::kInvalid; }
};

// Pure function; noexcept, no allocation.
HeadingSolution SolveHeading(const Eigen::Vector3d& mag_cal_device_uT,
                             const Eigen::Vector3d& accel_device_mps2,
                             const HeadingOptions& options) noexcept;

}  // namespace compassd

#endif  // COMPASSD_HEADING_SOLVER_H_
