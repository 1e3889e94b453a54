// compass-bench — reproduces the paper's comparison of the sequential (RLS)
// and the conventional buffered hard-iron calibration, plus the situations
// users meet, on simulated data (compassd_sim) and on the real BROAD
// recordings (compassd_io).
//
//   paper     residual offset d = |v| (true minus estimated offset, eq. 10)
//             after 1–5 motions, both modes × figure eight "A" and diagonal
//             swing "B" (the paper's Figs. 6 and 7), measured at the end of
//             the coil rest; several seeds with offsets up to 300 µT.
//   cost      CPU time per sample of both modes, buffered for buffer sizes
//             50–1000 (Fig. 8), thread CPU clock.
//   extra     coil rest, passing magnet, 60 µT offset step, slow tilted
//             360° turn (heading RMS), 10 min of flat turns (anti-windup).
//   broad     the five BROAD recordings, through the daemon's pipeline (the
//             vertical field check, then the calibrator): offset error
//             against time, time to within 2 µT after the first motion,
//             final error, max error after convergence, heading RMS on still
//             segments against the heading the true offset gives.
//
// Output: tables on stdout and PNG plots (OpenCV) in --out-dir.
// Defaults of both calibrators are used unchanged (CalibratorOptions{}),
// unless --config FILE names a daemon config: its [calibration] and
// [heading] tables then apply to every run (both modes are always run; the
// file's calibration.mode is ignored), so a tuning can be judged on the
// same tables before it goes into a device's config.
#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <random>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Dense>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "compassd/calibrator_options.h"
#include "compassd/heading_filter.h"
#include "compassd/heading_solver.h"
#include "compassd/soft_iron_calibrator.h"  // for tools/bench_soft_iron.h
#include "compassd/vertical_field_monitor.h"
#include "io/replay_reader.h"
#include "tools/plot/plot.h"
#include "sim/scenario_simulator.h"
#include "sim/sequenced_draws.h"

#ifdef COMPASSD_BENCH_HAS_CONFIG
#include "config/config_loader.h"
#endif

#ifndef COMPASSD_BROAD_DIR
#define COMPASSD_BROAD_DIR "../shared/data/broad"
#endif

