// compassd chip driver: ST LIS3DH 3-axis accelerometer.
//
// Datasheet facts used (ST LIS3DH DocID17530 Rev 2):
//   address         0x18 (SA0 low) or 0x19 (high)
//   identification  WHO_AM_I 0x0f = 0x33
//   CTRL_REG1 0x20  ODR[7:4]: 1, 10, 25, 50, 100, 200, 400 Hz = codes 1..7,
//                   1344 Hz = 9 (normal / high-resolution); LPen[3] = 0;
//                   Zen Yen Xen [2:0] = 111
//   CTRL_REG3 0x22  I1_ZYXDA[4]: data-ready on INT1
//   CTRL_REG4 0x23  BDU[7], BLE[6] = 0 little-endian, FS[5:4] ±2/4/8/16 g,
//                   HR[3] high-resolution (12-bit)
//   STATUS    0x27  ZYXOR[7] overrun (counted), ZYXDA[3] new X, Y and Z data
//   OUT 0x28–0x2d   X L, X H, Y L, Y H, Z L, Z H: little-endian, left-justified
//                   12-bit in high-resolution mode (drop 4 bits); sensitivity
//                   1, 2, 4, 12 mg/digit at ±2, 4, 8, 16 g
//   multi-byte reads auto-increment only with bit 7 of the register address
//   set: the burst is an I²C block read at 0xa8.
// compassd writes CTRL_REG1 = ODR << 4 | 0x07, CTRL_REG4 = 0x88 | FS << 4,
// CTRL_REG3 = 0x10.
//
// i2c-stub / fake image (probes, ZYXDA set, X = 50, Y = −30, Z = 1000 counts
// = (0.05, −0.03, 1.0) g at the default ±2 g; the low nibbles are noise the
// driver drops). Under i2c-stub the data must also be at 0xa8–0xad
// (FormatI2cStubPreload adds that mirror):
//   0x0f=0x33 0x27=0x08
//   0x28=0x2f 0x29=0x03  0x2a=0x2f 0x2b=0xfe  0x2c=0x80 0x2d=0x3e
#include "hardware/chip_spec.h"

namespace compassd {
namespace {

constexpr ChipRange kRanges[] = {
    {2.0, 0, 1e-3 * kStandardGravity_mps2, 2047},
    {4.0, 1, 2e-3 * kStandardGravity_mps2, 2047},
    {8.0, 2, 4e-3 * kStandardGravity_mps2, 2047},
    {16.0, 3, 12e-3 * kStandardGravity_mps2, 2047},
};
constexpr ChipRate kRates[] = {{1.0, 1},   {10.0, 2},  {25.0, 3},  {50.0, 4},
                               {100.0, 5}, {200.0, 6}, {400.0, 7}, {1344.0, 9}};

void Configure(const ChipRange& range, const ChipRate& rate, ConfigWrites* writes) {
  writes->Add(0x20, static_cast<uint8_t>((rate.code << 4) | 0x07));   // ODR, X Y Z on
  writes->Add(0x23, static_cast<uint8_t>(0x88 | (range.code << 4)));  // BDU, FS, HR
  writes->Add(0x22, 0x10);                                            // DRDY on INT1
}

constexpr RegisterWrite kStubImage[] = {
    {0x0f, 0x33}, {0x27, 0x08}, {0x28, 0x2f}, {0x29, 0x03},
    {0x2a, 0x2f}, {0x2b, 0xfe}, {0x2c, 0x80}, {0x2d, 0x3e},
};

}  // namespace

extern const ChipSpec kLis3dhSpec = {
    .name = "lis3dh",
    .part = "LIS3DH",
    .kind = SensorKind::kAccelerometer,
    .default_address = 0x18,
    .addresses = "0x18 or 0x19 (SA0 pin)",
    .id_register = 0x0f,
    .id_length = 1,
    .id_bytes = {0x33, 0, 0, 0},
    .id_text = "WHO_AM_I",
    .ranges = kRanges,
    .default_range = 0,
    .rates = kRates,
    .default_rate = 4,
    .configure = Configure,
    .has_status = true,
    .status_register = 0x27,
    .ready_mask = 0x08,
    .overrun_mask = 0x80,
    .data_register = 0x28,
    .block_read_flag = 0x80,
    .right_shift = 4,
    .stub_image = kStubImage,
    .expected_sample_SI = {0.05 * kStandardGravity_mps2, -0.03 * kStandardGravity_mps2,
                           1.0 * kStandardGravity_mps2},
};

}  // namespace compassd
