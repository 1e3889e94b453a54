// Per-sample cost of the raw-I²C source, through the in-process register-map
// SMBus fake (test/hardware/fake_smbus_bus.h): what compassd's own code costs
// per sample — status checks, burst decode, SI conversion, the combining
// source — without the bus. On real hardware each SMBus transaction adds the
// ioctl plus the bus time (≈ 0.1 ms for a 6-byte burst at 400 kHz); Read()
// makes 4 transactions (status + burst per chip).
//
//   ninja -C build-i2c i2c_read_benchmark && build-i2c/test/bench/i2c_read_benchmark
#include <benchmark/benchmark.h>

#include <array>

#include "fake_smbus_bus.h"
#include "hardware/chip_driver.h"
#include "hardware/chip_registry.h"
#include "hardware/i2c_source.h"

namespace compassd {
namespace {

using testing::FakeSmbusBus;

struct Pair {
  const char* mag;
  const char* accel;
};
constexpr Pair kPairs[] = {{"qmc5883l", "lis3dh"}, {"hmc5883l", "adxl345"}, {"lis3mdl", "mpu6050"}};

// I2cSource::Read(): two chips, status + burst each, decode, timestamp.
void BM_I2cSourceRead(benchmark::State& state) {
  const Pair& pair = kPairs[state.range(0)];
  FakeSmbusBus bus;
  const ChipSpec& mag = *FindChipSpec(pair.mag);
  const ChipSpec& accel = *FindChipSpec(pair.accel);
  bus.AddChip(mag.default_address, mag);
  bus.AddChip(accel.default_address, accel);
  I2cSourceOptions options;
  options.magnetometer_chip = pair.mag;
  options.accelerometer_chip = pair.accel;
  std::string error;
  auto source = MakeI2cSource(options, bus.opener(), &error);
  if (!source || !source->Open(&error)) {
    state.SkipWithError(error.c_str());
    return;
  }
  ImuSample sample;
  for (auto _ : state) {
    const ReadResult r = source->Read(&sample);
    benchmark::DoNotOptimize(r);
    benchmark::DoNotOptimize(sample);
  }
  state.SetLabel(std::string(pair.mag) + "+" + pair.accel);
}
BENCHMARK(BM_I2cSourceRead)->DenseRange(0, 2);

// ChipDriver::Decode(): a 6-byte burst to three SI values (sign, byte order,
// justification, saturation check).
void BM_ChipDecode(benchmark::State& state) {
  static constexpr const char* kChips[] = {"qmc5883l", "hmc5883l", "lis3mdl",
                                           "lis3dh",   "adxl345",  "mpu6050"};
  const char* name = kChips[state.range(0)];
  const ChipSpec& spec = *FindChipSpec(name);
  std::string error;
  auto driver = ChipDriver::Create(spec, 0, 0, &error);
  std::array<uint8_t, 6> burst{};
  for (const RegisterWrite& w : I2cStubImage(spec)) {
    const unsigned at = w.reg - spec.data_register;
    if (w.reg >= spec.data_register && at < burst.size()) burst[at] = w.value;
  }
  Eigen::Vector3d value;
  for (auto _ : state) {
    benchmark::DoNotOptimize(burst);
    const ReadResult r = driver->Decode(burst, &value);
    benchmark::DoNotOptimize(r);
    benchmark::DoNotOptimize(value);
  }
  state.SetLabel(name);
}
BENCHMARK(BM_ChipDecode)->DenseRange(0, 5);

}  // namespace
}  // namespace compassd

BENCHMARK_MAIN();