namespace compassd {
namespace {

// ---------------------------------------------------------------- options
struct BenchOptions {
  std::string out_dir = ".";
  std::string scenario = "all";  // all | paper | cost | extra | broad
  std::string broad_dir = COMPASSD_BROAD_DIR;
  bool quick = false;
  int seeds = 10;
  std::string config_path;  // empty: the defaults
  CalibratorOptions calibrator;
  HeadingOptions heading;
  HeadingFilterOptions heading_filter;
  VerticalFieldMonitorOptions vertical_check;  // the BROAD runs (the daemon's pipeline)
};

void Usage() {
  std::printf(
      "usage: compass-bench [--out-dir DIR] [--scenario all|paper|cost|extra|broad|softiron|\n"
      "                     broad-softiron]\n"
      "                     [--broad-dir DIR] [--seeds N] [--quick] [--config FILE]\n"
      "  --out-dir DIR    where the PNG plots go (default: .; created if missing)\n"
      "  --scenario S     which part to run (default: all)\n"
      "  --broad-dir DIR  BROAD recordings (default: %s)\n"
      "  --seeds N        simulated runs per point (default 10; --quick: 3)\n"
      "  --quick          fewer seeds and shorter cost runs\n"
      "  --config FILE    the daemon's TOML config: its [calibration] and [heading]\n"
      "                   tables replace the defaults (both modes still run)\n",
      COMPASSD_BROAD_DIR);
}

double ThreadCpuNs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e9 + static_cast<double>(ts.tv_nsec);
}

std::unique_ptr<Calibrator> Make(const BenchOptions& bench, CalibratorMode mode,
                                 int buffer_size = 0, double buffered_spacing_uT = -1.0) {
  CalibratorOptions options = bench.calibrator;
  options.mode = mode;
  if (buffer_size > 0) options.buffered.buffer_size = buffer_size;
  if (buffered_spacing_uT >= 0.0) options.buffered.min_sample_spacing_uT = buffered_spacing_uT;
  return MakeCalibrator(options);
}

const char* ModeName(CalibratorMode mode) {
  return mode == CalibratorMode::kRls ? "rls" : "buffered";
}

// ---------------------------------------------------------------- plotting
// The figures are drawn by the tools' plotting layer (tools/plot/plot.h):
// title, axis labels with units and the legend in boxes that never overlap
// each other or the data, ticks on round numbers, one look for every tool.
// Series {name, color, points, markers} and Plot {title, x_label, y_label,
// log_y, series, y_min, y_max} keep the names they had here.
using Series = plot::Series;
using Plot = plot::Figure;

const cv::Scalar kRlsColor(200, 80, 20), kBufferedColor(30, 30, 210), kTruthColor(40, 160, 40);

// Writes the figure into --out-dir, which is created (with its parents)
// when missing.
void SavePlot(const Plot& plot, const BenchOptions& options, const std::string& file) {
  std::string error;
  if (!plot::MakeDirectories(options.out_dir, &error)) {
    std::fprintf(stderr, "compass-bench: --out-dir: %s\n", error.c_str());
    return;
  }
  const std::string path = options.out_dir + "/" + file;
  if (plot.Save(path)) {
    std::printf("  plot: %s\n", path.c_str());
  } else {
    std::fprintf(stderr, "compass-bench: could not write %s\n", path.c_str());
  }
}

// ---------------------------------------------------------------- simulation
Eigen::Vector3d RandomOffset(std::mt19937_64* rng) {
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> uniform(0.0, 300.0);
  const Eigen::Vector3d direction = DrawVector3([&] { return normal(*rng); });
  return direction.normalized() * uniform(*rng);
}

SimScenarioOptions Scenario(SimScenario scenario, int repetitions, uint64_t seed,
                            const Eigen::Vector3d& offset_uT) {
  SimScenarioOptions o;
  o.scenario = scenario;
  o.repetitions = repetitions;
  o.device.seed = seed;
  o.device.hard_iron_offset_uT = offset_uT;
  return o;
}

struct Trace {
  std::vector<double> time_s, error_uT;
  std::vector<CalibrationState> state;
};

// Runs one calibrator over samples; calls `each` after every sample.
template <typename Each>
void RunSamples(Calibrator* cal, const std::vector<SimSample>& samples, Each each) {
  for (const SimSample& s : samples) {
    const SampleVerdict v = cal->AddSample(s.time_s, s.imu.mag_device_uT);
    each(s, v);
  }
}

double ErrorOf(const Calibrator& cal, const Eigen::Vector3d& truth) {
  return (cal.estimate().offset_uT - truth).norm();
}

struct Stats {
  std::vector<double> values;
  void Add(double v) { values.push_back(v); }
  double Mean() const {
    double s = 0;
    for (double v : values) s += v;
    return values.empty() ? NAN : s / values.size();
  }
  double Max() const {
    double m = -INFINITY;
    for (double v : values) m = std::max(m, v);
    return values.empty() ? NAN : m;
  }
  double Median() const {
    if (values.empty()) return NAN;
    std::vector<double> v = values;
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  }
};

// ---------------------------------------------------------------- paper
void RunPaper(const BenchOptions& options) {
  std::printf("\n== Paper comparison (Figs. 6, 7): residual offset d = |v| after the coil rest, "
              "%d seeds, offsets 0-300 uT, sigma 0.4 uT ==\n", options.seeds);
  std::printf("(buffered = default 200 samples; buffered-50 = a 50-sample buffer)\n");
  std::printf("%-8s %-11s %5s %12s %12s %12s %14s\n", "motion", "mode", "n", "d_mean_uT",
              "d_median_uT", "d_max_uT", "d_pre_coil_max");
  for (SimScenario motion : {SimScenario::kPaperA, SimScenario::kPaperB}) {
    Plot plot;
    plot.title = motion == SimScenario::kPaperA
                     ? "Fig. 6: figure eight (motion A), mean and max over seeds"
                     : "Fig. 7: diagonal swing (motion B), mean and max over seeds";
    plot.x_label = "number of motions [count]";
    plot.y_label = "residual offset d [uT]";
    plot.log_y = true;
    plot.x_integer = true;
    struct Variant {
      CalibratorMode mode;
      int buffer_size;  // 0 = default
      std::string name;
      cv::Scalar color;
    };
    const Variant variants[] = {
        {CalibratorMode::kRls, 0, "rls", kRlsColor},
        {CalibratorMode::kBuffered, 0, "buffered", kBufferedColor},
        {CalibratorMode::kBuffered, 50, "buffered-50", cv::Scalar(0, 140, 255)}};
    for (const Variant& variant : variants) {
      const CalibratorMode mode = variant.mode;
      Series series{variant.name, variant.color, {}};
      Series series_max{variant.name + " (max)", variant.color * 0.6, {}};
      for (int n = 1; n <= 5; ++n) {
        Stats d, pre;
        std::mt19937_64 rng(1000 + n);
        for (int seed = 0; seed < options.seeds; ++seed) {
          const Eigen::Vector3d offset = RandomOffset(&rng);
          ScenarioSimulator sim(Scenario(motion, n, 100 + seed, offset));
          const std::vector<SimSample> samples = sim.GenerateAll();
          double coil_start = 1e300;
          for (const SimPhase& phase : sim.phases())
            if (phase.in_coil || phase.label.rfind("carry", 0) == 0)
              coil_start = std::min(coil_start, phase.start_s);
          auto cal = Make(options, mode, variant.buffer_size);
          double pre_coil = NAN;
          RunSamples(cal.get(), samples, [&](const SimSample& s, const SampleVerdict&) {
            if (std::isnan(pre_coil) && s.time_s >= coil_start) pre_coil = ErrorOf(*cal, offset);
          });
          d.Add(ErrorOf(*cal, offset));
          pre.Add(pre_coil);
        }
        std::printf("%-8s %-11s %5d %12.3f %12.3f %12.3f %14.3f\n",
                    motion == SimScenario::kPaperA ? "A(fig8)" : "B(swing)", variant.name.c_str(), n,
                    d.Mean(), d.Median(), d.Max(), pre.Max());
        series.points.emplace_back(n, d.Mean());
        series_max.points.emplace_back(n, d.Max());
      }
      plot.series.push_back(series);
      plot.series.push_back(series_max);
    }
    SavePlot(plot, options, motion == SimScenario::kPaperA ? "fig6_motion_a.png"
                                                           : "fig7_motion_b.png");
  }
}

// ---------------------------------------------------------------- cost
void RunCost(const BenchOptions& options) {
  std::printf("\n== CPU cost per sample (Fig. 8), thread CPU clock, paper_a x5 + handheld, "
              "buffered with 1 uT spacing ==\n");
  std::vector<SimSample> samples;
  {
    ScenarioSimulator a(Scenario(SimScenario::kPaperA, 5, 7, Eigen::Vector3d(152, -87, 231)));
    samples = a.GenerateAll();
    SimScenarioOptions h = Scenario(SimScenario::kHandheld, options.quick ? 1 : 3, 7,
                                    Eigen::Vector3d(152, -87, 231));
    ScenarioSimulator hs(h);
    const double t0 = samples.back().time_s + 0.01;
    for (SimSample s : hs.GenerateAll()) {
      s.time_s += t0;
      samples.push_back(s);
    }
  }
  const int repeats = options.quick ? 1 : 3;
  std::printf("%-9s %8s %14s %12s %14s %10s\n", "mode", "buffer", "cpu_ns/sample",
              "fits", "ns/fit(mean)", "fits/sample");
  Plot plot;
  plot.title = "Fig. 8: CPU time per sample";
  plot.x_label = "buffer size of the buffered mode [samples]";
  plot.y_label = "CPU time per sample [ns]";
  plot.log_y = true;
  plot.x_integer = true;
  Series rls{"rls (no buffer)", kRlsColor, {}};
  Series buffered{"buffered", kBufferedColor, {}};
  double rls_ns = 0;
  {
    double best = 1e300;
    for (int r = 0; r < repeats; ++r) {
      auto cal = Make(options, CalibratorMode::kRls);
      const double t0 = ThreadCpuNs();
      for (const SimSample& s : samples) cal->AddSample(s.time_s, s.imu.mag_device_uT);
      best = std::min(best, (ThreadCpuNs() - t0) / samples.size());
    }
    rls_ns = best;
    std::printf("%-9s %8s %14.1f %12s %14s %10s\n", "rls", "-", rls_ns, "-", "-", "-");
  }
  for (int size : {50, 100, 200, 500, 1000}) {
    double best = 1e300;
    CalibratorCost cost;
    for (int r = 0; r < repeats; ++r) {
      // 1 µT spacing (default 5) so that even 1000-sample buffers fill and
      // refit: the regime of Fig. 8.
      auto cal = Make(options, CalibratorMode::kBuffered, size, 1.0);
      const double t0 = ThreadCpuNs();
      for (const SimSample& s : samples) cal->AddSample(s.time_s, s.imu.mag_device_uT);
      best = std::min(best, (ThreadCpuNs() - t0) / samples.size());
      cost = cal->cost();
    }
    std::printf("%-9s %8d %14.1f %12llu %14.1f %10.4f\n", "buffered", size, best,
                static_cast<unsigned long long>(cost.fits),
                cost.fits ? cost.total_fit_cpu_ns / cost.fits : 0.0,
                static_cast<double>(cost.fits) / samples.size());
    buffered.points.emplace_back(size, best);
    rls.points.emplace_back(size, rls_ns);
  }
  rls.markers = false;
  plot.series = {rls, buffered};
  SavePlot(plot, options, "fig8_cpu_cost.png");
}

// ---------------------------------------------------------------- extra
double WrapDeg(double d) {
  d = std::fmod(d + 180.0, 360.0);
  if (d < 0) d += 360.0;
  return d - 180.0;
}

// Circular mean of angles in degrees, in (-180, 180].
double CircularMeanDeg(const std::vector<double>& angles_deg) {
  if (angles_deg.empty()) return NAN;
  double sx = 0, sy = 0;
  for (double v : angles_deg) sx += std::cos(v * M_PI / 180), sy += std::sin(v * M_PI / 180);
  return std::atan2(sy, sx) * 180 / M_PI;
}

std::vector<SimSample> Concatenate(std::vector<SimSample> a, const std::vector<SimSample>& b) {
  const double t0 = a.empty() ? 0.0 : a.back().time_s + 0.01;
  for (SimSample s : b) {
    s.time_s += t0;
    a.push_back(s);
  }
  return a;
}

// Fast motion through the heading filter: flat turns at 90 and 180 deg/s
// (mean rate; smooth-step profile, peak 1.5x) and the paper's figure eight,
// with the TRUE offset so that only the filter is judged. Error = heading
// minus the truth; lag = that error along the direction of rotation (mean
// over moving samples, deg; positive = behind). Moving = the truth heading
// changes by more than 5 deg/s. (In the figure eight the per-sample heading
// itself is off by tens of degrees: the accelerometer sees the hand's linear
// acceleration, so the tilt is wrong; the row shows that the filter adds
// little on top, not a heading accuracy.)
void RunFastTurns(const BenchOptions& options) {
  const HeadingOptions& heading_options = options.heading;
  const HeadingFilterOptions& filter_options = options.heading_filter;
  std::printf("fast motion through the heading filter (true offset, %d seeds; error vs truth "
              "while moving):\n", options.seeds);
  std::printf("  %-28s %12s %12s %12s %12s %12s\n", "motion", "raw_rms_deg", "filt_rms_deg",
              "raw_max_deg", "filt_max_deg", "filt_lag_deg");
  struct Case {
    const char* name;
    SimScenario scenario;
    double turn_period_s;
  };
  const Case cases[] = {{"flat turns 90 deg/s (4 s)", SimScenario::kFlatTurns, 4.0},
                        {"flat turns 180 deg/s (2 s)", SimScenario::kFlatTurns, 2.0},
                        {"figure eight (paper_a x3)", SimScenario::kPaperA, 20.0}};
  for (const Case& c : cases) {
    double raw2 = 0, filt2 = 0, raw_max = 0, filt_max = 0, lag = 0;
    int64_t n = 0;
    std::mt19937_64 rng(88);
    for (int seed = 0; seed < options.seeds; ++seed) {
      SimScenarioOptions o = Scenario(c.scenario, c.scenario == SimScenario::kPaperA ? 3 : 6,
                                      700 + seed, RandomOffset(&rng));
      o.turn_period_s = c.turn_period_s;
      o.coil_rest_s = 0.0;
      ScenarioSimulator sim(o);
      HeadingFilter filter(filter_options);
      double previous_truth = NAN, previous_t = NAN;
      for (const SimSample& s : sim.GenerateAll()) {
        const Eigen::Vector3d mag = s.imu.mag_device_uT - s.truth.offset_uT;
        const HeadingSolution raw = SolveHeading(mag, s.imu.accel_device_mps2, heading_options);
        const FilteredHeading f = filter.Update(s.time_s, raw, mag, s.imu.accel_device_mps2);
        const double rate = std::isnan(previous_truth)
                                ? 0.0
                                : WrapDeg(s.truth.heading_deg - previous_truth) / (s.time_s - previous_t);
        previous_truth = s.truth.heading_deg, previous_t = s.time_s;
        if (!raw.valid() || std::abs(rate) < 5.0 || std::abs(s.truth.y_up) > 0.8) continue;
        const double er = WrapDeg(raw.magnetic_heading_deg - s.truth.heading_deg);
        const double ef = WrapDeg(f.magnetic_heading_deg - s.truth.heading_deg);
        raw2 += er * er, filt2 += ef * ef;
        raw_max = std::max(raw_max, std::abs(er)), filt_max = std::max(filt_max, std::abs(ef));
        lag += rate > 0 ? -ef : ef;
        ++n;
      }
    }
    std::printf("  %-28s %12.3f %12.3f %12.3f %12.3f %12.3f\n", c.name,
                std::sqrt(raw2 / std::max<int64_t>(n, 1)), std::sqrt(filt2 / std::max<int64_t>(n, 1)),
                raw_max, filt_max, lag / std::max<int64_t>(n, 1));
  }
}

void RunExtra(const BenchOptions& options) {
  std::printf("\n== Extra scenarios (defaults unchanged, %d seeds, offsets 0-300 uT) ==\n",
              options.seeds);
  const HeadingOptions& heading_options = options.heading;
  const HeadingFilterOptions& filter_options = options.heading_filter;
  for (CalibratorMode mode : {CalibratorMode::kRls, CalibratorMode::kBuffered}) {
    Stats coil_degrade, coil_final, magnet_shift, magnet_final, step_time, step_err_15,
        step_final, heading_rms, heading_truth_rms, heading_raw_rms, heading_truth_raw_rms,
        flat_drift, flat_err;
    std::mt19937_64 rng(77);
    for (int seed = 0; seed < options.seeds; ++seed) {
      const Eigen::Vector3d offset = RandomOffset(&rng);
      {  // One figure eight, then 60 s in the coil.
        SimScenarioOptions o = Scenario(SimScenario::kPaperA, 1, 200 + seed, offset);
        o.coil_rest_s = 60.0;
        ScenarioSimulator sim(o);
        double coil_start = 1e300;
        for (const SimPhase& phase : sim.phases())
          if (phase.label.rfind("carry", 0) == 0) coil_start = std::min(coil_start, phase.start_s);
        auto cal = Make(options, mode);
        double before = NAN;
        RunSamples(cal.get(), sim.GenerateAll(), [&](const SimSample& s, const SampleVerdict&) {
          if (std::isnan(before) && s.time_s >= coil_start) before = ErrorOf(*cal, offset);
        });
        coil_degrade.Add(ErrorOf(*cal, offset) - before);
        coil_final.Add(ErrorOf(*cal, offset));
      }
      {  // Passing magnet (80 µT, 2 s) while the device moves.
        ScenarioSimulator sim(Scenario(SimScenario::kPassingMagnet, 1, 300 + seed, offset));
        auto cal = Make(options, mode);
        bool started = false;
        Eigen::Vector3d at_start = Eigen::Vector3d::Zero();
        double shift = 0.0;
        RunSamples(cal.get(), sim.GenerateAll(), [&](const SimSample& s, const SampleVerdict&) {
          if (!started && s.truth.disturbed) {
            started = true;
            at_start = cal->estimate().offset_uT;
          }
          if (started) shift = std::max(shift, (cal->estimate().offset_uT - at_start).norm());
        });
        magnet_shift.Add(shift);
        magnet_final.Add(ErrorOf(*cal, offset));
      }
      {  // 60 µT offset step after 3 figures, 6 more figures.
        ScenarioSimulator sim(Scenario(SimScenario::kOffsetStep, 3, 400 + seed, offset));
        auto cal = Make(options, mode);
        double step_s = NAN, last_bad = NAN, err_at_15 = NAN;
        const double period = sim.options().motion_period_s;
        Eigen::Vector3d truth = offset;
        RunSamples(cal.get(), sim.GenerateAll(), [&](const SimSample& s, const SampleVerdict&) {
          truth = s.truth.offset_uT;
          if (std::isnan(step_s) && s.truth.offset_changed) step_s = s.time_s;
          if (!std::isnan(step_s)) {
            const double e = ErrorOf(*cal, truth);
            if (e > 2.0) last_bad = s.time_s;
            if (std::isnan(err_at_15) && s.time_s >= step_s + 1.5 * period) err_at_15 = e;
          }
        });
        step_time.Add(std::isnan(last_bad) ? 0.0 : (last_bad - step_s) / period);
        step_err_15.Add(err_at_15);
        step_final.Add(ErrorOf(*cal, truth));
      }
      {  // One figure eight, then a slow tilted 360° turn: heading RMS.
        // The estimate and the true-offset reference each go through their
        // own HeadingFilter with the daemon's defaults (the same pipeline);
        // the raw per-sample headings are reported beside them.
        SimScenarioOptions a = Scenario(SimScenario::kPaperA, 1, 500 + seed, offset);
        a.coil_rest_s = 0.0;
        ScenarioSimulator sim_a(a);
        ScenarioSimulator sim_t(Scenario(SimScenario::kTiltedTurn, 1, 500 + seed, offset));
        const std::vector<SimSample> first = sim_a.GenerateAll();
        const std::vector<SimSample> samples = Concatenate(first, sim_t.GenerateAll());
        const double turn_start = first.back().time_s + 2.0 + 1.0;  // after the tilt-up
        auto cal = Make(options, mode);
        HeadingFilter est_filter(filter_options), tru_filter(filter_options);
        double sum = 0, sum_truth = 0, sum_raw = 0, sum_truth_raw = 0;
        int n = 0;
        RunSamples(cal.get(), samples, [&](const SimSample& s, const SampleVerdict&) {
          const Eigen::Vector3d est_mag = cal->estimate().Correct(s.imu.mag_device_uT);
          const Eigen::Vector3d tru_mag = s.imu.mag_device_uT - s.truth.offset_uT;
          const HeadingSolution est = SolveHeading(est_mag, s.imu.accel_device_mps2, heading_options);
          const HeadingSolution tru = SolveHeading(tru_mag, s.imu.accel_device_mps2, heading_options);
          const FilteredHeading est_f = est_filter.Update(s.time_s, est, est_mag, s.imu.accel_device_mps2);
          const FilteredHeading tru_f = tru_filter.Update(s.time_s, tru, tru_mag, s.imu.accel_device_mps2);
          if (s.time_s < turn_start) return;
          if (!est.valid() || !tru.valid()) return;
          const double e = WrapDeg(est_f.magnetic_heading_deg - s.truth.heading_deg);
          const double et = WrapDeg(tru_f.magnetic_heading_deg - s.truth.heading_deg);
          const double er = WrapDeg(est.magnetic_heading_deg - s.truth.heading_deg);
          const double etr = WrapDeg(tru.magnetic_heading_deg - s.truth.heading_deg);
          sum += e * e, sum_truth += et * et, sum_raw += er * er, sum_truth_raw += etr * etr, ++n;
        });
        heading_rms.Add(n ? std::sqrt(sum / n) : NAN);
        heading_truth_rms.Add(n ? std::sqrt(sum_truth / n) : NAN);
        heading_raw_rms.Add(n ? std::sqrt(sum_raw / n) : NAN);
        heading_truth_raw_rms.Add(n ? std::sqrt(sum_truth_raw / n) : NAN);
      }
      {  // One figure eight, then 20 slow flat turns (~7 min): anti-windup.
        SimScenarioOptions a = Scenario(SimScenario::kPaperA, 1, 600 + seed, offset);
        a.coil_rest_s = 0.0;
        ScenarioSimulator sim_a(a);
        ScenarioSimulator sim_f(Scenario(SimScenario::kFlatTurns, 20, 600 + seed, offset));
        const std::vector<SimSample> first = sim_a.GenerateAll();
        auto cal = Make(options, mode);
        RunSamples(cal.get(), first, [](const SimSample&, const SampleVerdict&) {});
        const Eigen::Vector3d before = cal->estimate().offset_uT;
        double drift = 0;
        RunSamples(cal.get(), sim_f.GenerateAll(), [&](const SimSample&, const SampleVerdict&) {
          drift = std::max(drift, (cal->estimate().offset_uT - before).norm());
        });
        flat_drift.Add(drift);
        flat_err.Add(ErrorOf(*cal, offset));
      }
    }
    std::printf("[%s]\n", ModeName(mode));
    std::printf("  coil rest 60 s after 1 figure eight: degradation mean %.3f max %.3f uT; "
                "final error mean %.3f max %.3f uT\n",
                coil_degrade.Mean(), coil_degrade.Max(), coil_final.Mean(), coil_final.Max());
    std::printf("  magnet pass 80 uT / 2 s while moving: offset shift mean %.3f max %.3f uT; "
                "final error max %.3f uT\n",
                magnet_shift.Mean(), magnet_shift.Max(), magnet_final.Max());
    std::printf("  offset step 60 uT: within 2 uT for good after mean %.2f max %.2f turns; "
                "error 1.5 turns after the step mean %.3f max %.3f uT; final max %.3f uT\n",
                step_time.Mean(), step_time.Max(), step_err_15.Mean(), step_err_15.Max(),
                step_final.Max());
    std::printf("  slow tilted 360 deg turn after 1 figure eight: heading RMS (filtered) mean %.3f "
                "max %.3f deg (true offset, same filter: mean %.3f max %.3f deg); raw per-sample "
                "heading: mean %.3f max %.3f deg (true offset: mean %.3f max %.3f deg)\n",
                heading_rms.Mean(), heading_rms.Max(), heading_truth_rms.Mean(),
                heading_truth_rms.Max(), heading_raw_rms.Mean(), heading_raw_rms.Max(),
                heading_truth_raw_rms.Mean(), heading_truth_raw_rms.Max());
    std::printf("  20 slow flat turns after 1 figure eight: max drift mean %.3f max %.3f uT; "
                "final error max %.3f uT\n",
                flat_drift.Mean(), flat_drift.Max(), flat_err.Max());
  }
  RunFastTurns(options);
}

// ---------------------------------------------------------------- BROAD
// Least-squares sphere |m - c|^2 = R^2 over rows [begin, end) where `use`
// is true (the linear form of the paper: |m|^2 = 2 m.c + (R^2 - |c|^2)).
struct SphereFit {
  Eigen::Vector3d center_uT = Eigen::Vector3d::Constant(NAN);
  double radius_uT = NAN;
  double residual_rms_uT = NAN;
  int64_t rows = 0;
  bool ok() const { return center_uT.allFinite(); }
};

template <typename Use>
SphereFit FitSphere(const std::vector<ReplayRow>& rows, Use use) {
  Eigen::Matrix4d normal = Eigen::Matrix4d::Zero();
  Eigen::Vector4d rhs = Eigen::Vector4d::Zero();
  SphereFit fit;
  for (size_t i = 0; i < rows.size(); ++i) {
    if (!use(i)) continue;
    const Eigen::Vector3d& m = rows[i].sample.mag_device_uT;
    const Eigen::Vector4d z(2 * m.x(), 2 * m.y(), 2 * m.z(), 1.0);
    normal += z * z.transpose();
    rhs += z * m.squaredNorm();
    ++fit.rows;
  }
  if (fit.rows < 20) return fit;
  Eigen::JacobiSVD<Eigen::Matrix4d> svd(normal, Eigen::ComputeFullU | Eigen::ComputeFullV);
  if (svd.singularValues()(3) < 1e-9 * svd.singularValues()(0)) return fit;  // no sphere
  const Eigen::Vector4d theta = svd.solve(rhs);
  fit.center_uT = theta.head<3>();
  fit.radius_uT = std::sqrt(std::max(0.0, theta(3) + fit.center_uT.squaredNorm()));
  double sum = 0;
  for (size_t i = 0; i < rows.size(); ++i) {
    if (!use(i)) continue;
    const double r = (rows[i].sample.mag_device_uT - fit.center_uT).norm() - fit.radius_uT;
    sum += r * r;
  }
  fit.residual_rms_uT = std::sqrt(sum / fit.rows);
  return fit;
}

// Soft iron: the ellipsoid |W (m − c)| = const, the model of a device whose
// magnetised parts also bend and scale the field. Algebraic least squares
// over the rows where `use` is true: the general quadric uᵀAu + 2bᵀu + d = 0
// with ‖(A, b, d)‖ = 1 minimising the sum of squared algebraic residuals (the
// smallest eigenvector of the 10×10 normal matrix), in coordinates centred on
// and scaled by a sphere fit so that the matrix is well conditioned. Then
// c = −A⁻¹b and W = (A/k)^½, k = cᵀAc − d, scaled to det W = 1 (only the
// direction of W (m − c) matters to a heading). Not ok when the quadric is
// not an ellipsoid (A/k not positive definite: too little coverage).
struct EllipsoidFit {
  Eigen::Vector3d center_uT = Eigen::Vector3d::Constant(NAN);
  Eigen::Matrix3d correction = Eigen::Matrix3d::Constant(NAN);  // W, det 1
  Eigen::Vector3d axis_ratios = Eigen::Vector3d::Constant(NAN);  // eigenvalues of W, ascending
  bool ok() const { return center_uT.allFinite(); }
};

template <typename Use>
EllipsoidFit FitEllipsoid(const std::vector<ReplayRow>& rows, const SphereFit& sphere, Use use) {
  EllipsoidFit fit;
  if (!sphere.ok() || !(sphere.radius_uT > 0.0)) return fit;
  using Vector10d = Eigen::Matrix<double, 10, 1>;
  Eigen::Matrix<double, 10, 10> normal = Eigen::Matrix<double, 10, 10>::Zero();
  for (size_t i = 0; i < rows.size(); ++i) {
    if (!use(i)) continue;
    const Eigen::Vector3d u = (rows[i].sample.mag_device_uT - sphere.center_uT) / sphere.radius_uT;
    Vector10d d;
    d << u.x() * u.x(), u.y() * u.y(), u.z() * u.z(), 2 * u.x() * u.y(), 2 * u.x() * u.z(),
        2 * u.y() * u.z(), 2 * u.x(), 2 * u.y(), 2 * u.z(), 1.0;
    normal += d * d.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 10, 10>> eigen(normal);
  if (eigen.info() != Eigen::Success) return fit;
  const Vector10d v = eigen.eigenvectors().col(0);  // smallest eigenvalue
  Eigen::Matrix3d a;
  a << v(0), v(3), v(4), v(3), v(1), v(5), v(4), v(5), v(2);
  const Eigen::Vector3d center_u = -a.ldlt().solve(v.segment<3>(6));
  const double k = center_u.dot(a * center_u) - v(9);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> shape(a / k);
  if (shape.info() != Eigen::Success || !(shape.eigenvalues().minCoeff() > 0.0)) return fit;
  const Eigen::Vector3d root = shape.eigenvalues().cwiseSqrt();
  const double scale = std::cbrt(root.prod());
  fit.correction = shape.eigenvectors() * (root / scale).asDiagonal() *
                   shape.eigenvectors().transpose();
  fit.axis_ratios = root / scale;
  fit.center_uT = sphere.center_uT + sphere.radius_uT * center_u;
  return fit;
}

// Offset disturbances (a magnet riding on the device changes the hard-iron
// offset while it is attached): 1 s windows whose median | |m - c| - R |
// exceeds kDisturbedWindowUT against a sphere refitted without the
// windows flagged so far (3 rounds, starting from the whole-trial fit that
// the README's truth column is). The README puts the recordings' soft-iron
// residual at 0.8-1.5 uT RMS, so 3 uT is well outside the undisturbed sphere.
constexpr double kDisturbedWindowUT = 3.0;

struct Span {
  double start_s, end_s;
};

std::vector<Span> FindOffsetDisturbances(const std::vector<ReplayRow>& rows,
                                         std::vector<bool>* disturbed_row) {
  disturbed_row->assign(rows.size(), false);
  if (rows.empty()) return {};
  const double t0 = rows.front().time_s;
  const size_t windows = static_cast<size_t>((rows.back().time_s - t0) / 1.0) + 1;
  std::vector<bool> flagged(windows, false);
  auto window_of = [&](size_t i) { return static_cast<size_t>((rows[i].time_s - t0) / 1.0); };
  for (int round = 0; round < 3; ++round) {
    const SphereFit fit = FitSphere(rows, [&](size_t i) { return !flagged[window_of(i)]; });
    if (!fit.ok()) break;
    std::vector<std::vector<double>> residuals(windows);
    for (size_t i = 0; i < rows.size(); ++i)
      residuals[window_of(i)].push_back(
          std::abs((rows[i].sample.mag_device_uT - fit.center_uT).norm() - fit.radius_uT));
    for (size_t w = 0; w < windows; ++w) {
      std::vector<double>& r = residuals[w];
      if (r.empty()) continue;
      std::nth_element(r.begin(), r.begin() + r.size() / 2, r.end());
      flagged[w] = r[r.size() / 2] > kDisturbedWindowUT;
    }
  }
  std::vector<Span> spans;
  for (size_t w = 0; w < windows; ++w) {
    if (!flagged[w]) continue;
    const double a = t0 + static_cast<double>(w), b = a + 1.0;
    if (!spans.empty() && a - spans.back().end_s <= 5.0) {
      spans.back().end_s = b;  // merge flags less than 5 s apart
    } else {
      spans.push_back({a, b});
    }
  }
  for (size_t i = 0; i < rows.size(); ++i)
    for (const Span& span : spans)
      if (rows[i].time_s >= span.start_s && rows[i].time_s < span.end_s) (*disturbed_row)[i] = true;
  return spans;
}

// The north check. The heading scores remove one constant, the difference
// between the motion capture's optical north and magnetic north, taken from
// the reference offset's own headings. That constant belongs to the lab, not
// to a trial: every trial of one session should imply about the same value.
// A reference offset that is wrong on the scored rows implies a different
// one, and then every heading scored against it inherits the difference.
// This prints the constant each reference implies, so that whether the truth
// column is the true offset on a disturbed trial's scored rows is decided by
// the undisturbed trials, not by the calibrator under test.
struct NorthConstant {
  std::string trial;
  bool offset_disturbed = false;
  double truth_column_deg = NAN;  // implied by the truth column's offset (per-sample headings)
  double segment_fit_deg = NAN;   // implied by the segment fits (disturbed trials only)
};

void PrintNorthCheck(const std::vector<NorthConstant>& north) {
  std::vector<double> lab;
  std::string undisturbed;
  for (const NorthConstant& n : north) {
    if (n.offset_disturbed || !std::isfinite(n.truth_column_deg)) continue;
    lab.push_back(n.truth_column_deg);
    char text[64];
    std::snprintf(text, sizeof text, "%s%s %+.2f", undisturbed.empty() ? "" : ", ",
                  n.trial.c_str(), n.truth_column_deg);
    undisturbed += text;
  }
  if (lab.empty()) return;
  const double lab_deg = CircularMeanDeg(lab);
  double spread_deg = 0;
  for (double v : lab) spread_deg = std::max(spread_deg, std::abs(WrapDeg(v - lab_deg)));
  std::printf("  north check: the constant magnetic - optical heading implied by each reference "
              "offset on the scored rows (per sample). Undisturbed trials (truth column): %s; "
              "lab constant %+.2f deg (all within %.2f deg)\n",
              undisturbed.c_str(), lab_deg, spread_deg);
  for (const NorthConstant& n : north) {
    if (!n.offset_disturbed) continue;
    std::printf("    trial %s: truth column %+.2f deg (%.2f from the lab constant)", n.trial.c_str(),
                n.truth_column_deg, std::abs(WrapDeg(n.truth_column_deg - lab_deg)));
    if (std::isfinite(n.segment_fit_deg))
      std::printf(", segment fits %+.2f deg (%.2f from it)", n.segment_fit_deg,
                  std::abs(WrapDeg(n.segment_fit_deg - lab_deg)));
    std::printf("\n");
  }
}

void RunBroad(const BenchOptions& options) {
  std::printf("\n== BROAD recordings (%s) ==\n", options.broad_dir.c_str());
  const char* files[] = {"03_undisturbed_slow_rotation_C.csv",
                         "05_undisturbed_slow_rotation_with_breaks_B.csv",
                         "21_undisturbed_fast_combined.csv",
                         "29_disturbed_stationary_magnet_B.csv",
                         "34_disturbed_attached_magnet_3cm.csv"};
  std::printf("%-6s %-9s %12s %12s %12s %14s %12s %12s %10s %10s %9s\n", "trial", "mode",
              "t_2uT_s", "final_uT", "max_after15", "max_after_conv", "head_rms", "truth_rms",
              "head_raw", "truth_raw", "n_still");
  const HeadingOptions& heading_options = options.heading;
  const HeadingFilterOptions& filter_options = options.heading_filter;
  std::vector<std::string> notes;
  std::vector<NorthConstant> north;  // the north check, printed last
  for (const char* file : files) {
    ReplayRecording rec;
    std::string error;
    const std::string path = options.broad_dir + "/" + file;
    if (!ReadReplayFile(path, &rec, &error)) {
      std::fprintf(stderr, "compass-bench: %s\n", error.c_str());
      continue;
    }
    const std::string trial(file, 2);
    double first_motion = NAN;
    for (const ReplayRow& row : rec.rows)
      if (row.truth.still == 0.0) {
        first_motion = row.time_s;
        break;
      }
    // Offset disturbances (an attached magnet): the truth column is ONE
    // sphere fit over the whole trial (README), so where the offset changed
    // for a while it is a blend of both offsets and wrong everywhere. As a
    // second reference, the README's definition is applied to each
    // constant-offset segment between disturbances: a sphere fit over that
    // segment's rows. The README truth column stays the primary reference.
    std::vector<bool> disturbed_row;
    const std::vector<Span> spans = FindOffsetDisturbances(rec.rows, &disturbed_row);
    std::vector<Eigen::Vector3d> segment_offset(rec.rows.size(), Eigen::Vector3d::Constant(NAN));
    std::string segment_text;
    if (!spans.empty()) {
      const SphereFit whole = FitSphere(rec.rows, [](size_t) { return true; });
      const SphereFit clean = FitSphere(rec.rows, [&](size_t i) { return !disturbed_row[i]; });
      char line[512];
      std::snprintf(line, sizeof line,
                    "  trial %s: offset disturbance (1 s windows off the undisturbed sphere by "
                    "more than %.0f uT median):", trial.c_str(), kDisturbedWindowUT);
      std::string note = line;
      for (const Span& span : spans) {
        std::snprintf(line, sizeof line, " %.0f-%.0f s", span.start_s, span.end_s);
        note += line;
      }
      std::snprintf(line, sizeof line,
                    ".\n    Whole-trial sphere fit (= the truth column, |diff| %.3f uT): residual "
                    "%.2f uT RMS; without the disturbance: %.2f uT RMS, centre %.2f uT away.",
                    (whole.center_uT - rec.rows.front().truth.offset_uT).norm(),
                    whole.residual_rms_uT, clean.residual_rms_uT,
                    (clean.center_uT - whole.center_uT).norm());
      note += line;
      // Segments: [previous span end, next span start).
      std::vector<double> bounds = {rec.rows.front().time_s};
      for (const Span& span : spans) bounds.push_back(span.start_s), bounds.push_back(span.end_s);
      bounds.push_back(rec.rows.back().time_s + 1.0);
      for (size_t b = 0; b + 1 < bounds.size(); b += 2) {
        const double a = bounds[b], e = bounds[b + 1];
        auto in_segment = [&](size_t i) {
          return rec.rows[i].time_s >= a && rec.rows[i].time_s < e && !disturbed_row[i];
        };
        const SphereFit fit = FitSphere(rec.rows, in_segment);
        // A segment with no motion (the still start) does not determine a
        // sphere: a resting device sees one point.
        bool moved = false;
        for (size_t i = 0; i < rec.rows.size(); ++i) moved |= in_segment(i) && rec.rows[i].truth.still == 0.0;
        std::snprintf(line, sizeof line, "\n    segment %.0f-%.0f s: ", a, std::min(e, rec.rows.back().time_s));
        note += line;
        if (!fit.ok() || !moved) {
          note += "no motion, no sphere (no reference)";
          continue;
        }
        std::snprintf(line, sizeof line,
                      "sphere fit residual %.2f uT RMS, centre %.2f uT from the truth column",
                      fit.residual_rms_uT, (fit.center_uT - rec.rows.front().truth.offset_uT).norm());
        note += line;
        for (size_t i = 0; i < rec.rows.size(); ++i)
          if (in_segment(i)) segment_offset[i] = fit.center_uT;
      }
      segment_text = note;
    }
    // The soft-iron ceiling: how much an ellipsoid correction fitted over the
    // trial's undisturbed rows would change the scored per-sample headings
    // against the sphere of the truth column (the RLS pass below scores it).
    const EllipsoidFit ellipsoid = FitEllipsoid(
        rec.rows, FitSphere(rec.rows, [&](size_t i) { return !disturbed_row[i]; }),
        [&](size_t i) { return !disturbed_row[i]; });
    std::vector<double> ellipsoid_raw_diff;
    // Heading of the true offset on still rows (reference), with the
    // constant optical-north difference removed (circular mean).
    Plot plot;
    plot.title = "BROAD trial " + trial + ": offset error";
    plot.x_label = "time [s]";
    plot.y_label = "|true - estimated offset| [uT]";
    plot.log_y = true;
    plot.y_max = 1000;  // the lower end from the data: a curve below a fixed 0.1 would vanish
    for (CalibratorMode mode : {CalibratorMode::kRls, CalibratorMode::kBuffered}) {
      auto cal = Make(options, mode);
      VerticalFieldMonitor vertical_check(options.vertical_check);
      Series series{ModeName(mode), mode == CalibratorMode::kRls ? kRlsColor : kBufferedColor,
                    {}};
      series.markers = false;
      double last_bad = NAN, max_after15 = 0, final_err = NAN;
      std::vector<double> heading_diff, heading_truth_diff, heading_raw_diff, heading_truth_raw_diff;
      HeadingFilter est_filter(filter_options), tru_filter(filter_options),
          seg_filter(filter_options);
      std::vector<double> seg_est_diff, seg_ref_diff, seg_est_raw_diff, seg_ref_raw_diff,
          seg_offset_error;
      std::vector<double> scored_times;
      std::vector<double> error_trace, time_trace;
      int k = 0;
      for (const ReplayRow& row : rec.rows) {
        AddMonitored(cal.get(), &vertical_check, row.time_s, row.sample.mag_device_uT,
                     row.sample.accel_device_mps2);
        const double e = (cal->estimate().offset_uT - row.truth.offset_uT).norm();
        error_trace.push_back(e);
        time_trace.push_back(row.time_s);
        if (e > 2.0) last_bad = row.time_s;
        if (row.time_s >= first_motion + 15.0) max_after15 = std::max(max_after15, e);
        final_err = e;
        if (k++ % 10 == 0) series.points.emplace_back(row.time_s, e);
        // Estimate and true-offset reference through the same pipeline:
        // SolveHeading, then each its own HeadingFilter (daemon defaults)
        // fed with every row, so both see the same history.
        const Eigen::Vector3d est_mag = cal->estimate().Correct(row.sample.mag_device_uT);
        const Eigen::Vector3d tru_mag = row.sample.mag_device_uT - row.truth.offset_uT;
        const HeadingSolution est = SolveHeading(est_mag, row.sample.accel_device_mps2, heading_options);
        const HeadingSolution tru = SolveHeading(tru_mag, row.sample.accel_device_mps2, heading_options);
        const FilteredHeading est_f =
            est_filter.Update(row.time_s, est, est_mag, row.sample.accel_device_mps2);
        const FilteredHeading tru_f =
            tru_filter.Update(row.time_s, tru, tru_mag, row.sample.accel_device_mps2);
        const size_t row_index = static_cast<size_t>(&row - rec.rows.data());
        const Eigen::Vector3d& seg_offset = segment_offset[row_index];
        const Eigen::Vector3d seg_mag = row.sample.mag_device_uT - seg_offset;
        const HeadingSolution seg =
            seg_offset.allFinite() ? SolveHeading(seg_mag, row.sample.accel_device_mps2, heading_options)
                                   : HeadingSolution{};
        const FilteredHeading seg_f =
            seg_filter.Update(row.time_s, seg, seg_mag, row.sample.accel_device_mps2);
        if (row.truth.still == 1.0 && row.truth.has_heading() &&
            std::abs(row.truth.y_up) < 0.8 && row.time_s >= first_motion + 15.0) {
          if (est.valid() && tru.valid()) {
            heading_diff.push_back(WrapDeg(est_f.magnetic_heading_deg - row.truth.heading_deg));
            heading_truth_diff.push_back(WrapDeg(tru_f.magnetic_heading_deg - row.truth.heading_deg));
            heading_raw_diff.push_back(WrapDeg(est.magnetic_heading_deg - row.truth.heading_deg));
            heading_truth_raw_diff.push_back(WrapDeg(tru.magnetic_heading_deg - row.truth.heading_deg));
            scored_times.push_back(row.time_s);
            if (mode == CalibratorMode::kRls && ellipsoid.ok()) {
              const HeadingSolution ell = SolveHeading(
                  ellipsoid.correction * (row.sample.mag_device_uT - ellipsoid.center_uT),
                  row.sample.accel_device_mps2, heading_options);
              if (ell.valid())
                ellipsoid_raw_diff.push_back(WrapDeg(ell.magnetic_heading_deg - row.truth.heading_deg));
            }
            if (seg.valid() && seg_f.valid) {
              seg_est_diff.push_back(heading_diff.back());
              seg_ref_diff.push_back(WrapDeg(seg_f.magnetic_heading_deg - row.truth.heading_deg));
              seg_est_raw_diff.push_back(heading_raw_diff.back());
              seg_ref_raw_diff.push_back(WrapDeg(seg.magnetic_heading_deg - row.truth.heading_deg));
              seg_offset_error.push_back((cal->estimate().offset_uT - seg_offset).norm());
            }
          }
        }
      }
      // Max error after the estimate first came within 2 µT.
      double max_after_conv = NAN;
      for (size_t i = 0; i < error_trace.size(); ++i)
        if (error_trace[i] <= 2.0 && time_trace[i] >= first_motion) {
          max_after_conv = 0;
          for (size_t j = i; j < error_trace.size(); ++j)
            max_after_conv = std::max(max_after_conv, error_trace[j]);
          break;
        }
      auto rms_about_mean = [](const std::vector<double>& d, const std::vector<double>& ref) -> double {
        // The optical north differs from magnetic north by a constant: take
        // the mean difference of the TRUE-offset heading as that constant for
        // both, so both are judged against the same north.
        if (d.empty()) return NAN;
        const double mean = CircularMeanDeg(ref);
        double s = 0;
        for (double v : d) s += WrapDeg(v - mean) * WrapDeg(v - mean);
        return std::sqrt(s / d.size());
      };
      const double t_conv = std::isnan(last_bad) ? 0.0 : last_bad - first_motion;
      std::printf("%-6s %-9s %12.2f %12.3f %12.3f %14.3f %12.3f %12.3f %10.3f %10.3f %9zu\n",
                  trial.c_str(), ModeName(mode), t_conv, final_err, max_after15, max_after_conv,
                  rms_about_mean(heading_diff, heading_truth_diff),
                  rms_about_mean(heading_truth_diff, heading_truth_diff),
                  rms_about_mean(heading_raw_diff, heading_truth_raw_diff),
                  rms_about_mean(heading_truth_raw_diff, heading_truth_raw_diff),
                  heading_diff.size());
      plot.series.push_back(series);
      if (mode != CalibratorMode::kRls) continue;
      north.push_back({trial, !spans.empty(), CircularMeanDeg(heading_truth_raw_diff),
                       CircularMeanDeg(seg_ref_raw_diff)});
      // Which rows were scored (RLS pass; the buffered pass scores the same).
      std::string where;
      int listed = 0;
      for (size_t i = 0; i < scored_times.size(); ++i) {
        const size_t start = i;
        while (i + 1 < scored_times.size() && scored_times[i + 1] - scored_times[i] < 0.5) ++i;
        char span_text[64];
        if (listed++ < 6) {
          std::snprintf(span_text, sizeof span_text, " %.1f-%.1f", scored_times[start], scored_times[i]);
          where += span_text;
        } else if (listed == 7) {
          where += " ...";
        }
      }
      char line[256];
      std::snprintf(line, sizeof line, "  trial %s: %zu scored still rows in %d spans (s):%s",
                    trial.c_str(), scored_times.size(), listed, where.c_str());
      notes.push_back(line);
      std::snprintf(line, sizeof line,
                    "    vertical check: %ld of %zu samples not fitted (a field change while "
                    "the tilt held)",
                    vertical_check.flagged_samples(), rec.rows.size());
      notes.push_back(line);
      if (ellipsoid.ok() && !ellipsoid_raw_diff.empty()) {
        std::snprintf(line, sizeof line,
                      "    soft iron: an ellipsoid fitted over the undisturbed rows (axes %.3f / "
                      "%.3f / %.3f) gives per-sample heading RMS %.3f deg on %zu of these rows "
                      "(the truth column's sphere: %.3f)",
                      ellipsoid.axis_ratios(0), ellipsoid.axis_ratios(1), ellipsoid.axis_ratios(2),
                      rms_about_mean(ellipsoid_raw_diff, ellipsoid_raw_diff),
                      ellipsoid_raw_diff.size(),
                      rms_about_mean(heading_truth_raw_diff, heading_truth_raw_diff));
        notes.push_back(line);
      }
      if (!segment_text.empty()) {
        double mean_error = 0;
        for (double v : seg_offset_error) mean_error += v;
        mean_error = seg_offset_error.empty() ? NAN : mean_error / seg_offset_error.size();
        char result[768];
        std::snprintf(result, sizeof result,
                      "\n    against the segment fits (%zu of the scored rows; same filter "
                      "pipeline): rls head_rms %.3f vs reference %.3f deg (diff %+.3f; truth "
                      "column: %+.3f); per-sample %.3f vs %.3f deg (diff %+.3f; truth column: "
                      "%+.3f); |rls - segment fit| on those rows %.2f uT",
                      seg_est_diff.size(), rms_about_mean(seg_est_diff, seg_ref_diff),
                      rms_about_mean(seg_ref_diff, seg_ref_diff),
                      rms_about_mean(seg_est_diff, seg_ref_diff) -
                          rms_about_mean(seg_ref_diff, seg_ref_diff),
                      rms_about_mean(heading_diff, heading_truth_diff) -
                          rms_about_mean(heading_truth_diff, heading_truth_diff),
                      rms_about_mean(seg_est_raw_diff, seg_ref_raw_diff),
                      rms_about_mean(seg_ref_raw_diff, seg_ref_raw_diff),
                      rms_about_mean(seg_est_raw_diff, seg_ref_raw_diff) -
                          rms_about_mean(seg_ref_raw_diff, seg_ref_raw_diff),
                      rms_about_mean(heading_raw_diff, heading_truth_raw_diff) -
                          rms_about_mean(heading_truth_raw_diff, heading_truth_raw_diff),
                      mean_error);
        notes.push_back(segment_text + result);
      }
    }
    SavePlot(plot, options, "broad_" + trial + ".png");
  }
  std::printf("  t_2uT_s: seconds from the first motion until the error stays within 2 uT\n"
              "  max_after15: max error from first motion + 15 s on; head_rms/truth_rms: heading\n"
              "  RMS on still rows (|y_up| < 0.8, from first motion + 15 s), estimated vs true offset,\n"
              "  both through the heading filter (daemon defaults); head_raw/truth_raw: the same\n"
              "  rows, per-sample headings (no filter). Both modes run the daemon's pipeline:\n"
              "  the vertical field check ([calibration.vertical_check]) before the calibrator\n");
  for (const std::string& note : notes) std::printf("%s\n", note.c_str());
  PrintNorthCheck(north);
}

#include "tools/bench_soft_iron.h"  // RunSoftIronSim: the soft-iron rows

bool ParseArgs(int argc, char** argv, BenchOptions* options) {
  bool seeds_given = false;
  for (int i = 1; i < argc; ++i) {
    const std::string_view arg = argv[i];
    auto value = [&](const char* name) -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "compass-bench: %s needs a value\n", name);
        return nullptr;
      }
      return argv[++i];
    };
    if (arg == "--help" || arg == "-h") {
      Usage();
      std::exit(0);
    } else if (arg == "--out-dir") {
      const char* v = value("--out-dir");
      if (!v) return false;
      options->out_dir = v;
    } else if (arg == "--scenario") {
      const char* v = value("--scenario");
      if (!v) return false;
      options->scenario = v;
      if (options->scenario != "all" && options->scenario != "paper" &&
          options->scenario != "cost" && options->scenario != "extra" &&
          options->scenario != "broad" && options->scenario != "softiron" &&
          options->scenario != "broad-softiron") {
        std::fprintf(stderr, "compass-bench: --scenario must be all, paper, cost, extra, broad, "
                             "softiron or broad-softiron, got '%s'\n", v);
        return false;
      }
    } else if (arg == "--broad-dir") {
      const char* v = value("--broad-dir");
      if (!v) return false;
      options->broad_dir = v;
    } else if (arg == "--seeds") {
      const char* v = value("--seeds");
      if (!v) return false;
      char* end = nullptr;
      const long n = std::strtol(v, &end, 10);
      if (end == v || *end != '\0' || n < 1 || n > 1000) {
        std::fprintf(stderr, "compass-bench: --seeds must be an integer in [1, 1000], got '%s'\n",
                     v);
        return false;
      }
      options->seeds = static_cast<int>(n);
      seeds_given = true;
    } else if (arg == "--quick") {
      options->quick = true;
    } else if (arg == "--config") {
      const char* v = value("--config");
      if (!v) return false;
      options->config_path = v;
    } else {
      std::fprintf(stderr, "compass-bench: unknown argument '%s' (see --help)\n", argv[i]);
      return false;
    }
  }
  if (options->quick && !seeds_given) options->seeds = 3;
  if (!options->config_path.empty()) {
#ifdef COMPASSD_BENCH_HAS_CONFIG
    DaemonConfig config;
    std::string error;
    if (!LoadConfigFile(options->config_path, &config, &error)) {
      std::fprintf(stderr, "compass-bench: config rejected:\n%s\n", error.c_str());
      return false;
    }
    options->calibrator = config.calibration;
    options->heading = config.heading;
    options->heading_filter = config.heading_filter;
    options->vertical_check = config.vertical_check;
    std::printf("compass-bench: [calibration] and [heading] from %s\n",
                options->config_path.c_str());
#else
    std::fprintf(stderr, "compass-bench: built without the config module; --config is "
                         "unavailable\n");
    return false;
#endif
  }
  return true;
}

}  // namespace
}  // namespace compassd

int main(int argc, char** argv) {
  compassd::BenchOptions options;
  if (!compassd::ParseArgs(argc, argv, &options)) return 2;
  try {
    const std::string& s = options.scenario;
    if (s == "all" || s == "paper") compassd::RunPaper(options);
    if (s == "all" || s == "cost") compassd::RunCost(options);
    if (s == "all" || s == "extra") compassd::RunExtra(options);
    if (s == "all" || s == "broad") compassd::RunBroad(options);
    if (s == "all" || s == "softiron") compassd::RunSoftIronSim(options);
    if (s == "all" || s == "broad-softiron") compassd::RunBroadSoftIron(options);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "compass-bench: %s\n", e.what());
    return 1;
  }
  return 0;
}
