// compassd chip driver: Analog Devices ADXL345 3-axis accelerometer.
//
// Datasheet facts used (ADI ADXL345 Rev. E):
//   address         0x53 (ALT ADDRESS low) or 0x1d (high)
//   identification  DEVID 0x00 = 0xe5
//   BW_RATE     0x2c  LOW_POWER[4] = 0, Rate[3:0]: 6.25, 12.5, 25, 50, 100,
//                     200, 400, 800, 1600, 3200 Hz = codes 0x6..0xf
//   POWER_CTL   0x2d  Measure[3] (0 = standby while configuring)
//   INT_ENABLE  0x2e  DATA_READY[7]
//   INT_SOURCE  0x30  DATA_READY[7] (new data), Overrun[0] (counted)
//   DATA_FORMAT 0x31  FULL_RES[3] = 1, Justify[2] = 0 (right-justified,
//                     sign-extended), Range[1:0] ±2/4/8/16 g; in full
//                     resolution 256 LSB/g (3.9 mg/LSB) on every range, with
//                     10, 11, 12, 13 significant bits
//   DATAX0 0x32–0x37  X0 X1 Y0 Y1 Z0 Z1, little-endian; multi-byte reads
//                     auto-increment: one I²C block read of 6 bytes.
// compassd writes POWER_CTL = 0x00, DATA_FORMAT = 0x08 | Range,
// BW_RATE = Rate, INT_ENABLE = 0x80, POWER_CTL = 0x08.
//
// i2c-stub / fake image (probes, DATA_READY set, X = 10, Y = −20, Z = 256
// counts = (10/256, −20/256, 1) g):
//   0x00=0xe5 0x30=0x80
//   0x32=0x0a 0x33=0x00  0x34=0xec 0x35=0xff  0x36=0x00 0x37=0x01
#include "hardware/chip_spec.h"

namespace compassd {
namespace {

constexpr double kFullResolution_mps2 = kStandardGravity_mps2 / 256.0;
constexpr ChipRange kRanges[] = {
    {2.0, 0, kFullResolution_mps2, 511},
    {4.0, 1, kFullResolution_mps2, 1023},
    {8.0, 2, kFullResolution_mps2, 2047},
    {16.0, 3, kFullResolution_mps2, 4095},
};
constexpr ChipRate kRates[] = {{6.25, 0x6},  {12.5, 0x7},  {25.0, 0x8},  {50.0, 0x9},
                               {100.0, 0xa}, {200.0, 0xb}, {400.0, 0xc}, {800.0, 0xd},
                               {1600.0, 0xe}, {3200.0, 0xf}};

void Configure(const ChipRange& range, const ChipRate& rate, ConfigWrites* writes) {
  writes->Add(0x2d, 0x00);                                     // standby
  writes->Add(0x31, static_cast<uint8_t>(0x08 | range.code));  // FULL_RES, right-justified
  writes->Add(0x2c, rate.code);                                // BW_RATE
  writes->Add(0x2e, 0x80);                                     // DATA_READY interrupt
  writes->Add(0x2d, 0x08);                                     // measure
}

constexpr RegisterWrite kStubImage[] = {
    {0x00, 0xe5}, {0x30, 0x80}, {0x32, 0x0a}, {0x33, 0x00},
    {0x34, 0xec}, {0x35, 0xff}, {0x36, 0x00}, {0x37, 0x01},
};

}  // namespace

extern const ChipSpec kAdxl345Spec = {
    .name = "adxl345",
    .part = "ADXL345",
    .kind = SensorKind::kAccelerometer,
    .default_address = 0x53,
    .addresses = "0x53 or 0x1d (ALT ADDRESS pin)",
    .id_register = 0x00,
    .id_length = 1,
    .id_bytes = {0xe5, 0, 0, 0},
    .id_text = "DEVID",
    .ranges = kRanges,
    .default_range = 0,
    .rates = kRates,
    .default_rate = 4,
    .configure = Configure,
    .has_status = true,
    .status_register = 0x30,
    .ready_mask = 0x80,
    .overrun_mask = 0x01,
    .data_register = 0x32,
    .stub_image = kStubImage,
    .expected_sample_SI = {10.0 * kFullResolution_mps2, -20.0 * kFullResolution_mps2,
                           256.0 * kFullResolution_mps2},
};

}  // namespace compassd
