// Google Benchmark of the calibrators' per-sample cost (reported, never
// asserted). Samples are precomputed (a noisy tumbling device with a
// 290 µT offset) so only AddSample() is timed.
//   build-*/test/bench/calibrator_benchmark --benchmark_filter=Rls
//       --benchmark_repetitions=5 --benchmark_min_time=1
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

// The soft-iron stage ([calibration.soft_iron] enabled) around the default
// RLS, on the same samples with a soft iron (condition ≈ 1.2) applied:
// whitening, binning (a 10×10 rank-1 moment update), the quarantine ring,
// and the inline fit every refit_interval_samples binned samples, amortised.
// Compare with BM_RlsAddSample/15 of the same run (the bound: ≤ 2×).
void BM_SoftIronAddSample(benchmark::State& state) {
  std::vector<Eigen::Vector3d> samples = TumbleSamples(false);
  Eigen::Matrix3d s;
  s << 1.08, 0.03, -0.02, 0.03, 0.95, 0.04, -0.02, 0.04, 1.0;
  const Eigen::Vector3d c(152.0, -87.0, 231.0);
  for (Eigen::Vector3d& m : samples) m = c + s * (m - c);
  SoftIronOptions options;
  options.enabled = true;
  SoftIronCalibrator cal(std::make_unique<RlsCalibrator>(RlsCalibratorOptions{}), options, 22.0,
                         67.0);
  double t = 0.0;
  for (const auto& m : samples) cal.AddSample(t += 0.01, m);  // converge and adopt first
  const uint64_t fits_before = cal.soft_iron_fits();
  const double fit_ns_before = cal.soft_iron_fit_cpu_ns();
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(cal.AddSample(t += 0.01, samples[i]));
    i = (i + 1) % samples.size();
  }
  const double fits = static_cast<double>(cal.soft_iron_fits() - fits_before);
  state.counters["adopted"] = cal.estimate().soft_iron_adopted ? 1.0 : 0.0;
  state.counters["fits_per_sample"] = fits / static_cast<double>(state.iterations());
  state.counters["us_per_fit"] =
      fits > 0 ? 1e-3 * (cal.soft_iron_fit_cpu_ns() - fit_ns_before) / fits : 0.0;
}
BENCHMARK(BM_SoftIronAddSample);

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
