"""True north from the World Magnetic Model, at the daemon level.

The real daemon on its simulated sensor, over real LCM UDP multicast in a
fresh network namespace, with [heading] declination_source = "wmm", a place
and a date taken from NOAA's published WMM2025 test values
(test/geomag/data/wmm2025_test_values.csv); a Python client (PyPI lcm +
the lcm-gen types) and compassctl check what it publishes. The simulator
runs 10 times faster than real time ([loop] rate_hz 500, [sensor.sim]
rate_hz 50: one simulated sample per cycle), so the calibration and the
inclination check's 10 s mean come within seconds.

Phase A — 43 N 93 E, 65 km, "2025-01-01" (NOAA: D 0.50, I 64.10,
F 55626.6 nT); the simulated Earth has that field and dip:
  * status_t: declination_deg = NOAA's D (within its printed precision,
    0.005, plus 0.005 of rounding), declination_source = wmm, no blackout;
  * every heading_t: declination_source = wmm, declination_deg = status_t's,
    true_heading_deg = magnetic_heading_deg + declination_deg (1e-6 deg);
  * the inclination check agrees: status_t.inclination_check = AGREES, the
    model's inclination = NOAA's I, the measured dip within the allowed
    error; the calibration converges to the simulator's offset;
  * compassctl status (text, --json) and watch show the declination and its
    source, and the inclination; the daemon's --watch lines show
    "declination +0.5° WMM".
Phase B — the same place, the simulated Earth's dip 76° (the field bent by
11°, its magnitude right): a warning log line "inclination check: ...
contradicts", status_t.inclination_check = CONTRADICTS, compassctl status
says CONTRADICTS THE MODEL, and the calibration is not touched by it (it
still converges to the simulator's offset).
Phase C — 89 N 121 W, 28 km, no [heading] date, and the daemon's clock at
1970-01-01 (libfaketime, CLOCK_REALTIME only: a board without a real-time
clock): the daemon warns that the clock is not set and uses the model's
epoch 2025.0 (NOAA: D -99.77, H 1504 nT): status_t.declination_deg = D,
blackout_zone set in status_t and heading_t (H < 2000 nT), compassctl
status and the --watch lines say BLACKOUT ZONE.

usage: daemon_wmm_test.py COMPASSD COMPASSCTL WMM_TEST_VALUES.csv
"""

import csv
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time

import compassd_lcm_testing as t

URL = t.DEFAULT_URL
SIM_OFFSET_UT = (45.0, -30.0, 80.0)  # config/compassd.toml's [sensor.sim] default
OFFSET_TOLERANCE_UT = 2.0
FAKETIME_LIBRARIES = ["/usr/lib/x86_64-linux-gnu/faketime/libfaketime.so.1",
                      "/usr/lib/aarch64-linux-gnu/faketime/libfaketime.so.1",
                      "/usr/lib/faketime/libfaketime.so.1"]


def noaa_row(path, date, lat, lon):
    with open(path) as f:
        for row in csv.DictReader(f):
            if float(row["date"]) == date and float(row["lat"]) == lat and \
                    float(row["lon"]) == lon:
                return row
    t.fail("no row %s %s %s in %s" % (date, lat, lon, path))


def wrap180(x):
    return (x + 180.0) % 360.0 - 180.0


def write_config(directory, heading, dip_deg, field_uT):
    path = os.path.join(directory, "compassd.toml")
    os.makedirs(os.path.join(directory, "state"), exist_ok=True)
    with open(path, "w") as f:
        f.write("""[loop]
rate_hz = 500.0
[sensor]
source = "sim"
[sensor.sim]
seed = 3
rate_hz = 50.0
earth_field_uT = %.4f
dip_deg = %.4f
magnets_per_minute = 0.0
[heading]
declination_source = "wmm"
%s
[lcm]
url = "%s"
heading_rate_hz = 20.0
calibration_rate_hz = 2.0
status_rate_hz = 4.0
[persistence]
state_directory = "%s"
""" % (field_uT, dip_deg, heading, URL, os.path.join(directory, "state")))
    return path


