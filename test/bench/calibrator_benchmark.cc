// Google Benchmark of the calibrators' per-sample cost (reported, never
// asserted). Samples are precomputed (a noisy tumbling device with a
// 290 µT offset) so only AddSample() is timed.
//   build-*/test/bench/calibrator_benchmark --benchmark_filter=Rls
//       --benchmark_repetitions=5 --benchmark_min_time=1
// The soft-iron stage against the RLS in one run (issue 10's CPU bound:
// the loop's cost with the stage on at most 2× the RLS's; the
// loop_over_rls counter is that ratio, fits excluded as in the daemon,
// where they run on their own thread; fit_ns, us_per_fit and
// fits_per_sample are the fits' cost and frequency):
//   build-*/test/bench/calibrator_benchmark
//       --benchmark_filter='BM_RlsAddSample/15|BM_SoftIron'
//       --benchmark_repetitions=5 --benchmark_min_time=0.5
// Instructions per sample, immune to a shared machine's load: run under
//   valgrind --tool=callgrind --callgrind-out-file=cg.out
//       build-*/test/bench/calibrator_benchmark --benchmark_filter='BM_RlsAddSample/0$'
//       --benchmark_min_time=0.4
// (one command line each)// and divide RlsCalibrator::AddSample's inclusive Ir by its call count
// (`callgrind_annotate --tree=caller --inclusive=yes cg.out`, the caller line
// from BM_Rls...); the 8192 warm-up calls are included, so take the
// difference of two runs with different --benchmark_min_time for the steady
// state only.
#include <benchmark/benchmark.h>

#include <time.h>

#include <memory>
#include <vector>

#include "../core/calibration_test_util.h"
#include "compassd/buffered_calibrator.h"
#include "compassd/buffered_ellipsoid_calibrator.h"
#include "compassd/rls_calibrator.h"
#include "compassd/soft_iron_calibrator.h"

namespace compassd {
namespace {

constexpr int kSamples = 8192;

std::vector<Eigen::Vector3d> TumbleSamples(bool coil_second_half) {
  testing::Stream s;
  s.offset_uT = Eigen::Vector3d(152.0, -87.0, 231.0);
  s.noise_uT = 0.4;
  std::vector<Eigen::Vector3d> samples;
  for (int i = 0; i < kSamples; ++i) {
    if (coil_second_half && i == kSamples / 2) s.field_world_uT.setZero();
    samples.push_back(s.Sample(testing::TumbleOrientation(0.01 * i, 4.0)));
  }
  return samples;
}

// Steady state: converged, every sample goes through gating, novelty and
// (for most) the update.
void BM_RlsAddSample(benchmark::State& state) {
  const std::vector<Eigen::Vector3d> samples = TumbleSamples(false);
  RlsCalibratorOptions options;
  options.min_sample_spacing_uT = state.range(0) / 10.0;
  RlsCalibrator cal(options);
  double t = 0.0;
  for (const auto& m : samples) cal.AddSample(t += 0.01, m);  // converge first
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(cal.AddSample(t += 0.01, samples[i]));
    i = (i + 1) % samples.size();
  }
  state.counters["accepted_fraction"] =
      static_cast<double>(cal.estimate().accepted_samples) /
      static_cast<double>(cal.estimate().accepted_samples + cal.estimate().skipped_samples +
                          cal.estimate().rejected_samples);
}
// Arg = min_sample_spacing_uT × 10: 15 = default, 0 = every sample updates.
BENCHMARK(BM_RlsAddSample)->Arg(15)->Arg(0);

double ThreadCpuNs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e9 + static_cast<double>(ts.tv_nsec);
}

// The benchmark's samples with a soft iron (condition ≈ 1.2) applied about
// the offset.
std::vector<Eigen::Vector3d> SoftIronTumbleSamples() {
  std::vector<Eigen::Vector3d> samples = TumbleSamples(false);
  Eigen::Matrix3d s;
  s << 1.08, 0.03, -0.02, 0.03, 0.95, 0.04, -0.02, 0.04, 1.0;
  const Eigen::Vector3d c(152.0, -87.0, 231.0);
  for (Eigen::Vector3d& m : samples) m = c + s * (m - c);
  return samples;
}

std::unique_ptr<SoftIronCalibrator> MakeSoftIronStage() {
  SoftIronOptions options;
  options.enabled = true;
  return std::make_unique<SoftIronCalibrator>(std::make_unique<RlsCalibrator>(RlsCalibratorOptions{}),
                                              options, 22.0, 67.0);
}

