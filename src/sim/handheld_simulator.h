// compassd — an endless "handled like a phone" sample stream: the daemon's
// built-in sim sensor.
//
// The device is picked up, turned, tilted, put down and left resting, in a
// random but smooth sequence of moves drawn from the seed: rests (1–6 s),
// turns about the vertical (30°–360° in either direction, 2–8 s), tilt
// changes (new pitch/roll within ±max_tilt_deg, 1–3 s), wobbles (a short
// figure-eight-like hand motion, 2–4 s) that give the calibrator the
// orientation variety it needs. Now and then (Poisson, magnets_per_minute)
// a magnet passes: a world-frame field bump of magnet_peak_uT with a
// raised-cosine envelope over 2 s. Physics and frames: sim/sim_types.h.
//
// Realtime contract: Next() is noexcept and performs no heap allocation,
// no I/O and no locking; its cost is constant per sample. All state lives
// inside the object (fixed size).
#ifndef COMPASSD_SIM_HANDHELD_SIMULATOR_H_
#define COMPASSD_SIM_HANDHELD_SIMULATOR_H_

#include <cstdint>
#include <string>

#include "sim/sensor_model.h"
#include "sim/sim_random.h"
#include "sim/sim_types.h"
#include "sim/trajectory.h"

namespace compassd {

struct HandheldOptions {
  double max_tilt_deg = 40.0;        // pitch/roll range of tilt moves, [0, 80]
  double magnets_per_minute = 0.5;   // mean rate of passing magnets, [0, 60]; 0 = none
  double magnet_peak_uT = 80.0;      // [0, 2000]
  double rest_probability = 0.3;     // share of moves that are rests, [0, 1]

  bool Validate(std::string* error) const;
};

class HandheldSimulator {
 public:
  // Throws std::invalid_argument (with the Validate() message) if either
  // options struct is invalid. Call outside the realtime loop.
  HandheldSimulator(const SimDeviceOptions& device, const HandheldOptions& handheld);

  // The next sample, at time sample_index / rate_hz. Never ends.
  void Next(SimSample* sample) noexcept;
  // Back to the first sample; the stream repeats exactly.
  void Reset() noexcept;

  const SimDeviceOptions& device_options() const noexcept { return device_; }
  const HandheldOptions& handheld_options() const noexcept { return handheld_; }
  int64_t samples_produced() const noexcept { return sample_index_; }

 private:
  // The trajectory is a chain of moves (trajectory.h segments); each starts
  // from the pose where the previous one ended.
  void StartNextMove() noexcept;
  void ScheduleMagnet(double after_s) noexcept;

  SimDeviceOptions device_;
  HandheldOptions handheld_;
  SimRandom trajectory_rng_;  // moves and magnets
  SimRandom noise_rng_;       // sensor noise (separate: noise settings don't change the path)
  SimSensorModel sensor_;
  int64_t sample_index_ = 0;
  Segment move_;
  double magnet_start_s_ = -1.0;  // < 0: none scheduled
  double magnet_duration_s_ = 2.0;
  Eigen::Vector3d magnet_direction_world_ = Eigen::Vector3d::UnitX();
};

}  // namespace compassd

#endif  // COMPASSD_SIM_HANDHELD_SIMULATOR_H_
