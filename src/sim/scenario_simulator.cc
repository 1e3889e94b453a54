// compassd — finite simulated scenarios (see sim/scenario_simulator.h).
#include "sim/scenario_simulator.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "sim/option_checks.h"
#include "sim/sequenced_draws.h"

#include "sim/handheld_simulator.h"
#include "sim/sensor_model.h"
#include "sim/sim_random.h"
#include "sim/trajectory.h"

namespace compassd {
namespace {

using sim_internal::InRange;

constexpr double kPi = 3.14159265358979323846;
constexpr uint64_t kNoiseSeedSalt = 0x6e6f697365ULL;  // "noise", as the handheld stream
constexpr double kStartRestS = 1.0;

constexpr std::array<SimScenarioInfo, 8> kScenarios = {{
    {SimScenario::kPaperA, "paper_a",
     "paper motion A: figures of eight drawn with the device, then rest in a field-cancelling coil",
     "figures of eight", 1, 5},
    {SimScenario::kPaperB, "paper_b",
     "paper motion B: the device swung diagonally, then rest in a field-cancelling coil",
     "swings", 1, 5},
    {SimScenario::kFlatTurns, "flat_turns",
     "face up on a table, slow 360-degree turns alternately clockwise and anticlockwise", "turns",
     2, 20},
    {SimScenario::kTiltedTurn, "tilted_turn",
     "slow 360-degree turns about the vertical while held tilted (pitch 30, roll 20 deg)", "turns",
     1, 20},
    {SimScenario::kRest, "rest", "lying still face up", "rest blocks of rest_duration_s", 1, 60},
    {SimScenario::kOffsetStep, "offset_step",
     "figures of eight, then the hard-iron offset jumps (60 uT) and stays, then more figures",
     "figures before the step", 3, 20},
    {SimScenario::kPassingMagnet, "passing_magnet",
     "slow tilted turning while a magnet passes by (80 uT peak over 2 s) once per cycle",
     "magnet passes", 1, 20},
    {SimScenario::kHandheld, "handheld",
     "handled like a phone: turns, rests, tilts, wobbles, an occasional passing magnet", "minutes",
     1, 60},
}};

struct MagnetPass {
  double start_s = 0.0;
  double duration_s = 2.0;
  Eigen::Vector3d direction_world = Eigen::Vector3d::UnitX();
};

// Appends segments and the phases that describe them.
class Builder {
 public:
  Builder(std::vector<Segment>* segments, std::vector<SimPhase>* phases)
      : segments_(segments), phases_(phases) {}

  double now() const { return time_s_; }
  const SimAngles& angles() const { return angles_; }
  void set_angles(const SimAngles& angles) { angles_ = angles; }
  double field_scale() const { return field_scale_; }

  void Hold(double duration_s, const std::string& label) {
    Segment segment = Base(SegmentKind::kHold, duration_s);
    Push(segment);
    AddPhase(label, duration_s, /*still=*/true, /*motion=*/false);
  }
  void Blend(double duration_s, const SimAngles& to, const Eigen::Vector3d& to_position,
             double to_field_scale, const std::string& label, bool motion) {
    Segment segment = Base(SegmentKind::kBlend, duration_s);
    segment.a1 = to;
    segment.p1_world_m = to_position;
    segment.field_scale1 = to_field_scale;
    Push(segment);
    AddPhase(label, duration_s, false, motion);
    field_scale_ = to_field_scale;
  }
  // `count` repetitions of a periodic hand motion as one segment (so the
  // motion flows from one repetition into the next); one phase each.
  void HandMotion(SegmentKind kind, int count, double period_s, double amplitude_scale,
                  double phase_rad, const std::string& label) {
    Segment segment = Base(kind, count * period_s);
    segment.period_s = period_s;
    segment.amplitude_scale = amplitude_scale;
    segment.phase_rad = phase_rad;
    segment.ramp_s = 0.15 * period_s;
    segment.position_ramp_s = 0.5 * period_s;
    const double start = time_s_;
    Push(segment);
    const double saved = time_s_;
    time_s_ = start;
    for (int k = 1; k <= count; ++k) {
      AddPhase(label + " " + std::to_string(k), period_s, false, true);
    }
    time_s_ = saved;
  }
  void MarkDisturbedPhases(double from_s, double to_s) {
    for (SimPhase& phase : *phases_) {
      if (phase.start_s < to_s && phase.end_s > from_s) phase.disturbed = true;
    }
  }