class Daemon:
    """compassd --foreground --watch; stdout (watch lines) and stderr (log)
    collected in threads."""

    def __init__(self, compassd, config, env=None):
        full_env = dict(os.environ)
        full_env.update(env or {})
        self.out, self.err = [], []
        self.proc = subprocess.Popen([compassd, "--config", config, "--foreground", "--watch"],
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                     env=full_env)
        for stream, lines in ((self.proc.stdout, self.out), (self.proc.stderr, self.err)):
            threading.Thread(target=self._read, args=(stream, lines), daemon=True).start()

    @staticmethod
    def _read(stream, lines):
        for line in stream:
            lines.append(line.rstrip("\n"))

    def stop(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        return self.proc.returncode


def compassctl(binary, *args):
    out = subprocess.run([binary, *args, "--url", URL, "--timeout", "5"],
                         capture_output=True, text=True, timeout=30)
    return out.returncode, out.stdout, out.stderr


def check_declination(collector, types, expected_deg, tolerance_deg, phase):
    t.check(collector.undecodable == 0, "%s: every message decodes" % phase)
    statuses = collector.statuses
    t.check(statuses and all(s.declination_source == types.heading_t.DECLINATION_WMM
                             for s in statuses),
            "%s: %d status_t, all with declination_source wmm" % (phase, len(statuses)))
    d = statuses[-1].declination_deg
    t.check(abs(d - expected_deg) <= tolerance_deg,
            "%s: status_t.declination_deg %.4f = NOAA's %.2f (within %.3f)"
            % (phase, d, expected_deg, tolerance_deg))
    headings = [h for h in collector.headings if h.quality != types.heading_t.QUALITY_INVALID]
    t.check(len(headings) > 20, "%s: %d valid headings" % (phase, len(headings)))
    worst = max(abs(wrap180(h.true_heading_deg - h.magnetic_heading_deg - d)) for h in headings)
    t.check(all(h.declination_source == types.heading_t.DECLINATION_WMM and
                h.declination_deg == d for h in headings) and worst <= 1e-6,
            "%s: every heading_t: source wmm, declination %.4f, true = magnetic + declination "
            "(worst %.2g deg)" % (phase, d, worst))
    return d


def offset_error(collector):
    c = collector.calibrations[-1]
    return math.dist(list(c.offset_uT), SIM_OFFSET_UT), c


def phase_a(lcm, types, compassd, ctl, values, workdir):
    row = noaa_row(values, 2025.0, 43, 93)
    D, I, F = float(row["decl"]), float(row["incl"]), float(row["f"]) / 1000.0
    config = write_config(workdir, 'latitude_deg = 43.0\nlongitude_deg = 93.0\n'
                          'altitude_m = %.1f\ndate = "2025-01-01"' % (1000.0 * float(row["alt"])),
                          I, F)
    lc = lcm.LCM(URL)
    collector = t.Collector(lc, types)
    daemon = Daemon(compassd, config)
    try:
        agrees = lambda: any(s.inclination_check == types.status_t.INCLINATION_AGREES
                             for s in collector.statuses)
        t.check(collector.spin(120, lambda: agrees() or daemon.proc.poll() is not None) and
                agrees(), "phase A: the inclination check agrees (status_t)\n" +
                "\n".join(daemon.err[-20:]))
        d = check_declination(collector, types, D, 0.01, "phase A")
        s = collector.statuses[-1]
        t.check(abs(s.inclination_model_deg - I) <= 0.01 and
                abs(s.inclination_measured_deg - I) <= s.inclination_allowed_deg,
                "phase A: model inclination %.3f = NOAA's %.2f; measured %.2f within %.2f"
                % (s.inclination_model_deg, I, s.inclination_measured_deg,
                   s.inclination_allowed_deg))
        error, c = offset_error(collector)
        t.check(error <= OFFSET_TOLERANCE_UT and c.state == types.calibration_t.STATE_CALIBRATED,
                "phase A: calibrated, offset %.2f uT from the simulator's" % error)
        rc, out, err = compassctl(ctl, "status")
        t.check(rc == 0 and ("declination %+.2f° (wmm)" % d) in out and
                "inclination" in out and "agrees" in out,
                "phase A: compassctl status shows the declination, its source and the "
                "inclination:\n" + out + err)
        rc, out, err = compassctl(ctl, "status", "--json")
        objs = [json.loads(line) for line in out.splitlines()]
        st = [o for o in objs if o.get("type") == "status"]
        t.check(rc == 0 and st and st[-1]["declination_source"] == "wmm" and
                abs(st[-1]["declination_deg"] - d) < 1e-9 and
                st[-1]["inclination_check"] == "agrees",
                "phase A: compassctl status --json: declination_source wmm, inclination agrees")
        rc, out, err = compassctl(ctl, "watch", "--count", "3")
        t.check(rc == 0 and ("declination %+.2f° wmm" % d) in out,
                "phase A: compassctl watch shows the declination and its source:\n" + out + err)
        watch = [line for line in daemon.out if line.startswith("heading ")]
        t.check(watch and all(("declination %+.1f\u00b0 WMM" % d) in line for line in watch),
                "phase A: %d --watch lines, each with the declination and WMM: %s"
                % (len(watch), watch[-1] if watch else ""))
        t.check(not any("contradicts" in line for line in daemon.err),
                "phase A: no inclination warning in the log")
        t.check(daemon.stop() == 0, "phase A: SIGTERM -> exit 0")
    finally:
        daemon.stop()


def phase_b(lcm, types, compassd, ctl, values, workdir):
    row = noaa_row(values, 2025.0, 43, 93)
    I, F = float(row["incl"]), float(row["f"]) / 1000.0
    config = write_config(workdir, 'latitude_deg = 43.0\nlongitude_deg = 93.0\n'
                          'altitude_m = %.1f\ndate = "2025-01-01"' % (1000.0 * float(row["alt"])),
                          I + 12.0, F)
    lc = lcm.LCM(URL)
    collector = t.Collector(lc, types)
    daemon = Daemon(compassd, config)
    try:
        contradicts = lambda: any(s.inclination_check == types.status_t.INCLINATION_CONTRADICTS
                                  for s in collector.statuses)
        t.check(collector.spin(120, lambda: contradicts() or daemon.proc.poll() is not None) and
                contradicts(), "phase B: the inclination check contradicts the model (status_t)"
                "\n" + "\n".join(daemon.err[-20:]))
        warning = [line for line in daemon.err if "inclination check" in line and
                   "contradicts the World Magnetic Model" in line]
        t.check(len(warning) == 1, "phase B: one warning in the log: %s" % warning)
        rc, out, err = compassctl(ctl, "status")
        t.check("CONTRADICTS THE MODEL" in out, "phase B: compassctl status says so:\n" + out)
        collector.spin(3)
        error, c = offset_error(collector)
        t.check(error <= OFFSET_TOLERANCE_UT and c.state == types.calibration_t.STATE_CALIBRATED,
                "phase B: the calibration is not touched: calibrated, offset %.2f uT from the "
                "simulator's" % error)
        t.check(daemon.stop() == 0, "phase B: SIGTERM -> exit 0")
    finally:
        daemon.stop()


def phase_c(lcm, types, compassd, ctl, values, workdir):
    library = next((p for p in FAKETIME_LIBRARIES if os.path.exists(p)), None)
    if library is None:
        t.fail("libfaketime not found (Debian: faketime; .ci/install-deps installs it)")
    row = noaa_row(values, 2025.0, 89, -121)
    D, H = float(row["decl"]), float(row["h"])
    t.check(H < 2000.0, "phase C: NOAA's H here is %.0f nT (blackout zone)" % H)
    config = write_config(workdir, 'latitude_deg = 89.0\nlongitude_deg = -121.0\n'
                          'altitude_m = %.1f' % (1000.0 * float(row["alt"])),
                          float(row["incl"]), float(row["f"]) / 1000.0)
    lc = lcm.LCM(URL)
    collector = t.Collector(lc, types)
    # The clock moved back by whole days to 1970-01-01 (a relative offset:
    # libfaketime 0.9.10's absolute "@1970-..." start stalled the realtime
    # loop's clock_nanosleep here); CLOCK_MONOTONIC is left alone.
    days = int(time.time() // 86400)
    # Under the ASan build (.ci/test) the preloaded libfaketime comes before
    # ASan's runtime, which ASan refuses by default; its interceptors still
    # work with a library in front that only wraps the clock functions.
    asan_options = os.environ.get("ASAN_OPTIONS", "")
    asan_options = (asan_options + ":" if asan_options else "") + "verify_asan_link_order=0"
    daemon = Daemon(compassd, config, env={
        "LD_PRELOAD": library, "FAKETIME": "-%dd" % days, "FAKETIME_DONT_FAKE_MONOTONIC": "1",
        "ASAN_OPTIONS": asan_options})
    try:
        t.check(collector.spin(30, lambda: len(collector.statuses) >= 3 and
                               len(collector.headings) > 30),
                "phase C: the daemon runs with its clock at 1970\n" + "\n".join(daemon.err[-20:]))
        clock = [line for line in daemon.err if "the system clock says 1970" in line]
        t.check(len(clock) == 1 and "epoch" in clock[0],
                "phase C: one warning: the clock is not set, the model's epoch is used: %s"
                % clock)
        check_declination(collector, types, D, 0.01, "phase C (1970 clock -> epoch 2025.0)")
        t.check(all(s.blackout_zone for s in collector.statuses) and
                all(h.blackout_zone for h in collector.headings),
                "phase C: blackout_zone in every status_t and heading_t")
        rc, out, err = compassctl(ctl, "status")
        t.check("BLACKOUT ZONE" in out, "phase C: compassctl status says BLACKOUT ZONE:\n" + out)
        watch = [line for line in daemon.out if line.startswith("heading ")]
        t.check(watch and all("BLACKOUT ZONE" in line for line in watch),
                "phase C: every --watch line says BLACKOUT ZONE (%d lines)" % len(watch))
        t.check(daemon.stop() == 0, "phase C: SIGTERM -> exit 0")
    finally:
        daemon.stop()


def main():
    t.run_in_netns(sys.argv)
    compassd, ctl, values = sys.argv[1:4]
    lcm = t.import_lcm()
    import compassd as types
    for phase in (phase_a, phase_b, phase_c):
        with tempfile.TemporaryDirectory(prefix="compassd-wmm-") as workdir:
            phase(lcm, types, compassd, ctl, values, workdir)


if __name__ == "__main__":
    main()