// The soft-iron stage ([calibration.soft_iron] enabled) around the default
// RLS, on the same samples with a soft iron applied, fits INLINE (as in
// compass-replay and compass-bench): whitening, binning (the bin, its
// weight and a log entry), the quarantine ring, publishing, and every
// refit_interval_samples binned samples the fit (which first folds the
// log into the bins' monomial sums and sums the bins), amortised. The
// daemon's loop does not pay the fit (it runs on a thread there):
// BM_SoftIronLoopCostRatio separates the two.
void BM_SoftIronAddSample(benchmark::State& state) {
  const std::vector<Eigen::Vector3d> samples = SoftIronTumbleSamples();
  auto cal = MakeSoftIronStage();
  double t = 0.0;
  for (const auto& m : samples) cal->AddSample(t += 0.01, m);  // converge and adopt first
  const uint64_t fits_before = cal->soft_iron_fits();
  const double fit_ns_before = cal->soft_iron_fit_cpu_ns();
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(cal->AddSample(t += 0.01, samples[i]));
    i = (i + 1) % samples.size();
  }
  const double fits = static_cast<double>(cal->soft_iron_fits() - fits_before);
  state.counters["adopted"] = cal->estimate().soft_iron_adopted ? 1.0 : 0.0;
  state.counters["fits_per_sample"] = fits / static_cast<double>(state.iterations());
  state.counters["us_per_fit"] =
      fits > 0 ? 1e-3 * (cal->soft_iron_fit_cpu_ns() - fit_ns_before) / fits : 0.0;
  state.counters["fit_ns_per_sample"] =
      (cal->soft_iron_fit_cpu_ns() - fit_ns_before) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_SoftIronAddSample);

// THE ISSUE'S CPU FIGURE, in one run: batches of kBatch samples through the
// default RLS and through the stage (inline fits) alternate, each batch
// timed with the thread CPU clock, so load and frequency changes hit both
// alike. Counters (ns CPU per sample unless named otherwise):
//   rls_ns            the bare RLS (= BM_RlsAddSample/15)
//   stage_ns          the stage, fits included (= BM_SoftIronAddSample)
//   fit_ns            the fits alone (with the fold of the log of binned
//                     samples), amortised (soft_iron_fit_cpu_ns())
//   loop_ns           stage_ns − fit_ns: what the daemon's realtime loop
//                     pays per sample with the fits on their thread
//   loop_over_rls     loop_ns / rls_ns (the bound: ≤ 2)
//   stage_over_rls    stage_ns / rls_ns (inline: replays, compass-bench)
//   us_per_fit, fits_per_sample   the fit's cost per call and its frequency
void BM_SoftIronLoopCostRatio(benchmark::State& state) {
  constexpr int kBatch = 1024;
  const std::vector<Eigen::Vector3d> plain = TumbleSamples(false);
  const std::vector<Eigen::Vector3d> soft = SoftIronTumbleSamples();
  RlsCalibrator rls(RlsCalibratorOptions{});
  auto stage = MakeSoftIronStage();
  double t = 0.0;
  for (size_t k = 0; k < plain.size(); ++k) {
    t += 0.01;
    rls.AddSample(t, plain[k]);
    stage->AddSample(t, soft[k]);
  }
  const uint64_t fits_before = stage->soft_iron_fits();
  const double fit_ns_before = stage->soft_iron_fit_cpu_ns();
  double rls_ns = 0.0, stage_ns = 0.0;
  size_t i = 0;
  for (auto _ : state) {
    // (Both loops index the same way: a compare, no division.)
    const double t0 = ThreadCpuNs();
    double tr = t;
    size_t j = i;
    for (int k = 0; k < kBatch; ++k) {
      benchmark::DoNotOptimize(rls.AddSample(tr += 0.01, plain[j]));
      if (++j == plain.size()) j = 0;
    }
    const double t1 = ThreadCpuNs();
    j = i;
    for (int k = 0; k < kBatch; ++k) {
      benchmark::DoNotOptimize(stage->AddSample(t += 0.01, soft[j]));
      if (++j == soft.size()) j = 0;
    }
    const double t2 = ThreadCpuNs();
    rls_ns += t1 - t0;
    stage_ns += t2 - t1;
    i = j;
  }
  const double n = static_cast<double>(state.iterations()) * kBatch;
  const double fits = static_cast<double>(stage->soft_iron_fits() - fits_before);
  const double fit_ns = stage->soft_iron_fit_cpu_ns() - fit_ns_before;
  state.counters["rls_ns"] = rls_ns / n;
  state.counters["stage_ns"] = stage_ns / n;
  state.counters["fit_ns"] = fit_ns / n;
  state.counters["loop_ns"] = (stage_ns - fit_ns) / n;
  state.counters["loop_over_rls"] = (stage_ns - fit_ns) / rls_ns;
  state.counters["stage_over_rls"] = stage_ns / rls_ns;
  state.counters["us_per_fit"] = fits > 0 ? 1e-3 * fit_ns / fits : 0.0;
  state.counters["fits_per_sample"] = fits / n;
  state.counters["adopted"] = stage->estimate().soft_iron_adopted ? 1.0 : 0.0;
}
BENCHMARK(BM_SoftIronLoopCostRatio);

