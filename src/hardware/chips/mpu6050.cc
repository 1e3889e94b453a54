// compassd chip driver: InvenSense MPU-6050 6-axis IMU (accelerometer part).
//
// Datasheet / register map facts used (InvenSense RM-MPU-6000A-00 Rev 4.2):
//   address         0x68 (AD0 low) or 0x69 (high)
//   identification  WHO_AM_I 0x75 = 0x68 (MPU-6500 / MPU-9250 clones read
//                   0x70 / 0x71 and are not this chip)
//   SMPLRT_DIV   0x19  sample rate = 1 kHz / (1 + div) with the DLPF on:
//                      5, 10, 20, 50, 100, 200, 250, 500, 1000 Hz = div 199,
//                      99, 49, 19, 9, 4, 3, 1, 0
//   CONFIG       0x1a  DLPF_CFG[2:0] = 1 (accel 184 Hz, gyro output 1 kHz)
//   ACCEL_CONFIG 0x1c  AFS_SEL[4:3]: ±2 g 16384 LSB/g, ±4 g 8192, ±8 g 4096, ±16 g 2048
//   INT_ENABLE   0x38  DATA_RDY_EN[0]
//   INT_STATUS   0x3a  DATA_RDY_INT[0] (new data; cleared by reading INT_STATUS)
//   ACCEL_XOUT_H 0x3b–0x40  X H, X L, Y H, Y L, Z H, Z L: big-endian 16-bit;
//                      one I²C block read of 6 bytes
//   PWR_MGMT_1   0x6b  reset value 0x40 (SLEEP); 0x01 = awake, PLL on gyro X
// compassd writes PWR_MGMT_1 = 0x01, CONFIG = 0x01, SMPLRT_DIV = div,
// ACCEL_CONFIG = AFS_SEL << 3, INT_ENABLE = 0x01.
//
// i2c-stub / fake image (probes, DATA_RDY set, X = 164, Y = −328, Z = 16384
// counts = (164/16384, −328/16384, 1) g at the default ±2 g):
//   0x75=0x68 0x3a=0x01
//   0x3b=0x00 0x3c=0xa4  0x3d=0xfe 0x3e=0xb8  0x3f=0x40 0x40=0x00
#include "hardware/chip_spec.h"

namespace compassd {
namespace {

constexpr ChipRange kRanges[] = {
    {2.0, 0, kStandardGravity_mps2 / 16384.0, 32767},
    {4.0, 1, kStandardGravity_mps2 / 8192.0, 32767},
    {8.0, 2, kStandardGravity_mps2 / 4096.0, 32767},
    {16.0, 3, kStandardGravity_mps2 / 2048.0, 32767},
};
constexpr ChipRate kRates[] = {{5.0, 199},  {10.0, 99},  {20.0, 49},  {50.0, 19},  {100.0, 9},
                               {200.0, 4},  {250.0, 3},  {500.0, 1},  {1000.0, 0}};

void Configure(const ChipRange& range, const ChipRate& rate, ConfigWrites* writes) {
  writes->Add(0x6b, 0x01);                                    // wake, PLL clock
  writes->Add(0x1a, 0x01);                                    // DLPF_CFG = 1
  writes->Add(0x19, rate.code);                               // SMPLRT_DIV
  writes->Add(0x1c, static_cast<uint8_t>(range.code << 3));  // AFS_SEL
  writes->Add(0x38, 0x01);                                    // DATA_RDY_EN
}

constexpr RegisterWrite kStubImage[] = {
    {0x75, 0x68}, {0x3a, 0x01}, {0x3b, 0x00}, {0x3c, 0xa4},
    {0x3d, 0xfe}, {0x3e, 0xb8}, {0x3f, 0x40}, {0x40, 0x00},
};

}  // namespace

extern const ChipSpec kMpu6050Spec = {
    .name = "mpu6050",
    .part = "MPU-6050",
    .kind = SensorKind::kAccelerometer,
    .default_address = 0x68,
    .addresses = "0x68 or 0x69 (AD0 pin)",
    .id_register = 0x75,
    .id_length = 1,
    .id_bytes = {0x68, 0, 0, 0},
    .id_text = "WHO_AM_I",
    .ranges = kRanges,
    .default_range = 0,
    .rates = kRates,
    .default_rate = 4,
    .configure = Configure,
    .has_status = true,
    .status_register = 0x3a,
    .ready_mask = 0x01,
    .data_register = 0x3b,
    .byte_order = ByteOrder::kBigEndian,
    .stub_image = kStubImage,
    .expected_sample_SI = {164.0 / 16384.0 * kStandardGravity_mps2,
                           -328.0 / 16384.0 * kStandardGravity_mps2, kStandardGravity_mps2},
};

}  // namespace compassd
