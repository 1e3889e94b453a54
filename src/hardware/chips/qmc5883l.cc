// compassd chip driver: QST QMC5883L 3-axis magnetometer (the chip on most
// "GY-271 HMC5883L" boards sold today).
//
// Datasheet facts used (QST QMC5883L Rev. C):
//   address         0x0d (fixed)
//   identification  chip ID 0x0d = 0xff
//   data 0x00–0x05  X LSB, X MSB, Y LSB, Y MSB, Z LSB, Z MSB: little-endian
//                   16-bit two's complement; the address pointer
//                   auto-increments: one I²C block read of 6 bytes.
//   status    0x06  bit0 DRDY (new data), bit1 OVL (an axis beyond the range:
//                   sample rejected), bit2 DOR (data skipped: counted)
//   control 1 0x09  OSR[7:6] (00 = 512), RNG[5:4] (00 = ±2 G 12000 LSB/G,
//                   01 = ±8 G 3000 LSB/G), ODR[3:2] (10, 50, 100, 200 Hz =
//                   codes 0..3), MODE[1:0] (01 = continuous)
//   control 2 0x0a  bit0 INT_ENB (0 = DRDY pin enabled), bit6 ROL_PNT, bit7 SOFT_RST
//   SET/RESET 0x0b  period register; the datasheet recommends 0x01
// compassd writes 0x0b = 0x01, 0x0a = 0x00, 0x09 = RNG << 4 | ODR << 2 | 0x01.
//
// i2c-stub / fake image (probes, DRDY set, sample X = 600, Y = −300, Z = 1200
// counts = (20, −10, 40) µT at the default ±8 G):
//   0x0d=0xff 0x06=0x01
//   0x00=0x58 0x01=0x02  0x02=0xd4 0x03=0xfe  0x04=0xb0 0x05=0x04
#include "hardware/chip_spec.h"

namespace compassd {
namespace {

constexpr ChipRange kRanges[] = {
    {200.0, 0, kMicroteslaPerGauss / 12000.0, 32767},
    {800.0, 1, kMicroteslaPerGauss / 3000.0, 32767},
};
constexpr ChipRate kRates[] = {{10.0, 0}, {50.0, 1}, {100.0, 2}, {200.0, 3}};

void Configure(const ChipRange& range, const ChipRate& rate, ConfigWrites* writes) {
  writes->Add(0x0b, 0x01);  // SET/RESET period, as recommended
  writes->Add(0x0a, 0x00);  // DRDY pin enabled, no pointer roll-over
  writes->Add(0x09, static_cast<uint8_t>((range.code << 4) | (rate.code << 2) | 0x01));
}

constexpr RegisterWrite kStubImage[] = {
    {0x0d, 0xff}, {0x06, 0x01}, {0x00, 0x58}, {0x01, 0x02},
    {0x02, 0xd4}, {0x03, 0xfe}, {0x04, 0xb0}, {0x05, 0x04},
};

}  // namespace

extern const ChipSpec kQmc5883lSpec = {
    .name = "qmc5883l",
    .part = "QMC5883L",
    .kind = SensorKind::kMagnetometer,
    .default_address = 0x0d,
    .addresses = "0x0d (fixed)",
    .id_register = 0x0d,
    .id_length = 1,
    .id_bytes = {0xff, 0, 0, 0},
    .id_text = "chip ID",
    .ranges = kRanges,
    .default_range = 1,
    .rates = kRates,
    .default_rate = 1,
    .configure = Configure,
    .has_status = true,
    .status_register = 0x06,
    .ready_mask = 0x01,
    .overflow_mask = 0x02,
    .overrun_mask = 0x04,
    .data_register = 0x00,
    .stub_image = kStubImage,
    .expected_sample_SI = {600.0 * 100.0 / 3000.0, -300.0 * 100.0 / 3000.0, 1200.0 * 100.0 / 3000.0},
};

}  // namespace compassd