// Worst case: disturbed samples with the challenger estimator running too
// (two 4×4 updates per sample).
void BM_RlsAddSampleRelearning(benchmark::State& state) {
  std::vector<Eigen::Vector3d> samples = TumbleSamples(false);
  RlsCalibratorOptions options;
  options.min_sample_spacing_uT = 0.0;
  options.relearn_min_samples = 1 << 30;  // never adopt: keep both running
  RlsCalibrator cal(options);
  double t = 0.0;
  for (const auto& m : samples) cal.AddSample(t += 0.01, m);
  // A disturbance that never ends (a field-cancelling coil): every sample is
  // gated and fed to the challenger, which is never adopted.
  const std::vector<Eigen::Vector3d> coil = TumbleSamples(true);
  samples.assign(coil.begin() + kSamples / 2, coil.end());
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(cal.AddSample(t += 0.01, samples[i]));
    i = (i + 1) % samples.size();
  }
  state.counters["relearning"] = cal.relearning() ? 1.0 : 0.0;
}
BENCHMARK(BM_RlsAddSampleRelearning);

// Buffered: cost per sample including the O(N) spacing scan and the O(N)
// refit whenever a sample is kept. Arg = buffer size.
void BM_BufferedAddSample(benchmark::State& state) {
  const std::vector<Eigen::Vector3d> samples = TumbleSamples(false);
  BufferedCalibratorOptions options;
  options.buffer_size = static_cast<int>(state.range(0));
  options.min_sample_spacing_uT = 1.0;  // small enough that large buffers keep filling
  BufferedCalibrator cal(options);
  double t = 0.0;
  for (const auto& m : samples) cal.AddSample(t += 0.01, m);
  size_t i = 0;
  const uint64_t fits_before = cal.cost().fits;
  const double fit_ns_before = cal.cost().total_fit_cpu_ns;
  for (auto _ : state) {
    benchmark::DoNotOptimize(cal.AddSample(t += 0.01, samples[i]));
    i = (i + 1) % samples.size();
  }
  const double fits = static_cast<double>(cal.cost().fits - fits_before);
  state.counters["fits_per_sample"] = fits / static_cast<double>(state.iterations());
  state.counters["fit_cpu_ns"] = fits > 0 ? (cal.cost().total_fit_cpu_ns - fit_ns_before) / fits : 0;
}
BENCHMARK(BM_BufferedAddSample)->Arg(50)->Arg(100)->Arg(200)->Arg(500)->Arg(1000);

// Buffered with [calibration.soft_iron] enabled (BufferedEllipsoidCalibrator):
// the same buffer and schedule, plus the ellipsoid fit over the buffer at
// refit_interval_samples (second Arg: 200 = the default, 10 = the minimum,
// close to every refit) kept samples; a device with a few percent of soft
// iron. First Arg = buffer size.
void BM_BufferedEllipsoidAddSample(benchmark::State& state) {
  std::vector<Eigen::Vector3d> samples = TumbleSamples(false);
  Eigen::Matrix3d soft_iron;
  soft_iron << 1.08, 0.03, -0.02, 0.03, 0.95, 0.04, -0.02, 0.04, 1.0;
  for (auto& m : samples) m = soft_iron * m;
  BufferedCalibratorOptions options;
  options.buffer_size = static_cast<int>(state.range(0));
  options.min_sample_spacing_uT = 1.0;
  SoftIronOptions soft;
  soft.enabled = true;
  soft.refit_interval_samples = static_cast<int>(state.range(1));
  BufferedEllipsoidCalibrator cal(options, soft);
  double t = 0.0;
  for (const auto& m : samples) cal.AddSample(t += 0.01, m);
  size_t i = 0;
  const uint64_t fits_before = cal.cost().fits;
  const uint64_t ellipsoid_fits_before = cal.ellipsoid_fits();
  const double ellipsoid_ns_before = cal.ellipsoid_fit_cpu_ns();
  const double total_ns_before = cal.cost().total_fit_cpu_ns;
  for (auto _ : state) {
    benchmark::DoNotOptimize(cal.AddSample(t += 0.01, samples[i]));
    i = (i + 1) % samples.size();
  }
  const double fits = static_cast<double>(cal.cost().fits - fits_before);
  state.counters["fits_per_sample"] = fits / static_cast<double>(state.iterations());
  state.counters["fit_cpu_ns_per_sample"] =
      (cal.cost().total_fit_cpu_ns - total_ns_before) / static_cast<double>(state.iterations());
  state.counters["ellipsoid_fit_cpu_ns_per_sample"] =
      (cal.ellipsoid_fit_cpu_ns() - ellipsoid_ns_before) / static_cast<double>(state.iterations());
  const double ellipsoid_fits = static_cast<double>(cal.ellipsoid_fits() - ellipsoid_fits_before);
  state.counters["ellipsoid_fit_cpu_ns"] =
      ellipsoid_fits > 0 ? (cal.ellipsoid_fit_cpu_ns() - ellipsoid_ns_before) / ellipsoid_fits : 0;
  state.counters["adopted"] = cal.adopted() ? 1.0 : 0.0;
}
BENCHMARK(BM_BufferedEllipsoidAddSample)
    ->Args({100, 200})->Args({200, 200})->Args({500, 200})->Args({1000, 200})
    ->Args({200, 10})->Args({1000, 10});

}  // namespace
}  // namespace compassd

BENCHMARK_MAIN();
