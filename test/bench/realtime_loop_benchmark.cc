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
// after 10 ms of sleep dominate.
#include <benchmark/benchmark.h>

#include <string>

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

void BM_RealtimeLoopStep(benchmark::State& state) {
  const bool sink_in_loop = state.range(0) != 0;
  SimSource sim{SimSensorConfig{}};
  std::string error;
  if (!sim.Open(&error)) {
    state.SkipWithError(error.c_str());
    return;
  }
  auto calibrator = MakeCalibrator(CalibratorOptions{});
  LoopOutputs outputs;
  LoopControl control;
  RealtimeLoop loop(LoopSettings{}, &sim, calibrator.get(), &outputs, &control);
  DiscardingHeadingSink sink;
  if (sink_in_loop) loop.set_heading_sink(&sink);
  for (int i = 0; i < 2000; ++i) {  // past the calibrator's start-up
    loop.Step();
    DrainAll(&outputs);
  }
  for (auto _ : state) {
    loop.Step();
    DrainAll(&outputs);
  }
  state.SetLabel(sink_in_loop ? "heading sink in the loop" : "queue hand-off");
}
BENCHMARK(BM_RealtimeLoopStep)->Arg(1)->Arg(0);

}  // namespace
}  // namespace compassd

BENCHMARK_MAIN();
