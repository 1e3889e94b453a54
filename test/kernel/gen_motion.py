#!/usr/bin/env python3
"""Host-side motion generator for the compassd VM scenarios: turns a motion
(synthetic, with exact truth, or a replay-format CSV such as the BROAD
recordings) into the register bytes an i2c-stub chip must hold so that a
real kernel driver (or compassd's raw I²C driver) reads that motion.

Physics (device frame: X right, Y forward, Z out of the face; world: X east,
Y north, Z up). Orientation R_world_device = Rz(-heading)·Rx(pitch)·Ry(roll),
so +Y's horizontal projection is `heading` clockwise from magnetic north
whatever the tilt. The Earth's field is B_world = F·(0, cos dip, -sin dip);
the magnetometer reads m_device = R_world_deviceᵀ·B_world + hard_iron_uT,
the accelerometer a_device = R_world_deviceᵀ·(0, 0, g) (+g on the up axis).
The chip sits in the device rotated by a mount matrix M (rows = device axes
in sensor axes, compassd's [frames] convention: v_device = M·v_sensor), so
the chip's registers hold v_sensor = Mᵀ·v_device, in counts of the chip's
datasheet sensitivity, in the chip's register layout and byte order.

Output: one line per step on stdout, read by the scenario's shell loop:
    <phase> <truth_heading_deg> <mag register bytes...> <accel bytes...>
phase is "move" (calibration motion) or "hold:<name>" (the device held
still at one orientation, with ±1 LSB noise so no reading repeats: compassd
rejects identical readings as a stuck sensor). A comment header (#) states
the chips, the offset and the mount matrices for the scenario to log.
"""

import argparse
import csv
import math
import random
import sys


def rot_x(a):
    c, s = math.cos(a), math.sin(a)
    return [[1, 0, 0], [0, c, -s], [0, s, c]]


def rot_y(a):
    c, s = math.cos(a), math.sin(a)
    return [[c, 0, s], [0, 1, 0], [-s, 0, c]]


def rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return [[c, -s, 0], [s, c, 0], [0, 0, 1]]


def matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def transpose(a):
    return [[a[j][i] for j in range(3)] for i in range(3)]


def apply(m, v):
    return [sum(m[i][k] * v[k] for k in range(3)) for i in range(3)]


def be16(v):
    v &= 0xFFFF
    return [v >> 8, v & 0xFF]


def clamp(v, lo, hi):
    return max(lo, min(hi, v))


# ---- chip register layouts (datasheet sensitivities) -----------------------
class Hmc5883l:
    """HMC5883L: data 0x03..0x08 = X, Z, Y big-endian; 12-bit ADC range
    -2048..2047 (the chip writes -4096 on overflow). Gains (LSB/gauss) by
    configuration register B bits 7:5."""
    GAINS = [1370, 1090, 820, 660, 440, 390, 330, 230]

    def __init__(self, gain_index):
        self.lsb_per_uT = self.GAINS[gain_index] / 100.0

    def regs(self, v_uT, noise):
        c = [round(x * self.lsb_per_uT) + noise() for x in v_uT]
        c = [(-4096 if (x < -2048 or x > 2047) else x) for x in c]
        return be16(c[0]) + be16(c[2]) + be16(c[1])


class Mag3110:
    """MAG3110: data 0x01..0x06 = X, Y, Z big-endian, 0.1 µT/LSB, ±1000 µT."""

    def __init__(self, _gain_index=0):
        self.lsb_per_uT = 10.0

    def regs(self, v_uT, noise):
        return sum((be16(clamp(round(x * 10) + noise(), -30000, 30000)) for x in v_uT), [])


class Qmc5883l:
    """QMC5883L: data 0x00..0x05 = X, Y, Z little-endian, 3000 LSB/gauss at
    ±8 G (compassd's default range), 12000 LSB/gauss at ±2 G."""

    def __init__(self, gain_index=1):
        self.lsb_per_uT = (12000.0, 3000.0)[gain_index] / 100.0

    def regs(self, v_uT, noise):
        out = []
        for x in v_uT:
            c = clamp(round(x * self.lsb_per_uT) + noise(), -32768, 32767) & 0xFFFF
            out += [c & 0xFF, c >> 8]
        return out


class Mpu6050:
    """MPU-6050: accelerometer data 0x3b..0x40 = X, Y, Z big-endian,
    16384 LSB/g at ±2 g (the power-on range)."""

    def regs(self, v_mps2, g, noise):
        return sum((be16(clamp(round(x / g * 16384) + noise(), -32768, 32767))
                    for x in v_mps2), [])


class Mxc4005:
    """MXC4005XC: data 0x03..0x08 = X, Y, Z, 12-bit left-aligned big-endian,
    1024 LSB/g at ±2 g (the power-on range)."""

    def regs(self, v_mps2, g, noise):
        out = []
        for x in v_mps2:
            c = clamp(round(x / g * 1024) + noise(), -2048, 2047)
            out += be16(c << 4)
        return out