 private:
  Segment Base(SegmentKind kind, double duration_s) const {
    Segment segment;
    segment.kind = kind;
    segment.start_s = time_s_;
    segment.duration_s = duration_s;
    segment.a0 = angles_;
    segment.a1 = angles_;
    segment.p0_world_m = position_;
    segment.p1_world_m = position_;
    segment.field_scale0 = field_scale_;
    segment.field_scale1 = field_scale_;
    return segment;
  }
  void Push(const Segment& segment) {
    segments_->push_back(segment);
    time_s_ = segment.end_s();
    angles_ = segment.EndAngles();
    position_ = segment.EndPosition();
  }
  void AddPhase(const std::string& label, double duration_s, bool still, bool motion) {
    SimPhase phase;
    phase.label = label;
    phase.start_s = phases_->empty() ? 0.0 : phases_->back().end_s;
    phase.end_s = phase.start_s + duration_s;
    phase.still = still;
    phase.motion = motion;
    phase.in_coil = still && field_scale_ == 0.0;
    phase.disturbed = field_scale_ != 1.0 || (!still && label.rfind("carry", 0) == 0);
    phases_->push_back(phase);
    if (phase.start_s + duration_s > time_s_) time_s_ = phase.start_s + duration_s;
  }

  std::vector<Segment>* segments_;
  std::vector<SimPhase>* phases_;
  double time_s_ = 0.0;
  SimAngles angles_;
  Eigen::Vector3d position_ = Eigen::Vector3d::Zero();
  double field_scale_ = 1.0;
};

}  // namespace

std::span<const SimScenarioInfo> SimScenarios() { return kScenarios; }

const SimScenarioInfo& Info(SimScenario scenario) {
  for (const SimScenarioInfo& info : kScenarios) {
    if (info.scenario == scenario) return info;
  }
  return kScenarios[0];
}

std::string_view ToString(SimScenario scenario) { return Info(scenario).name; }

bool ParseSimScenario(std::string_view name, SimScenario* scenario) {
  for (const SimScenarioInfo& info : kScenarios) {
    if (info.name == name) {
      *scenario = info.scenario;
      return true;
    }
  }
  return false;
}

int SimScenarioOptions::effective_repetitions() const {
  return repetitions == 0 ? Info(scenario).default_repetitions : repetitions;
}

bool SimScenarioOptions::Validate(std::string* error) const {
  bool known = false;
  for (const SimScenarioInfo& info : kScenarios) known |= info.scenario == scenario;
  if (!known) {
    if (error != nullptr) *error = "scenario: unknown value " + std::to_string(int(scenario));
    return false;
  }
  const SimScenarioInfo& info = Info(scenario);
  if (repetitions != 0 && (repetitions < 1 || repetitions > info.max_repetitions)) {
    if (error != nullptr) {
      *error = "repetitions: " + std::string(info.name) + " takes 1 to " +
               std::to_string(info.max_repetitions) + " " + std::string(info.repetitions) +
               ", got " + std::to_string(repetitions);
    }
    return false;
  }
  return device.Validate(error) &&
         InRange("motion_period_s", motion_period_s, 0.5, 10.0, error) &&
         InRange("coil_rest_s", coil_rest_s, 0.0, 600.0, error) &&
         InRange("turn_period_s", turn_period_s, 2.0, 600.0, error) &&
         InRange("tilt_pitch_deg", tilt_pitch_deg, -80.0, 80.0, error) &&
         InRange("tilt_roll_deg", tilt_roll_deg, -80.0, 80.0, error) &&
         InRange("rest_duration_s", rest_duration_s, 1.0, 3600.0, error) &&
         InRange("offset_step_uT.x", offset_step_uT.x(), -2000.0, 2000.0, error) &&
         InRange("offset_step_uT.y", offset_step_uT.y(), -2000.0, 2000.0, error) &&
         InRange("offset_step_uT.z", offset_step_uT.z(), -2000.0, 2000.0, error) &&
         InRange("magnet_peak_uT", magnet_peak_uT, 0.0, 2000.0, error) &&
         InRange("magnet_duration_s", magnet_duration_s, 0.1, 60.0, error);
}

struct ScenarioSimulator::Impl {
  explicit Impl(const SimScenarioOptions& scenario_options)
      : options(scenario_options), sensor(scenario_options.device) {}

