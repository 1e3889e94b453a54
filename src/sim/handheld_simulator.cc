// compassd — the endless "handled like a phone" stream (see
// sim/handheld_simulator.h).
#include "sim/handheld_simulator.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "sim/option_checks.h"
#include "sim/sequenced_draws.h"

namespace compassd {
namespace {

using sim_internal::InRange;

constexpr double kPi = 3.14159265358979323846;
constexpr uint64_t kNoiseSeedSalt = 0x6e6f697365ULL;  // "noise"
constexpr double kMagnetDurationS = 2.0;

Eigen::Vector3d RandomUnitVector(SimRandom* rng) noexcept {
  Eigen::Vector3d v;
  do {
    v = DrawVector3([rng] { return rng->Normal(); });
  } while (v.norm() < 1e-6);
  return v.normalized();
}

}  // namespace

bool HandheldOptions::Validate(std::string* error) const {
  return InRange("max_tilt_deg", max_tilt_deg, 0.0, 80.0, error) &&
         InRange("magnets_per_minute", magnets_per_minute, 0.0, 60.0, error) &&
         InRange("magnet_peak_uT", magnet_peak_uT, 0.0, 2000.0, error) &&
         InRange("rest_probability", rest_probability, 0.0, 1.0, error);
}

HandheldSimulator::HandheldSimulator(const SimDeviceOptions& device,
                                     const HandheldOptions& handheld)
    : device_(device), handheld_(handheld), sensor_(device) {
  std::string error;
  if (!device.Validate(&error) || !handheld.Validate(&error)) {
    throw std::invalid_argument("HandheldSimulator: " + error);
  }
  Reset();
}

void HandheldSimulator::Reset() noexcept {
  trajectory_rng_.Seed(device_.seed);
  noise_rng_.Seed(device_.seed ^ kNoiseSeedSalt);
  sample_index_ = 0;
  // Start resting face up at a random heading for 2 s.
  move_ = Segment{};
  move_.kind = SegmentKind::kHold;
  move_.start_s = 0.0;
  move_.duration_s = 2.0;
  move_.a0 = SimAngles{trajectory_rng_.Uniform(0.0, 360.0), 0.0, 0.0};
  move_.a1 = move_.a0;
  magnet_start_s_ = -1.0;
  ScheduleMagnet(0.0);
}

void HandheldSimulator::ScheduleMagnet(double after_s) noexcept {
  const double rate_per_s = handheld_.magnets_per_minute / 60.0;
  if (!(rate_per_s > 0.0) || !(handheld_.magnet_peak_uT > 0.0)) {
    magnet_start_s_ = -1.0;
    return;
  }
  // Exponential waiting time (Poisson arrivals).
  const double u = 1.0 - trajectory_rng_.Uniform();  // (0, 1]
  magnet_start_s_ = after_s - std::log(u) / rate_per_s;
  magnet_duration_s_ = kMagnetDurationS;
  magnet_direction_world_ = RandomUnitVector(&trajectory_rng_);
}

void HandheldSimulator::StartNextMove() noexcept {
  Segment next;
  next.start_s = move_.end_s();
  next.a0 = move_.EndAngles();
  // Keep the heading angle bounded (the pose does not change).
  next.a0.heading_deg = std::fmod(next.a0.heading_deg, 360.0);
  if (next.a0.heading_deg < 0.0) next.a0.heading_deg += 360.0;
  next.p0_world_m = move_.EndPosition();
  next.a1 = next.a0;
  next.p1_world_m = next.p0_world_m;
  SimRandom& rng = trajectory_rng_;
  const double pick = rng.Uniform();
  if (pick < handheld_.rest_probability) {
    next.kind = SegmentKind::kHold;
    next.duration_s = rng.Uniform(1.0, 6.0);
  } else {
    const double which = rng.Uniform();
    // Hand drift: a few centimetres, pulled back towards the origin.
    const Eigen::Vector3d drift = DrawVector3([&rng] { return rng.Uniform(-0.05, 0.05); });
    if (which < 0.35) {  // turn about the vertical
      const double sweep_deg = rng.Uniform(30.0, 360.0);
      const double sign = rng.Uniform() < 0.5 ? -1.0 : 1.0;
      next.kind = SegmentKind::kBlend;
      next.a1.heading_deg = next.a0.heading_deg + sign * sweep_deg;
      next.duration_s = 2.0 + 6.0 * sweep_deg / 360.0;
      next.p1_world_m = 0.8 * next.p0_world_m + drift;
    } else if (which < 0.65) {  // tilt change
      next.kind = SegmentKind::kBlend;
      next.a1.elevation_deg = rng.Uniform(-handheld_.max_tilt_deg, handheld_.max_tilt_deg);
      next.a1.twist_deg = rng.Uniform(-handheld_.max_tilt_deg, handheld_.max_tilt_deg);
      next.duration_s = rng.Uniform(1.0, 3.0);
      next.p1_world_m = 0.8 * next.p0_world_m + drift;
    } else {  // wobble: a short figure-eight-like hand motion
      next.kind = SegmentKind::kFigureEight;
      next.period_s = rng.Uniform(2.0, 4.0);
      next.duration_s = next.period_s;
      next.ramp_s = 0.3 * next.period_s;
      next.position_ramp_s = 0.5 * next.period_s;
      next.amplitude_scale = rng.Uniform(0.3, 0.6);
      next.phase_rad = rng.Uniform(0.0, 2.0 * kPi);
    }
  }
  move_ = next;
}

void HandheldSimulator::Next(SimSample* sample) noexcept {
  const int64_t index = sample_index_++;
  const double time_s = static_cast<double>(index) / device_.rate_hz;
  while (time_s >= move_.end_s()) StartNextMove();
  while (magnet_start_s_ >= 0.0 && time_s >= magnet_start_s_ + magnet_duration_s_) {
    ScheduleMagnet(magnet_start_s_ + magnet_duration_s_);
  }
  const TrajectoryPoint point = EvaluateSegment(move_, time_s);
  Eigen::Vector3d disturbance_world_uT = Eigen::Vector3d::Zero();
  bool disturbed = false;
  if (magnet_start_s_ >= 0.0) {
    const double bump = RaisedCosine(time_s, magnet_start_s_, magnet_duration_s_);
    if (bump > 0.0) {
      disturbance_world_uT = handheld_.magnet_peak_uT * bump * magnet_direction_world_;
      disturbed = true;
    }
  }
  sensor_.Measure(index, point, disturbance_world_uT, device_.hard_iron_offset_uT, disturbed,
                  false, &noise_rng_, sample);
}

}  // namespace compassd
