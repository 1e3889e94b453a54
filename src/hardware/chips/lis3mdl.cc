// compassd chip driver: ST LIS3MDL 3-axis magnetometer.
//
// Datasheet facts used (ST LIS3MDL DocID024204 Rev 6):
//   address         0x1c (SDO/SA1 low) or 0x1e (high)
//   identification  WHO_AM_I 0x0f = 0x3d
//   CTRL_REG1 0x20  TEMP_EN[7], OM[6:5] X/Y mode (11 = ultra-high performance),
//                   DO[4:2] rate 0.625, 1.25, 2.5, 5, 10, 20, 40, 80 Hz = codes 0..7
//   CTRL_REG2 0x21  FS[6:5]: ±4 G 6842 LSB/G, ±8 G 3421, ±12 G 2281, ±16 G 1711
//   CTRL_REG3 0x22  MD[1:0] (00 = continuous conversion; reset value 11 = power-down)
//   CTRL_REG4 0x23  OMZ[3:2] Z mode (11 = ultra-high performance), BLE[1] = 0 little-endian
//   CTRL_REG5 0x24  BDU[6] block data update
//   STATUS    0x27  ZYXOR[7] overrun (counted), ZYXDA[3] new X, Y and Z data
//   OUT 0x28–0x2d   X L, X H, Y L, Y H, Z L, Z H, little-endian 16-bit
//   multi-byte reads auto-increment only when bit 7 of the register address
//   is set: the burst is an I²C block read at 0xa8.
// compassd writes CTRL_REG2 = FS << 5, CTRL_REG1 = 0x60 | DO << 2,
// CTRL_REG4 = 0x0c, CTRL_REG5 = 0x40, CTRL_REG3 = 0x00 (starts conversion).
//
// i2c-stub / fake image (probes, ZYXDA set, sample X = 1368, Y = −684,
// Z = 2737 counts ≈ (20, −10, 40) µT at the default ±4 G). Under i2c-stub,
// which has no auto-increment flag, the data must also be at 0xa8–0xad
// (FormatI2cStubPreload adds that mirror):
//   0x0f=0x3d 0x27=0x08
//   0x28=0x58 0x29=0x05  0x2a=0x54 0x2b=0xfd  0x2c=0xb1 0x2d=0x0a
#include "hardware/chip_spec.h"

namespace compassd {
namespace {

constexpr ChipRange kRanges[] = {
    {400.0, 0, kMicroteslaPerGauss / 6842.0, 32767},
    {800.0, 1, kMicroteslaPerGauss / 3421.0, 32767},
    {1200.0, 2, kMicroteslaPerGauss / 2281.0, 32767},
    {1600.0, 3, kMicroteslaPerGauss / 1711.0, 32767},
};
constexpr ChipRate kRates[] = {{0.625, 0}, {1.25, 1}, {2.5, 2},  {5.0, 3},
                               {10.0, 4},  {20.0, 5}, {40.0, 6}, {80.0, 7}};

void Configure(const ChipRange& range, const ChipRate& rate, ConfigWrites* writes) {
  writes->Add(0x21, static_cast<uint8_t>(range.code << 5));        // CTRL_REG2 FS
  writes->Add(0x20, static_cast<uint8_t>(0x60 | (rate.code << 2)));  // UHP X/Y, DO
  writes->Add(0x23, 0x0c);                                         // UHP Z, little-endian
  writes->Add(0x24, 0x40);                                         // BDU
  writes->Add(0x22, 0x00);                                         // continuous
}

constexpr RegisterWrite kStubImage[] = {
    {0x0f, 0x3d}, {0x27, 0x08}, {0x28, 0x58}, {0x29, 0x05},
    {0x2a, 0x54}, {0x2b, 0xfd}, {0x2c, 0xb1}, {0x2d, 0x0a},
};

}  // namespace

extern const ChipSpec kLis3mdlSpec = {
    .name = "lis3mdl",
    .part = "LIS3MDL",
    .kind = SensorKind::kMagnetometer,
    .default_address = 0x1e,
    .addresses = "0x1c or 0x1e (SDO/SA1 pin)",
    .id_register = 0x0f,
    .id_length = 1,
    .id_bytes = {0x3d, 0, 0, 0},
    .id_text = "WHO_AM_I",
    .ranges = kRanges,
    .default_range = 0,
    .rates = kRates,
    .default_rate = 7,
    .configure = Configure,
    .has_status = true,
    .status_register = 0x27,
    .ready_mask = 0x08,
    .overrun_mask = 0x80,
    .data_register = 0x28,
    .block_read_flag = 0x80,
    .stub_image = kStubImage,
    .expected_sample_SI = {1368.0 * 100.0 / 6842.0, -684.0 * 100.0 / 6842.0,
                           2737.0 * 100.0 / 6842.0},
};

}  // namespace compassd
