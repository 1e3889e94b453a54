// The realtime loop's own work per cycle, on hot caches: RealtimeLoop::Step()
// (sim source read, screening, mount matrices, RLS, heading solver and
// filter, record hand-off) without the timer wait. With a heading sink that
// discards, and with the queue hand-off (drained each cycle by the
// benchmark, as the publisher thread would).
//
//   build/test/bench/realtime_loop_benchmark
//
// In the running daemon a cycle costs far more than this (see README,
// "Measured": daemon_footprint.py): the timer wake-up and the cold caches
// after 10 ms of sleep dominate. The *ColdCache benchmarks measure the second
// part: before every timed call they write one byte per cache line of a
// 128 MiB buffer (untimed, and larger than any last-level cache this runs
// on), so the call finds its code, data and page-table entries evicted, as
// after a sleep on a busy host. Each iteration's time is that one call alone
// (manual timing: the benchmark's own pause/resume would be cold too):
// the whole step, and its two largest parts, the simulated sensor's sample
// and the RLS update.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "compassd/calibrator_options.h"
#include "daemon/realtime_loop.h"
#include "sources/sim_source.h"

namespace compassd {
namespace {

class DiscardingHeadingSink final : public RealtimeHeadingSink {
 public:
  void PublishHeading(const HeadingRecord& record) noexcept override {
    benchmark::DoNotOptimize(record.heading.magnetic_heading_deg);
  }
  HeadingPublishStatistics statistics() const noexcept override { return {}; }
};

void DrainAll(LoopOutputs* out) {
  HeadingRecord h;
  CalibrationRecord c;
  StatusRecord s;
  LoopEvent e;
  CalibrationSnapshot snapshot;
  while (out->headings.TryPop(&h)) {}
  while (out->calibrations.TryPop(&c)) {}
  while (out->statuses.TryPop(&s)) {}
  while (out->events.TryPop(&e)) {}
  while (out->snapshots.TryPop(&snapshot)) {}
}

// The daemon's loop on the sim source with the default calibrator, run past
// the calibrator's start-up; each Step() drains the records as the publisher
// thread would.
struct WarmSimLoop {
  explicit WarmSimLoop(bool sink_in_loop) {
    if (!opened) return;
    if (sink_in_loop) loop.set_heading_sink(&sink);
    for (int i = 0; i < 2000; ++i) Step();
  }
  void Step() {
    loop.Step();
    DrainAll(&outputs);
  }

  SimSource sim{SimSensorConfig{}};
  std::string error;
  bool opened = sim.Open(&error);
  std::unique_ptr<Calibrator> calibrator = MakeCalibrator(CalibratorOptions{});
  LoopOutputs outputs;
  LoopControl control;
  DiscardingHeadingSink sink;
  RealtimeLoop loop{LoopSettings{}, &sim, calibrator.get(), &outputs, &control};
};

void BM_RealtimeLoopStep(benchmark::State& state) {
  const bool sink_in_loop = state.range(0) != 0;
  WarmSimLoop fixture(sink_in_loop);
  if (!fixture.opened) return state.SkipWithError(fixture.error.c_str());
  for (auto _ : state) fixture.Step();
  state.SetLabel(sink_in_loop ? "heading sink in the loop" : "queue hand-off");
}
BENCHMARK(BM_RealtimeLoopStep)->Arg(1)->Arg(0);

// Evicts the caches, then times one call of `step`.
template <typename Step>
void TimeColdCalls(benchmark::State& state, Step step) {
  static std::vector<char> buffer(std::size_t{128} << 20);
  for (auto _ : state) {
    for (std::size_t i = 0; i < buffer.size(); i += 64) buffer[i] = static_cast<char>(i);
    benchmark::ClobberMemory();
    const auto begin = std::chrono::steady_clock::now();
    step();
    const auto end = std::chrono::steady_clock::now();
    state.SetIterationTime(std::chrono::duration<double>(end - begin).count());
  }
}

void BM_RealtimeLoopStepColdCache(benchmark::State& state) {
  WarmSimLoop fixture(/*sink_in_loop=*/true);
  if (!fixture.opened) return state.SkipWithError(fixture.error.c_str());
  TimeColdCalls(state, [&] { fixture.Step(); });
  state.SetLabel("whole step, heading sink in the loop");
}

void BM_SimSourceReadColdCache(benchmark::State& state) {
  WarmSimLoop fixture(/*sink_in_loop=*/true);
  if (!fixture.opened) return state.SkipWithError(fixture.error.c_str());
  ImuSample sample;
  TimeColdCalls(state, [&] { benchmark::DoNotOptimize(fixture.sim.Read(&sample)); });
  state.SetLabel("simulated sensor's sample");
}

void BM_RlsUpdateColdCache(benchmark::State& state) {
  WarmSimLoop fixture(/*sink_in_loop=*/true);
  if (!fixture.opened) return state.SkipWithError(fixture.error.c_str());
  ImuSample sample;
  (void)fixture.sim.Read(&sample);
  double time_s = 1e-6 * static_cast<double>(sample.utime);  // the loop's time base
  TimeColdCalls(state, [&] {
    benchmark::DoNotOptimize(fixture.calibrator->AddSample(time_s += 0.01, sample.mag_device_uT));
  });
  state.SetLabel("RLS update (the same sample each time)");
}

BENCHMARK(BM_RealtimeLoopStepColdCache)
    ->UseManualTime()->Iterations(400)->Repetitions(3)->ReportAggregatesOnly();
BENCHMARK(BM_SimSourceReadColdCache)
    ->UseManualTime()->Iterations(400)->Repetitions(3)->ReportAggregatesOnly();
BENCHMARK(BM_RlsUpdateColdCache)
    ->UseManualTime()->Iterations(400)->Repetitions(3)->ReportAggregatesOnly();

}  // namespace
}  // namespace compassd

BENCHMARK_MAIN();
