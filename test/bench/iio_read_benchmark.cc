// Per-sample cost of IioSource::Read() on a fake sysfs tree (tmpfs,
// /dev/shm when available): polled mode (liveness check + 6 preads + 6
// from_chars + conversion) and buffered mode (one read(2) of a scan from a
// FIFO standing in for /dev/iio:deviceN, decode, polled accelerometer or
// combo scan), plus the pure scan decode.
//
// tmpfs is faster than real sysfs: a real in_*_raw read also runs the
// driver's read_raw() (often an I²C transfer of 100 µs – several ms), and
// kernfs attribute reads cost more than tmpfs reads. These numbers are the
// userspace + syscall floor of compassd's side, not a device's cost.
//
// Run: build-iio/test/bench/iio_read_benchmark [--benchmark_repetitions=5]
#include <fcntl.h>
#include <unistd.h>

#include <benchmark/benchmark.h>

#include <vector>

#include "../hardware/iio_fake_sysfs.h"
#include "hardware/iio_scan.h"
#include "hardware/iio_source.h"

namespace compassd {
namespace {

using testing::FakeIioTree;

void BM_IioPolledRead(benchmark::State& state) {
  FakeIioTree tree;
  tree.AddHmc5883l(0);
  tree.AddMxc4005(1);
  IioSourceOptions options;
  options.magnetometer = "hmc5883l";
  options.accelerometer = "mxc4005";
  options.sysfs_root = tree.sysfs();
  IioSource source(options);
  std::string error;
  if (!source.Open(&error)) {
    state.SkipWithError(error.c_str());
    return;
  }
  ImuSample sample;
  for (auto _ : state) {
    const ReadResult result = source.Read(&sample);
    benchmark::DoNotOptimize(result);
    benchmark::DoNotOptimize(sample);
  }
}
BENCHMARK(BM_IioPolledRead);

// range(0) = 1: combo device (everything from the scan); 0: separate
// polled accelerometer.
void BM_IioBufferedRead(benchmark::State& state) {
  const bool combo = state.range(0) != 0;
  FakeIioTree tree;
  IioSourceOptions options;
  size_t scan_bytes = 0;
  if (combo) {
    tree.AddCombo(0);
    tree.AddTrigger(0, "fxos8700-dev0", false);
    options.magnetometer = "fxos8700";
    scan_bytes = 24;  // 6 × s16, timestamp at 16
  } else {
    tree.AddBmc150Magn(0, 0);
    tree.AddMxc4005(1);
    options.magnetometer = "bmc150_magn";
    options.accelerometer = "mxc4005";
    scan_bytes = 24;  // 3 × s32, timestamp at 16
  }
  tree.AddCharDeviceFifo(0);
  options.mode = IioReadMode::kBuffered;
  options.sysfs_root = tree.sysfs();
  options.dev_root = tree.dev();
  options.buffer_timeout_s = 3600;
  IioSource source(options);
  std::string error;
  if (!source.Open(&error)) {
    state.SkipWithError(error.c_str());
    return;
  }
  const int writer = ::open((tree.dev() + "/iio:device0").c_str(), O_WRONLY | O_NONBLOCK);
  std::vector<uint8_t> batch(scan_bytes * 2048, 0);
  for (size_t i = 0; i < batch.size(); i += scan_bytes) batch[i] = static_cast<uint8_t>(i);
  ImuSample sample;
  int64_t refills = 0;
  for (auto _ : state) {
    ReadResult result = source.Read(&sample);
    if (result.status == ReadStatus::kNotReady) {
      state.PauseTiming();
      if (::write(writer, batch.data(), batch.size()) < 0) state.SkipWithError("write");
      ++refills;
      state.ResumeTiming();
      result = source.Read(&sample);
    }
    benchmark::DoNotOptimize(result);
    benchmark::DoNotOptimize(sample);
  }
  state.counters["refills"] = static_cast<double>(refills);
  ::close(writer);
}
BENCHMARK(BM_IioBufferedRead)->Arg(0)->Arg(1);

void BM_IioDecodeScan(benchmark::State& state) {
  IioScanLayout layout;
  IioScanType type;
  std::string error;
  ParseIioScanType("be:s12/16>>4", &type, &error);
  for (int i = 0; i < 3; ++i) layout.Add(i, type);
  ParseIioScanType("le:s64/64>>0", &type, &error);
  layout.Add(3, type);
  layout.Finalize(&error);
  std::vector<uint8_t> scan(layout.scan_bytes(), 0x5A);
  for (auto _ : state) {
    int64_t sum = 0;
    for (int h = 0; h < 4; ++h) {
      sum += DecodeIioScanElement(scan.data() + layout.offset(h), layout.type(h));
    }
    benchmark::DoNotOptimize(sum);
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_IioDecodeScan);

}  // namespace
}  // namespace compassd

BENCHMARK_MAIN();