  SimScenarioOptions options;
  SimSensorModel sensor;
  SimRandom noise_rng;
  std::vector<Segment> segments;
  std::vector<SimPhase> phases;
  std::vector<MagnetPass> magnets;
  double offset_step_time_s = std::numeric_limits<double>::infinity();
  double duration_s = 0.0;
  int64_t sample_count = 0;
  int64_t next_index = 0;
  size_t cursor = 0;
  std::optional<HandheldSimulator> handheld;

  void Build();
};

void ScenarioSimulator::Impl::Build() {
  const int n = options.effective_repetitions();
  const double period = options.motion_period_s;
  SimRandom rng(options.device.seed);
  Builder b(&segments, &phases);
  b.set_angles(SimAngles{rng.Uniform(0.0, 360.0), 0.0, 0.0});
  const double amplitude = rng.Uniform(0.9, 1.1);
  const double phase = rng.Uniform(0.0, 2.0 * kPi);

  auto into_coil = [&] {
    SimAngles flat = b.angles();
    flat.elevation_deg = 0.0;
    flat.twist_deg = 0.0;
    b.Blend(1.0, flat, Eigen::Vector3d(0.0, 0.4, -0.2), 0.0, "carry into coil", false);
    if (options.coil_rest_s > 0.0) b.Hold(options.coil_rest_s, "coil rest");
  };

  switch (options.scenario) {
    case SimScenario::kPaperA:
      b.Hold(kStartRestS, "start rest");
      b.HandMotion(SegmentKind::kFigureEight, n, period, amplitude, phase, "figure");
      into_coil();
      break;
    case SimScenario::kPaperB:
      b.Hold(kStartRestS, "start rest");
      b.HandMotion(SegmentKind::kSwing, n, period, amplitude, phase, "swing");
      into_coil();
      break;
    case SimScenario::kFlatTurns:
      b.Hold(kStartRestS, "start rest");
      for (int k = 1; k <= n; ++k) {
        SimAngles to = b.angles();
        to.heading_deg += (k % 2 == 1 ? 360.0 : -360.0);
        b.Blend(options.turn_period_s, to, Eigen::Vector3d::Zero(), 1.0,
                std::string(k % 2 == 1 ? "clockwise" : "anticlockwise") + " turn " +
                    std::to_string(k),
                true);
        b.Hold(1.0, "rest " + std::to_string(k));
      }
      break;
    case SimScenario::kTiltedTurn: {
      b.Hold(kStartRestS, "start rest");
      SimAngles tilted = b.angles();
      // Eq. 3 roll r and pitch p of the heading solver: u = (sin r,
      // sin p cos r, cos p cos r). Convert to the simulator's angles
      // (elevation = asin(u_y), twist = atan2(−u_x, u_z)).
      const double r = options.tilt_roll_deg * kPi / 180.0;
      const double p = options.tilt_pitch_deg * kPi / 180.0;
      const Eigen::Vector3d up(std::sin(r), std::sin(p) * std::cos(r), std::cos(p) * std::cos(r));
      tilted.elevation_deg = std::asin(up.y()) * 180.0 / kPi;
      tilted.twist_deg = std::atan2(-up.x(), up.z()) * 180.0 / kPi;
      b.Blend(2.0, tilted, Eigen::Vector3d::Zero(), 1.0, "tilt up", false);
      b.Hold(1.0, "tilted rest");
      for (int k = 1; k <= n; ++k) {
        SimAngles to = b.angles();
        to.heading_deg += 360.0;
        b.Blend(options.turn_period_s, to, Eigen::Vector3d::Zero(), 1.0,
                "tilted turn " + std::to_string(k), true);
      }
      b.Hold(1.0, "tilted rest after");
      SimAngles flat = b.angles();
      flat.elevation_deg = 0.0;
      flat.twist_deg = 0.0;
      b.Blend(2.0, flat, Eigen::Vector3d::Zero(), 1.0, "tilt down", false);
      b.Hold(1.0, "end rest");
      break;
    }
    case SimScenario::kRest:
      b.Hold(n * options.rest_duration_s, "rest");
      break;
    case SimScenario::kOffsetStep:
      b.Hold(kStartRestS, "start rest");
      b.HandMotion(SegmentKind::kFigureEight, n, period, amplitude, phase, "figure");
      b.Hold(1.0, "rest, offset step");
      offset_step_time_s = b.now() - 0.5;
      b.HandMotion(SegmentKind::kFigureEight, 2 * n, period, amplitude, phase + 1.0,
                   "figure after step");
      b.Hold(1.0, "end rest");
      break;
    case SimScenario::kPassingMagnet: {
      b.Hold(kStartRestS, "start rest");
      constexpr double kCycleS = 8.0;
      const int cycles = n + 2;
      const double start = b.now();
      // One wobble-turn segment for all cycles (continuous turning).
      Segment turning;
      turning.kind = SegmentKind::kWobbleTurn;
      turning.start_s = start;
      turning.duration_s = cycles * kCycleS;
      turning.a0 = b.angles();
      turning.period_s = kCycleS;
      turning.ramp_s = 1.0;
      turning.phase_rad = phase;
      segments.push_back(turning);
      for (int k = 1; k <= cycles; ++k) {
        SimPhase cycle;
        cycle.label = (k <= 2 ? "turning cycle " : "magnet pass ") +
                      std::to_string(k <= 2 ? k : k - 2);
        cycle.start_s = start + (k - 1) * kCycleS;
        cycle.end_s = cycle.start_s + kCycleS;
        cycle.motion = k > 2;
        phases.push_back(cycle);
        if (k > 2) {
          MagnetPass pass;
          pass.duration_s = options.magnet_duration_s;
          pass.start_s = cycle.start_s + 0.5 * (kCycleS - pass.duration_s);
          const Eigen::Vector3d direction = DrawVector3([&rng] { return rng.Normal(); });
          pass.direction_world = direction.normalized();
          magnets.push_back(pass);
        }
      }
      SimAngles end = turning.EndAngles();
      b.set_angles(end);
      // Continue the builder after the turning segment.
      Segment rest;
      rest.kind = SegmentKind::kHold;
      rest.start_s = turning.end_s();
      rest.duration_s = 1.0;
      rest.a0 = end;
      rest.a1 = end;
      segments.push_back(rest);
      SimPhase end_phase;
      end_phase.label = "end rest";
      end_phase.start_s = rest.start_s;
      end_phase.end_s = rest.end_s();
      end_phase.still = true;
      phases.push_back(end_phase);
      for (const MagnetPass& pass : magnets) {
        b.MarkDisturbedPhases(pass.start_s, pass.start_s + pass.duration_s);
      }
      break;
    }
    case SimScenario::kHandheld: {
      HandheldOptions handheld_options;
      handheld_options.magnet_peak_uT = options.magnet_peak_uT;
      handheld.emplace(options.device, handheld_options);
      SimPhase phase_all;
      phase_all.label = "handheld";
      phase_all.start_s = 0.0;
      phase_all.end_s = 60.0 * n;
      phases.push_back(phase_all);
      break;
    }
  }
  if (options.magnet_peak_uT <= 0.0) magnets.clear();
  duration_s = phases.empty() ? 0.0 : phases.back().end_s;
  sample_count =
      static_cast<int64_t>(std::floor(duration_s * options.device.rate_hz + 1e-9));
}

ScenarioSimulator::ScenarioSimulator(const SimScenarioOptions& options) {
  std::string error;
  if (!options.Validate(&error)) throw std::invalid_argument("ScenarioSimulator: " + error);
  impl_ = std::make_unique<Impl>(options);
  impl_->Build();
  Reset();
}

ScenarioSimulator::~ScenarioSimulator() = default;
ScenarioSimulator::ScenarioSimulator(ScenarioSimulator&&) noexcept = default;
ScenarioSimulator& ScenarioSimulator::operator=(ScenarioSimulator&&) noexcept = default;

const SimScenarioOptions& ScenarioSimulator::options() const { return impl_->options; }
double ScenarioSimulator::duration_s() const { return impl_->duration_s; }
int64_t ScenarioSimulator::sample_count() const { return impl_->sample_count; }
const std::vector<SimPhase>& ScenarioSimulator::phases() const { return impl_->phases; }

int ScenarioSimulator::motion_count() const {
  return static_cast<int>(std::count_if(impl_->phases.begin(), impl_->phases.end(),
                                        [](const SimPhase& phase) { return phase.motion; }));
}

void ScenarioSimulator::Reset() noexcept {
  impl_->next_index = 0;
  impl_->cursor = 0;
  impl_->noise_rng.Seed(impl_->options.device.seed ^ kNoiseSeedSalt);
  if (impl_->handheld) impl_->handheld->Reset();
}

bool ScenarioSimulator::Next(SimSample* sample) noexcept {
  Impl& impl = *impl_;
  if (impl.next_index >= impl.sample_count) return false;
  const int64_t index = impl.next_index++;
  if (impl.handheld) {
    impl.handheld->Next(sample);
    return true;
  }
  const double time_s = static_cast<double>(index) / impl.options.device.rate_hz;
  while (impl.cursor + 1 < impl.segments.size() && time_s >= impl.segments[impl.cursor].end_s()) {
    ++impl.cursor;
  }
  const TrajectoryPoint point = EvaluateSegment(impl.segments[impl.cursor], time_s);
  Eigen::Vector3d disturbance_world_uT = Eigen::Vector3d::Zero();
  bool disturbed = false;
  for (const MagnetPass& pass : impl.magnets) {
    const double bump = RaisedCosine(time_s, pass.start_s, pass.duration_s);
    if (bump > 0.0) {
      disturbance_world_uT += impl.options.magnet_peak_uT * bump * pass.direction_world;
      disturbed = true;
    }
  }
  const bool stepped = time_s >= impl.offset_step_time_s;
  const Eigen::Vector3d offset_uT =
      impl.options.device.hard_iron_offset_uT + (stepped ? impl.options.offset_step_uT
                                                         : Eigen::Vector3d::Zero());
  impl.sensor.Measure(index, point, disturbance_world_uT, offset_uT, disturbed, stepped,
                      &impl.noise_rng, sample);
  return true;
}

std::vector<SimSample> ScenarioSimulator::GenerateAll() {
  std::vector<SimSample> samples;
  samples.reserve(static_cast<size_t>(
      std::max<int64_t>(0, impl_->sample_count - impl_->next_index)));
  SimSample sample;
  while (Next(&sample)) samples.push_back(sample);
  return samples;
}

}  // namespace compassd
