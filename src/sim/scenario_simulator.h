// compassd — finite simulated scenarios: the paper's experiment and the
// situations users meet (compass-sim, compass-bench, tests).
//
// A scenario is a fixed sequence of phases (rest, figure eight, turn, ...)
// over which a smooth trajectory R_world_device(t), p_world(t) is evaluated
// at the sample rate; SimDeviceOptions turns it into sensor readings (see
// sim/sim_types.h for frames and physics). Every scenario starts with the
// device resting face up, top edge towards magnetic north rotated by a
// seed-dependent heading, for 1 s (so a calibrator sees a still start);
// motion amplitudes vary by ±10 % with the seed. Hand motions ramp in and
// out smoothly (angles over 0.15·T, translation over T/2), so the
// accelerometer sees hand-like linear acceleration (a few m/s²) and no jumps.
//
// Scenarios (name: what happens; meaning of `repetitions`, default, max):
//
//   paper_a         The paper's motion A: the device draws figures of eight
//                   in the air (yaw ±75°, pitch ±55°, roll ±45° at periods
//                   T, T/2, T; hand translation ±0.25 m / ±0.12 m), then is
//                   carried (1 s) into a coil that cancels the Earth's field
//                   and rests there for coil_rest_s: the magnetometer then
//                   reads the bare offset (the paper's reference).
//                   repetitions = number of figures, 1, max 5.
//   paper_b         The paper's motion B: the device swung back and forth
//                   about the diagonal of its face (±80°, one swing = out
//                   and back in T, with a ±25° wobble about Z at 2/T and a
//                   ±0.3 m diagonal hand arc), then the coil as in paper_a.
//                   repetitions = number of swings, 1, max 5.
//   flat_turns      Face up on a table, slow 360° turns alternately
//                   clockwise and anticlockwise, turn_period_s each, 1 s rest
//                   between. repetitions = number of turns, 2, max 20.
//   tilted_turn     Tilt up (2 s) to pitch tilt_pitch_deg / roll tilt_roll_deg
//                   (eq. 3 angles of compassd/heading_solver.h), rest 1 s,
//                   slow 360° turns about the vertical (turn_period_s each),
//                   rest 1 s, tilt down (2 s), rest 1 s.
//                   repetitions = number of turns, 1, max 20.
//   rest            Lying still face up for rest_duration_s.
//                   repetitions = number of rest_duration_s blocks, 1, max 60.
//   offset_step     repetitions × paper_a figures, then the hard-iron offset
//                   jumps by offset_step_uT and stays (e.g. a speaker magnet
//                   moved), then 2 × repetitions more figures with a 1 s rest
//                   in between. repetitions = figures before the step, 3, max 20.
//   passing_magnet  Slow tilted turning (figure-eight-like wobble, 8 s per
//                   cycle) while a magnet passes: a world-frame field bump of
//                   magnet_peak_uT (raised-cosine envelope over
//                   magnet_duration_s) in a fixed direction, one pass per
//                   cycle, with 2 undisturbed cycles first.
//                   repetitions = number of passes, 1, max 20.
//   handheld        A finite stretch of the "handled like a phone" stream of
//                   HandheldSimulator (turns, rests, tilts, occasional magnet).
//                   repetitions = minutes, 1, max 60.
//
// T = motion_period_s (default 2 s; the paper's hand motions take 1–3 s).
// The same options (seed included) always give the same samples.
#ifndef COMPASSD_SIM_SCENARIO_SIMULATOR_H_
#define COMPASSD_SIM_SCENARIO_SIMULATOR_H_

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "sim/sim_types.h"

namespace compassd {

enum class SimScenario : uint8_t {
  kPaperA = 0,
  kPaperB = 1,
  kFlatTurns = 2,
  kTiltedTurn = 3,
  kRest = 4,
  kOffsetStep = 5,
  kPassingMagnet = 6,
  kHandheld = 7,
};

struct SimScenarioInfo {
  SimScenario scenario;
  std::string_view name;         // as accepted by ParseSimScenario, e.g. "paper_a"
  std::string_view summary;      // one line for --list
  std::string_view repetitions;  // what `repetitions` counts, e.g. "figures of eight"
  int default_repetitions;
  int max_repetitions;
};

// Every scenario, in enum order.
std::span<const SimScenarioInfo> SimScenarios();
const SimScenarioInfo& Info(SimScenario scenario);
std::string_view ToString(SimScenario scenario);
// Accepts the names of SimScenarios(); false for anything else.
bool ParseSimScenario(std::string_view name, SimScenario* scenario);

struct SimScenarioOptions {
  SimScenario scenario = SimScenario::kPaperA;
  int repetitions = 0;  // 0 = the scenario's default; else in [1, max]
  SimDeviceOptions device;

  double motion_period_s = 2.0;   // T: one figure of eight / one swing, [0.5, 10]
  double coil_rest_s = 5.0;       // rest in the coil (paper_a/b), [0, 600]
  double turn_period_s = 20.0;    // one 360° turn (flat_turns, tilted_turn), [2, 600]
  double tilt_pitch_deg = 30.0;   // tilted_turn, [-80, 80]
  double tilt_roll_deg = 20.0;    // tilted_turn, [-80, 80]
  double rest_duration_s = 60.0;  // rest, per repetition, [1, 3600]
  // offset_step: added to the offset after the step, device frame, µT.
  Eigen::Vector3d offset_step_uT = Eigen::Vector3d(60.0, 0.0, 0.0);
  double magnet_peak_uT = 80.0;     // passing_magnet/handheld peak, [0, 2000]
  double magnet_duration_s = 2.0;   // passing_magnet: length of one pass, [0.1, 60]

  bool Validate(std::string* error) const;
  int effective_repetitions() const;
};

// A stretch of a scenario, for evaluation (e.g. "score the offset during the
// coil rest"). Phases tile [0, duration) without gaps.
struct SimPhase {
  std::string label;  // "start rest", "figure 3", "carry into coil", "coil rest", ...
  double start_s = 0.0;
  double end_s = 0.0;
  bool still = false;      // the device rests during the whole phase
  bool disturbed = false;  // a disturbance is active (during part of) the phase
  bool in_coil = false;
  bool motion = false;     // one of the counted motions (figure, swing, turn, pass)
};

class ScenarioSimulator {
 public:
  // Throws std::invalid_argument (with the Validate() message) if the
  // options are invalid. Not for the realtime loop.
  explicit ScenarioSimulator(const SimScenarioOptions& options);
  ~ScenarioSimulator();
  ScenarioSimulator(ScenarioSimulator&&) noexcept;
  ScenarioSimulator& operator=(ScenarioSimulator&&) noexcept;

  const SimScenarioOptions& options() const;
  double duration_s() const;
  int64_t sample_count() const;  // = floor(duration_s · rate_hz)
  const std::vector<SimPhase>& phases() const;
  // Number of counted motions (phases with motion = true).
  int motion_count() const;

  // Produces the next sample; false (and *sample untouched) after the last.
  bool Next(SimSample* sample) noexcept;
  // Rewinds to the first sample; the stream repeats exactly.
  void Reset() noexcept;

  // Convenience: every remaining sample.
  std::vector<SimSample> GenerateAll();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace compassd

#endif  // COMPASSD_SIM_SCENARIO_SIMULATOR_H_
