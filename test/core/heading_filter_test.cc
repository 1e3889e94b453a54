// Tests of HeadingFilter: noise reduction on a constant heading, no
// steady-state lag on a constant-rate turn, the 359° → 0° wrap, resets on
// invalid samples and time gaps, the response to a fast hand turn, the
// physics of the measurement variance, option validation.
#include "compassd/heading_filter.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "compassd/heading_solver.h"
#include "counting_allocator.h"

namespace compassd {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
constexpr double kG = 9.81;
constexpr double kRateHz = 100.0;
// The simulator's field: 48 µT at 65° dip → 20.3 µT horizontal.
constexpr double kFieldUT = 48.0;
constexpr double kDipDeg = 65.0;

double AngleDiffDeg(double a, double b) {
  double d = std::fmod(a - b, 360.0);
  if (d >= 180.0) d -= 360.0;
  if (d < -180.0) d += 360.0;
  return d;
}

// A device lying face up with heading `heading_deg`, noisy sensors.
struct Sampler {
  std::mt19937_64 rng{42};
  double mag_sigma_uT = 0.4;
  double accel_sigma_mps2 = 0.02;

  struct Sample {
    Eigen::Vector3d mag_uT, accel_mps2;
    HeadingSolution raw;
  };
  Sample At(double heading_deg) {
    std::normal_distribution<double> normal;
    const double bn = kFieldUT * std::cos(kDipDeg * kDeg), bv = kFieldUT * std::sin(kDipDeg * kDeg);
    const double s = std::sin(heading_deg * kDeg), c = std::cos(heading_deg * kDeg);
    Sample out;
    out.mag_uT = Eigen::Vector3d(-bn * s, bn * c, -bv);
    out.accel_mps2 = Eigen::Vector3d(0.0, 0.0, kG);
    for (int i = 0; i < 3; ++i) {
      out.mag_uT[i] += mag_sigma_uT * normal(rng);
      out.accel_mps2[i] += accel_sigma_mps2 * normal(rng);
    }
    out.raw = SolveHeading(out.mag_uT, out.accel_mps2, HeadingOptions{});
    return out;
  }
};

struct Errors {
  double raw_sum2 = 0, filtered_sum2 = 0, filtered_sum = 0, max_abs = 0;
  int n = 0;
  void Add(double raw_error, double filtered_error) {
    raw_sum2 += raw_error * raw_error;
    filtered_sum2 += filtered_error * filtered_error;
    filtered_sum += filtered_error;
    max_abs = std::max(max_abs, std::abs(filtered_error));
    ++n;
  }
  double RawRms() const { return std::sqrt(raw_sum2 / n); }
  double Rms() const { return std::sqrt(filtered_sum2 / n); }
  double Mean() const { return filtered_sum / n; }
};

// Runs `truth(t)` for `duration_s`, scoring from `score_from_s` on.
template <typename Truth>
Errors RunTruth(HeadingFilter* filter, Sampler* sampler, Truth truth, double duration_s,
           double score_from_s) {
  Errors errors;
  for (int i = 0; i < static_cast<int>(duration_s * kRateHz); ++i) {
    const double t = i / kRateHz;
    const double heading = truth(t);
    const Sampler::Sample s = sampler->At(heading);
    const FilteredHeading f = filter->Update(t, s.raw, s.mag_uT, s.accel_mps2);
    EXPECT_TRUE(f.valid);
    EXPECT_GE(f.magnetic_heading_deg, 0.0);
    EXPECT_LT(f.magnetic_heading_deg, 360.0);
    if (t >= score_from_s) {
      errors.Add(AngleDiffDeg(s.raw.magnetic_heading_deg, heading),
                 AngleDiffDeg(f.magnetic_heading_deg, heading));
    }
  }
  return errors;
}

TEST(HeadingFilterTest, MeasurementVarianceFollowsThePhysics) {
  // Flat: the tilt term is tan(dip)·σ_a/g, the field term σ_m/|h|.
  Sampler sampler;
  sampler.mag_sigma_uT = 0.0;
  sampler.accel_sigma_mps2 = 0.0;
  const Sampler::Sample s = sampler.At(30.0);
  HeadingFilterOptions options;
  const double h = kFieldUT * std::cos(kDipDeg * kDeg);
  const double expected = (std::pow(0.4 / h, 2) + std::pow(std::tan(kDipDeg * kDeg) * 0.02 / kG, 2)) /
                          (kDeg * kDeg);
  EXPECT_NEAR(HeadingFilter::MeasurementVarianceDeg2(s.raw, s.mag_uT, s.accel_mps2, options),
              expected, 1e-9);
  // √r ≈ 1.15° for the simulated device: the per-sample noise that the
  // filter has to remove.
  EXPECT_NEAR(std::sqrt(expected), 1.15, 0.05);
}

TEST(HeadingFilterTest, ReducesNoiseOnAConstantHeading) {
  HeadingFilter filter;
  Sampler sampler;
  const Errors e = RunTruth(&filter, &sampler, [](double) { return 123.0; }, 30.0, 2.0);
  EXPECT_GT(e.RawRms(), 0.9);                // the raw heading is as noisy as the physics says
  EXPECT_LT(e.Rms(), 0.5 * e.RawRms());      // the filter removes most of it
  EXPECT_LT(std::abs(e.Mean()), 0.15);       // and adds no bias
  std::printf("constant heading: raw RMS %.3f deg, filtered %.3f deg\n", e.RawRms(), e.Rms());
}

TEST(HeadingFilterTest, NoSteadyStateLagOnAConstantRateTurn) {
  for (double rate_dps : {20.0, -45.0, 120.0}) {
    HeadingFilter filter;
    Sampler sampler;
    const Errors e =
        RunTruth(&filter, &sampler, [&](double t) { return std::fmod(50.0 + rate_dps * t + 3600.0, 360.0); },
            20.0, 5.0);
    EXPECT_LT(std::abs(e.Mean()), 0.1) << rate_dps;  // a lag would show as a mean error
    EXPECT_LT(e.Rms(), 0.6 * e.RawRms()) << rate_dps;
  }
}

TEST(HeadingFilterTest, WrapsAroundNorth) {
  // A constant heading right at north: raw samples jump between ~359 and ~1.
  {
    HeadingFilter filter;
    Sampler sampler;
    const Errors e = RunTruth(&filter, &sampler, [](double) { return 359.9; }, 20.0, 2.0);
    EXPECT_LT(e.max_abs, 2.0);
    EXPECT_LT(e.Rms(), 0.5 * e.RawRms());
  }
  // Turning through north both ways.
  for (double rate_dps : {30.0, -30.0}) {
    HeadingFilter filter;
    Sampler sampler;
    const Errors e = RunTruth(&filter, &sampler,
                         [&](double t) { return std::fmod(340.0 + rate_dps * t + 720.0, 360.0); },
                         40.0 / 30.0 * 2.0, 0.5);
    EXPECT_LT(e.max_abs, 3.0) << rate_dps;
  }
}

TEST(HeadingFilterTest, InvalidSampleResets) {
  HeadingFilter filter;
  Sampler sampler;
  RunTruth(&filter, &sampler, [](double) { return 10.0; }, 3.0, 3.0);
  const Sampler::Sample s = sampler.At(10.0);
  HeadingSolution invalid;  // default: kInvalid
  const FilteredHeading f = filter.Update(3.0, invalid, s.mag_uT, s.accel_mps2);
  EXPECT_FALSE(f.valid);
  EXPECT_EQ(f.event, HeadingFilterEvent::kInvalid);
  EXPECT_EQ(f.magnetic_heading_deg, 0.0);
  // The next valid sample starts afresh from the raw heading, even if it is
  // far from the old state.
  const Sampler::Sample next = sampler.At(200.0);
  const FilteredHeading g = filter.Update(3.01, next.raw, next.mag_uT, next.accel_mps2);
  EXPECT_TRUE(g.valid);
  EXPECT_EQ(g.event, HeadingFilterEvent::kInitialised);
  EXPECT_DOUBLE_EQ(g.magnetic_heading_deg, next.raw.magnetic_heading_deg);
  EXPECT_DOUBLE_EQ(g.heading_rate_dps, 0.0);
}

TEST(HeadingFilterTest, TimeGapsAndBackwardTimeReset) {
  HeadingFilterOptions options;
  options.max_gap_s = 0.5;
  HeadingFilter filter(options);
  Sampler sampler;
  RunTruth(&filter, &sampler, [](double) { return 90.0; }, 3.0, 3.0);
  Sampler::Sample s = sampler.At(250.0);
  FilteredHeading f = filter.Update(3.0 + 0.6, s.raw, s.mag_uT, s.accel_mps2);
  EXPECT_EQ(f.event, HeadingFilterEvent::kGapReset);
  EXPECT_DOUBLE_EQ(f.magnetic_heading_deg, s.raw.magnetic_heading_deg);
  // Within the gap limit: tracking.
  s = sampler.At(250.0);
  f = filter.Update(3.6 + 0.4, s.raw, s.mag_uT, s.accel_mps2);
  EXPECT_EQ(f.event, HeadingFilterEvent::kTracking);
  // Time going backwards, not advancing, non-finite: reset.
  for (double t : {3.5, 3.5, std::numeric_limits<double>::quiet_NaN()}) {
    s = sampler.At(250.0);
    f = filter.Update(t, s.raw, s.mag_uT, s.accel_mps2);
    EXPECT_EQ(f.event, HeadingFilterEvent::kGapReset) << t;
    EXPECT_TRUE(f.valid);
    EXPECT_TRUE(std::isfinite(f.magnetic_heading_deg));
  }
  // After the NaN the next finite time is a gap again, then tracking resumes.
  s = sampler.At(250.0);
  EXPECT_EQ(filter.Update(4.0, s.raw, s.mag_uT, s.accel_mps2).event, HeadingFilterEvent::kGapReset);
  s = sampler.At(250.0);
  EXPECT_EQ(filter.Update(4.01, s.raw, s.mag_uT, s.accel_mps2).event, HeadingFilterEvent::kTracking);
}

// 180° in `turn_s` by a smooth step (peak rate 1.5 · 180 / turn_s).
double SmoothTurn(double t, double start_s, double turn_s) {
  const double u = std::clamp((t - start_s) / turn_s, 0.0, 1.0);
  return std::fmod(30.0 + 180.0 * u * u * (3.0 - 2.0 * u), 360.0);
}

struct TurnErrors {
  double max_during = 0, max_after = 0;
  bool manoeuvre = false;
};

TurnErrors FastTurn(const HeadingFilterOptions& options, double turn_s) {
  HeadingFilter filter(options);
  Sampler sampler;
  TurnErrors out;
  for (int i = 0; i < 600; ++i) {
    const double t = i / kRateHz;
    const double truth = SmoothTurn(t, 2.0, turn_s);
    const Sampler::Sample s = sampler.At(truth);
    const FilteredHeading f = filter.Update(t, s.raw, s.mag_uT, s.accel_mps2);
    out.manoeuvre |= f.event == HeadingFilterEvent::kManoeuvre;
    const double e = std::abs(AngleDiffDeg(f.magnetic_heading_deg, truth));
    if (t >= 2.0 && t < 2.0 + turn_s) out.max_during = std::max(out.max_during, e);
    if (t >= 2.0 + turn_s + 0.3) out.max_after = std::max(out.max_after, e);
  }
  std::printf("180 deg in %.1f s (gate %.0f sigma): max error during %.2f deg, after %.2f deg%s\n",
              turn_s, options.gate_sigma, out.max_during, out.max_after,
              out.manoeuvre ? ", manoeuvre gate opened" : "");
  return out;
}

TEST(HeadingFilterTest, FollowsAFastTurn) {
  // 180° in 2 s and 1 s (peak 135 and 270 °/s): tracked by the model.
  for (double turn_s : {2.0, 1.0}) {
    const TurnErrors e = FastTurn(HeadingFilterOptions{}, turn_s);
    EXPECT_LT(e.max_during, 5.0) << turn_s;
    EXPECT_LT(e.max_after, 2.5) << turn_s;
  }
  // A flick, 180° in 0.3 s (peak 900 °/s, 6000 °/s²): far outside the
  // model; the manoeuvre gate re-initialises the filter. Without the gate
  // (gate_sigma at its maximum) the lag is several times larger.
  const TurnErrors gated = FastTurn(HeadingFilterOptions{}, 0.3);
  HeadingFilterOptions no_gate;
  no_gate.gate_sigma = 100.0;
  const TurnErrors ungated = FastTurn(no_gate, 0.3);
  EXPECT_TRUE(gated.manoeuvre);
  EXPECT_FALSE(ungated.manoeuvre);
  EXPECT_LT(gated.max_during, 15.0);
  EXPECT_GT(ungated.max_during, 2.0 * gated.max_during);
  EXPECT_LT(gated.max_after, 2.5);
}

TEST(HeadingFilterTest, DisabledPassesTheRawHeadingThrough) {
  HeadingFilterOptions options;
  options.enabled = false;
  HeadingFilter filter(options);
  Sampler sampler;
  HeadingOptions heading_options;
  heading_options.declination_deg = 3.0;
  for (int i = 0; i < 50; ++i) {
    Sampler::Sample s = sampler.At(77.0);
    s.raw = SolveHeading(s.mag_uT, s.accel_mps2, heading_options);
    const FilteredHeading f = filter.Update(i / kRateHz, s.raw, s.mag_uT, s.accel_mps2);
    EXPECT_EQ(f.event, HeadingFilterEvent::kDisabled);
    EXPECT_EQ(f.magnetic_heading_deg, s.raw.magnetic_heading_deg);
    EXPECT_EQ(f.true_heading_deg, s.raw.true_heading_deg);
    const HeadingSolution applied = WithFilteredHeading(s.raw, f);
    EXPECT_EQ(applied.true_heading_deg, s.raw.true_heading_deg);
  }
}

TEST(HeadingFilterTest, KeepsTheDeclinationAndTheTilt) {
  HeadingFilter filter;
  Sampler sampler;
  HeadingOptions heading_options;
  heading_options.declination_deg = -10.0;
  FilteredHeading f;
  HeadingSolution raw;
  for (int i = 0; i < 300; ++i) {
    Sampler::Sample s = sampler.At(5.0);
    raw = SolveHeading(s.mag_uT, s.accel_mps2, heading_options);
    f = filter.Update(i / kRateHz, raw, s.mag_uT, s.accel_mps2);
  }
  EXPECT_NEAR(AngleDiffDeg(f.true_heading_deg, f.magnetic_heading_deg), -10.0, 1e-9);
  EXPECT_NEAR(f.true_heading_deg, 355.0, 1.0);
  const HeadingSolution applied = WithFilteredHeading(raw, f);
  EXPECT_EQ(applied.magnetic_heading_deg, f.magnetic_heading_deg);
  EXPECT_EQ(applied.pitch_deg, raw.pitch_deg);
  EXPECT_EQ(applied.roll_deg, raw.roll_deg);
  EXPECT_EQ(applied.quality, raw.quality);
}

// The realtime loop calls Update() per sample: no heap allocation on any
// path (tracking, manoeuvre, gap, invalid, disabled).
TEST(HeadingFilterTest, UpdateAllocatesNothing) {
  Sampler sampler;
  std::vector<Sampler::Sample> samples;
  std::vector<double> times;
  for (int i = 0; i < 800; ++i) {
    samples.push_back(sampler.At(SmoothTurn(i / kRateHz, 2.0, 0.3)));
    times.push_back(i / kRateHz + (i >= 600 ? 1.0 : 0.0));  // a gap at 6 s
  }
  samples[400].raw = HeadingSolution{};  // an invalid sample
  HeadingFilterOptions off;
  off.enabled = false;
  HeadingFilter filter, disabled(off);
  bool manoeuvre = false, gap = false, invalid = false;
  const uint64_t before = testing::HeapAllocationCount();
  for (size_t i = 0; i < samples.size(); ++i) {
    const FilteredHeading f =
        filter.Update(times[i], samples[i].raw, samples[i].mag_uT, samples[i].accel_mps2);
    disabled.Update(times[i], samples[i].raw, samples[i].mag_uT, samples[i].accel_mps2);
    manoeuvre |= f.event == HeadingFilterEvent::kManoeuvre;
    gap |= f.event == HeadingFilterEvent::kGapReset;
    invalid |= f.event == HeadingFilterEvent::kInvalid;
  }
  EXPECT_EQ(testing::HeapAllocationCount() - before, 0u);
  EXPECT_TRUE(manoeuvre && gap && invalid);  // every path ran
}

TEST(HeadingFilterTest, ValidateNamesTheKey) {
  std::string error;
  EXPECT_TRUE(HeadingFilterOptions{}.Validate(&error)) << error;
  struct Case {
    void (*set)(HeadingFilterOptions*);
    const char* message;
  };
  const Case cases[] = {
      {[](HeadingFilterOptions* o) { o->angular_accel_dps2 = 0.0; },
       "heading.filter.angular_accel_dps2: must be in (0, 100000], got 0"},
      {[](HeadingFilterOptions* o) { o->mag_noise_uT = std::nan(""); },
       "heading.filter.mag_noise_uT: must be in (0, 100], got nan"},
      {[](HeadingFilterOptions* o) { o->accel_noise_mps2 = -1.0; },
       "heading.filter.accel_noise_mps2: must be in [0, 20], got -1"},
      {[](HeadingFilterOptions* o) { o->gate_sigma = 1.0; },
       "heading.filter.gate_sigma: must be in [2, 100], got 1"},
      {[](HeadingFilterOptions* o) { o->max_gap_s = 0.0; },
       "heading.filter.max_gap_s: must be in (0, 3600], got 0"},
  };
  for (const Case& c : cases) {
    HeadingFilterOptions options;
    c.set(&options);
    error.clear();
    EXPECT_FALSE(options.Validate(&error));
    EXPECT_EQ(error, c.message);
  }
  EXPECT_EQ(ToString(HeadingFilterEvent::kManoeuvre), "manoeuvre");
}

}  // namespace
}  // namespace compassd
