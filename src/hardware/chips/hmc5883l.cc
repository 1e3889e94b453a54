// compassd chip driver: Honeywell HMC5883L 3-axis magnetometer.
//
// Datasheet facts used (Honeywell HMC5883L, Form #900405 Rev E):
//   address         0x1e (fixed)
//   identification  IRA 0x0a = 'H' (0x48), IRB 0x0b = '4' (0x34), IRC 0x0c = '3' (0x33)
//   config A  0x00  MA[6:5] samples averaged (00 = 1), DO[4:2] continuous-mode
//                   rate (ignored in single-measurement mode), MS[1:0] = 00
//                   normal measurement; reset value 0x10
//   config B  0x01  GN[7:5] gain: ±0.88 Ga 1370 LSB/Ga, ±1.3 1090 (default),
//                   ±1.9 820, ±2.5 660, ±4.0 440, ±4.7 390, ±5.6 330, ±8.1 230
//   mode      0x02  MD[1:0] = 01 single measurement: one conversion, then idle;
//                   "output data rates up to 160 Hz" when triggered back to back
//   data 0x03–0x08  X MSB, X LSB, Z MSB, Z LSB, Y MSB, Y LSB (note X Z Y):
//                   big-endian two's complement, −2048..2047; −4096 (0xf000)
//                   marks an overflowed axis. The address pointer
//                   auto-increments: one I²C block read of 6 bytes.
//   status    0x09  bit0 RDY, bit1 LOCK. RDY is set when all six data
//                   registers are written and cleared only when the next
//                   conversion starts writing them — reading does NOT clear
//                   it, so in continuous mode a poll faster than the output
//                   rate would see the same sample again and again.
// Hence compassd runs the HMC5883L in single-measurement mode: MODE = 0x01
// starts a conversion at the end of Initialize() and again after every burst
// (trigger_after_read), so RDY always means a fresh sample and the rate
// follows the loop (up to 160 Hz; data_rate_hz above 160 is refused).
// compassd writes CRA = 0x10 (1 sample, normal), CRB = GN << 5, MODE = 0x01.
//
// i2c-stub / fake image (probes, RDY set, sample X = 218, Y = −109, Z = 436
// counts = (20, −10, 40) µT at the default ±1.3 Ga):
//   0x0a=0x48 0x0b=0x34 0x0c=0x33 0x09=0x01
//   0x03=0x00 0x04=0xda  0x05=0x01 0x06=0xb4  0x07=0xff 0x08=0x93
#include "hardware/chip_spec.h"

namespace compassd {
namespace {

constexpr ChipRange kRanges[] = {
    {88.0, 0, kMicroteslaPerGauss / 1370.0, 2047},  {130.0, 1, kMicroteslaPerGauss / 1090.0, 2047},
    {190.0, 2, kMicroteslaPerGauss / 820.0, 2047},  {250.0, 3, kMicroteslaPerGauss / 660.0, 2047},
    {400.0, 4, kMicroteslaPerGauss / 440.0, 2047},  {470.0, 5, kMicroteslaPerGauss / 390.0, 2047},
    {560.0, 6, kMicroteslaPerGauss / 330.0, 2047},  {810.0, 7, kMicroteslaPerGauss / 230.0, 2047},
};
// Single-measurement mode: one "rate", the fastest back-to-back triggering.
constexpr ChipRate kRates[] = {{160.0, 4}};

void Configure(const ChipRange& range, const ChipRate& rate, ConfigWrites* writes) {
  writes->Add(0x00, static_cast<uint8_t>(rate.code << 2));   // CRA: 1 sample, normal
  writes->Add(0x01, static_cast<uint8_t>(range.code << 5));  // CRB: gain
  writes->Add(0x02, 0x01);                                   // single measurement: start
}

constexpr RegisterWrite kStubImage[] = {
    {0x0a, 0x48}, {0x0b, 0x34}, {0x0c, 0x33}, {0x09, 0x01}, {0x03, 0x00}, {0x04, 0xda},
    {0x05, 0x01}, {0x06, 0xb4}, {0x07, 0xff}, {0x08, 0x93},
};

}  // namespace

extern const ChipSpec kHmc5883lSpec = {
    .name = "hmc5883l",
    .part = "HMC5883L",
    .kind = SensorKind::kMagnetometer,
    .default_address = 0x1e,
    .addresses = "0x1e (fixed)",
    .id_register = 0x0a,
    .id_length = 3,
    .id_bytes = {0x48, 0x34, 0x33, 0},
    .id_text = "'H43'",
    .ranges = kRanges,
    .default_range = 1,
    .rates = kRates,
    .default_rate = 0,
    .configure = Configure,
    .has_status = true,
    .status_register = 0x09,
    .ready_mask = 0x01,
    .data_register = 0x03,
    .axis_offset = {0, 4, 2},
    .byte_order = ByteOrder::kBigEndian,
    .has_overflow_count = true,
    .overflow_count = -4096,
    .trigger_after_read = true,
    .trigger_register = 0x02,
    .trigger_value = 0x01,
    .stub_image = kStubImage,
    .expected_sample_SI = {218.0 * 100.0 / 1090.0, -109.0 * 100.0 / 1090.0, 436.0 * 100.0 / 1090.0},
};

}  // namespace compassd
