// Proves that I2cSource::Read() — every path: ok, not ready, rejected, I/O
// error — performs no heap allocation: a counting global operator new (this
// test binary only) counts allocations while reading through the fake bus.
#include <cerrno>
#include <cstdlib>

#include <gtest/gtest.h>

#include "counting_allocator.h"
#include "fake_smbus_bus.h"
#include "hardware/chip_registry.h"
#include "hardware/i2c_source.h"

namespace compassd {
namespace {

using testing::FakeSmbusBus;

TEST(I2cAllocationTest, CounterWorks) {
  const uint64_t before = testing::HeapAllocationCount();
  void* p = ::operator new(16);  // an explicit call: not elided
  ::operator delete(p);
  EXPECT_EQ(testing::HeapAllocationCount() - before, 1u);
}

TEST(I2cAllocationTest, ReadNeverAllocates) {
  for (const auto& [mag, accel, accel_address] :
       {std::tuple{"qmc5883l", "lis3dh", 0x18}, std::tuple{"hmc5883l", "adxl345", 0x53},
        std::tuple{"lis3mdl", "mpu6050", 0x68}}) {
    FakeSmbusBus bus;
    const ChipSpec& mag_spec = *FindChipSpec(mag);
    FakeSmbusBus::Chip& mag_chip = bus.AddChip(mag_spec.default_address, mag_spec);
    bus.AddChip(accel_address, *FindChipSpec(accel));
    I2cSourceOptions options;
    options.magnetometer_chip = mag;
    options.accelerometer_chip = accel;
    std::string error;
    auto source = MakeI2cSource(options, bus.opener(), &error);
    ASSERT_NE(source, nullptr) << error;
    ASSERT_TRUE(source->Open(&error)) << error;
    ImuSample sample;
    int counts[5] = {};
    const uint64_t before = testing::HeapAllocationCount();
    for (int i = 0; i < 1000; ++i) {
      mag_chip.registers[mag_spec.status_register] = (i % 3 == 1) ? 0x00 : mag_spec.ready_mask;
      mag_chip.fail_errno = (i % 7 == 3) ? EIO : 0;
      const bool saturate = i % 11 == 5;
      // X = 0x7fff (full scale) or 0x0000, in the chip's byte order.
      const bool big_endian = mag_spec.byte_order == ByteOrder::kBigEndian;
      uint8_t* x = &mag_chip.registers[mag_spec.data_register + mag_spec.axis_offset[0]];
      x[0] = saturate ? (big_endian ? 0x7f : 0xff) : 0x00;
      x[1] = saturate ? (big_endian ? 0xff : 0x7f) : 0x00;
      ++counts[static_cast<int>(source->Read(&sample).status)];
    }
    EXPECT_EQ(testing::HeapAllocationCount() - before, 0u) << mag << " + " << accel;
    EXPECT_GT(counts[static_cast<int>(ReadStatus::kOk)], 0) << mag;
    EXPECT_GT(counts[static_cast<int>(ReadStatus::kNotReady)], 0) << mag;
    EXPECT_GT(counts[static_cast<int>(ReadStatus::kError)], 0) << mag;
    EXPECT_GT(counts[static_cast<int>(ReadStatus::kRejected)], 0) << mag;
  }
}

}  // namespace
}  // namespace compassd