MAGS = {"hmc5883l": Hmc5883l, "mag3110": Mag3110, "qmc5883l": Qmc5883l}
ACCELS = {"mxc4005": Mxc4005, "mpu6050": Mpu6050}


def parse_matrix(text):
    vals = [float(x) for x in text.replace(";", ",").split(",")]
    if len(vals) != 9:
        raise SystemExit("gen_motion: a mount matrix is 9 numbers, row-major")
    return [vals[0:3], vals[3:6], vals[6:9]]


def synthetic(args):
    """(phase, heading_deg, m_device_uT, a_device_mps2) for a calibration
    motion (three turns while tilting ±35°) and then the holds."""
    f, dip = args.field_uT, math.radians(args.dip_deg)
    b_world = [0.0, f * math.cos(dip), -f * math.sin(dip)]
    offset = args.hard_iron_uT

    def sample(h_deg, pitch_deg, roll_deg):
        r = matmul(rot_z(-math.radians(h_deg)),
                   matmul(rot_x(math.radians(pitch_deg)), rot_y(math.radians(roll_deg))))
        rt = transpose(r)
        m = [x + o for x, o in zip(apply(rt, b_world), offset)]
        a = apply(rt, [0.0, 0.0, args.gravity])
        return m, a

    n = args.steps
    for k in range(n):
        h = (360.0 * args.turns * k / n) % 360.0
        p = 35.0 * math.sin(2 * math.pi * k / 97.0)
        r = 35.0 * math.sin(2 * math.pi * k / 61.0)
        m, a = sample(h, p, r)
        yield "move", h, m, a
    for spec in args.hold:
        name, h, p, r = spec.split(":")
        for _ in range(args.hold_steps):
            m, a = sample(float(h), float(p), float(r))
            yield f"hold:{name}", float(h), m, a


def from_csv(args):
    """Rows of a replay-format CSV (BROAD): device-frame µT and m/s²."""
    with open(args.csv) as f:
        rows = list(csv.DictReader(f))
    for i, row in enumerate(rows[::args.every]):
        m = [float(row[f"mag_{a}_uT"]) for a in "xyz"]
        acc = [float(row[f"accel_{a}_mps2"]) for a in "xyz"]
        h = row.get("truth_heading_deg") or "nan"
        yield "move", float(h), m, acc


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--mag", choices=MAGS, default="hmc5883l")
    ap.add_argument("--mag-gain-index", type=int, default=1,
                    help="HMC5883L gain setting (register B bits 7:5; 1 = 1090 LSB/G, "
                         "the Linux driver's default); QMC5883L 0 = ±2 G, 1 = ±8 G")
    ap.add_argument("--accel", choices=ACCELS, default="mxc4005")
    ap.add_argument("--mag-mount", default="1,0,0,0,1,0,0,0,1",
                    help="compassd [frames] mag_mount_matrix, row-major")
    ap.add_argument("--accel-mount", default="1,0,0,0,1,0,0,0,1")
    ap.add_argument("--csv", help="replay-format CSV instead of the synthetic motion")
    ap.add_argument("--every", type=int, default=10, help="CSV: keep every Nth row")
    ap.add_argument("--steps", type=int, default=360, help="synthetic: motion steps")
    ap.add_argument("--turns", type=float, default=3.0)
    ap.add_argument("--field-uT", type=float, default=48.0)
    ap.add_argument("--dip-deg", type=float, default=65.0)
    ap.add_argument("--gravity", type=float, default=9.81)
    ap.add_argument("--hard-iron-uT", type=lambda s: [float(x) for x in s.split(",")],
                    default=[25.0, -40.0, 15.0])
    ap.add_argument("--hold", action="append", default=[],
                    help="NAME:HEADING:PITCH:ROLL (degrees), held after the motion")
    ap.add_argument("--hold-steps", type=int, default=40)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()

    rng = random.Random(args.seed)
    noise = lambda: rng.randint(-1, 1)  # noqa: E731
    mag = MAGS[args.mag](args.mag_gain_index)
    accel = ACCELS[args.accel]()
    mag_m_t = transpose(parse_matrix(args.mag_mount))
    acc_m_t = transpose(parse_matrix(args.accel_mount))
    print(f"# mag {args.mag} ({mag.lsb_per_uT:g} LSB/uT) accel {args.accel}; "
          f"hard iron {args.hard_iron_uT} uT; field {args.field_uT} uT dip {args.dip_deg}; "
          f"mag mount {args.mag_mount}; accel mount {args.accel_mount}")
    motion = from_csv(args) if args.csv else synthetic(args)
    for phase, h, m_dev, a_dev in motion:
        regs = mag.regs(apply(mag_m_t, m_dev), noise) + \
            accel.regs(apply(acc_m_t, a_dev), args.gravity, noise)
        print(phase, f"{h:.2f}" if not math.isnan(h) else "nan",
              " ".join(f"0x{b:02x}" for b in regs))
    return 0


if __name__ == "__main__":
    sys.exit(main())
