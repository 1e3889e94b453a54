"""The soft-iron correction, end to end through the real daemon (issue 10).

In a fresh network namespace the daemon runs the simulated device with a
known soft iron S ([sensor.sim] soft_iron) and the stage on
([calibration.soft_iron] enabled), starting from a state file of format
version 2 (written here the way compassd 0.1 with the stage wrote it:
no mount lines) that holds the offset and the learnt W = S^-1 / cbrt(det):

  1. it restores the file (the log names the soft iron "learnt"), and every
     calibration_t it publishes carries soft_iron_source = SOFT_IRON_LEARNT,
     W in soft_iron_correction, its deviation ||W/cbrt(det W) - I||_F and a
     coverage in [0, 1]; `compassctl status` prints the soft iron line and
     `compassd --watch` the soft-iron part of its line;
  2. on SIGTERM it saves format version 3 with the mount ([frames]) and a W;
  3. restarted with another [frames] mag_mount_matrix, the daemon does not
     apply that file (renamed aside to calibration.state.bad, the log says
     "another mount") and learns from the identity: SOFT_IRON_IDENTITY;
  4. a reload (SIGHUP) that changes the mount starts a fresh calibration.

usage: lcm_daemon_soft_iron_test.py COMPASSD COMPASSCTL
"""

import math
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
import zlib

import compassd_lcm_testing as t

URL = t.DEFAULT_URL
# The device's soft iron S (mag = S field + offset), symmetric, a few percent.
S = [[1.06, 0.03, -0.02], [0.03, 0.95, 0.04], [-0.02, 0.04, 1.0]]
OFFSET = [45.0, -30.0, 80.0]


def inverse3(m):
    a, b, c = m[0]
    d, e, f = m[1]
    g, h, i = m[2]
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    adj = [[e * i - f * h, c * h - b * i, b * f - c * e],
           [f * g - d * i, a * i - c * g, c * d - a * f],
           [d * h - e * g, b * g - a * h, a * e - b * d]]
    return [[adj[r][k] / det for k in range(3)] for r in range(3)], det


def correction():
    w, det_s = inverse3(S)
    scale = (1.0 / det_s) ** (1.0 / 3.0)  # det(S^-1) = 1 / det S
    return [[w[r][k] / scale for k in range(3)] for r in range(3)]


def deviation(w):
    return math.sqrt(sum((w[r][k] - (1.0 if r == k else 0.0)) ** 2
                         for r in range(3) for k in range(3)))


def numbers(values):
    return " ".join("%.17g" % v for v in values)


def version2_state_file(w):
    """A state file as compassd wrote it with format_version 2."""
    covariance = [0.0] * 16
    for k, v in enumerate((0.01, 0.01, 0.01, 1.0)):
        covariance[5 * k] = v
    body = "".join([
        "# compassd calibration state. Written by compassd; edits break the checksum.\n",
        "format_version = 2\n",
        "source = sim\nmag_device = sim\nmag_chip = sim\naccel_device = sim\naccel_chip = sim\n",
        "saved_unix_s = 1797000000.000\nsaved_utc = 2026-12-11T14:40:00Z\n",
        "save_sequence = 3\n",
        "mode = rls\nstate = calibrated\n",
        "offset_uT = %s\n" % numbers(OFFSET),
        "field_uT = 48\n",
        "soft_iron_correction = %s\n" % numbers([w[r][k] for r in range(3) for k in range(3)]),
        "covariance = %s\n" % numbers(covariance),
        "residual_rms_uT = 0.4\nconfidence = 0.9\naccepted_samples = 5000\nrejected_samples = 0\n",
        "soft_iron_coverage = 0.375\n",
    ])
    return body + "crc32 = %08x\n" % zlib.crc32(body.encode())


def write_config(directory, mount="[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]"):
    path = os.path.join(directory, "compassd.toml")
    with open(path, "w") as f:
        f.write("""[sensor]
source = "sim"
[sensor.sim]
soft_iron = %s
hard_iron_offset_uT = %s
magnets_per_minute = 0
[calibration.soft_iron]
enabled = true
[frames]
mag_mount_matrix = %s
[lcm]
url = "%s"
calibration_rate_hz = 10
status_rate_hz = 10
[persistence]
state_directory = "%s"
""" % (str(S), str(OFFSET), mount, URL, os.path.join(directory, "state")))
    return path


def run_daemon(compassd, config, lc, collector, seconds, watch=False, until=None):
    args = [compassd, "--config", config, "--foreground"] + (["--watch"] if watch else [])
    daemon = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        collector.spin(seconds, until)
    finally:
        daemon.send_signal(signal.SIGTERM)
        out, err = daemon.communicate(timeout=20)
    print(err)
    t.check(daemon.returncode == 0, "compassd exits 0 on SIGTERM (rc %d)" % daemon.returncode)
    return out, err


def main():
    t.run_in_netns(sys.argv)
    compassd, compassctl = sys.argv[1:3]
    lcm = t.import_lcm()
    import compassd as types

    w = correction()
    with tempfile.TemporaryDirectory() as workdir:
        state_dir = os.path.join(workdir, "state")
        os.makedirs(state_dir)
        state = os.path.join(state_dir, "calibration.state")
        with open(state, "w") as f:
            f.write(version2_state_file(w))
        config = write_config(workdir)
        lc = lcm.LCM(URL)

        # 1. the version-2 file restores with its learnt W; published, printed.
        collector = t.Collector(lc, types)
        args = [compassd, "--config", config, "--foreground", "--watch"]
        daemon = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            collector.spin(10, lambda: len(collector.calibrations) >= 5)
            status = subprocess.run([compassctl, "status", "--url", URL, "--timeout", "5"],
                                    capture_output=True, text=True)
            collector.spin(1.5)
        finally:
            daemon.send_signal(signal.SIGTERM)
            out, err = daemon.communicate(timeout=20)
        print(err)
        t.check(daemon.returncode == 0, "compassd exits 0 on SIGTERM (rc %d)" % daemon.returncode)
        t.check("restored calibration from %s" % state in err and "soft iron learnt" in err,
                "the format-2 state file restores, with its soft iron (log)")
        first_heading = [l for l in err.splitlines() if "first heading" in l]
        m = re.search(r"offset \(([-\d.]+), ([-\d.]+), ([-\d.]+)\)",
                      first_heading[0] if first_heading else "")
        t.check(m is not None and math.dist([float(g) for g in m.groups()], OFFSET) < 0.5,
                "the first-heading log's offset undoes W (raw - W^-1 corrected): %r"
                % first_heading)
        cals = collector.calibrations
        t.check(len(cals) >= 5, "calibration_t messages arrive (%d)" % len(cals))
        first = cals[0]
        got_w = [list(r) for r in first.soft_iron_correction]
        t.check(first.soft_iron_source == types.calibration_t.SOFT_IRON_LEARNT and
                max(abs(got_w[r][k] - w[r][k]) for r in range(3) for k in range(3)) < 1e-9,
                "the first calibration_t carries the restored W as learnt: %r" % (got_w,))
        t.check(abs(first.soft_iron_deviation - deviation(w)) < 1e-9,
                "soft_iron_deviation = ||W/cbrt(det W) - I||_F (%.6f, expected %.6f)"
                % (first.soft_iron_deviation, deviation(w)))
        t.check(all(0.0 <= c.soft_iron_coverage <= 1.0 for c in cals) and
                all(c.soft_iron_source in (types.calibration_t.SOFT_IRON_LEARNT,
                                           types.calibration_t.SOFT_IRON_IDENTITY) for c in cals),
                "every calibration_t has a coverage in [0, 1] and a learning source")
        t.check(math.dist(first.offset_uT, OFFSET) < 1.0,
                "the restored offset is published (%r)" % (list(first.offset_uT),))
        soft_lines = [l for l in status.stdout.splitlines() if l.startswith("soft iron")]
        t.check(status.returncode == 0 and len(soft_lines) == 1 and
                ("soft iron  learnt" in soft_lines[0] or "soft iron  identity" in soft_lines[0]),
                "compassctl status prints the soft iron line: %r (rc %d, %s)"
                % (soft_lines, status.returncode, status.stderr))
        watch_lines = [l for l in out.splitlines() if l.startswith("heading")]
        t.check(any("soft iron learnt  deviation %.4f" % deviation(w) in l for l in watch_lines),
                "compassd --watch shows the soft iron: %r" % watch_lines[-1:])

        # 2. the shutdown save is format 3, with the mount and a W.
        saved = {}
        for line in open(state).read().splitlines():
            key, _, value = line.partition(" = ")
            saved[key] = value
        t.check(saved.get("format_version") == "3" and
                saved.get("mag_mount_matrix") == "1 0 0 0 1 0 0 0 1" and
                saved.get("use_kernel_mount_matrix") == "true" and
                len(saved.get("soft_iron_correction", "").split()) == 9,
                "the saved file is format 3 with the mount and W: %r" %
                {k: saved.get(k) for k in ("format_version", "mag_mount_matrix",
                                           "soft_iron_correction")})

        # 3. another mount: the file is not applied; the stage starts over.
        rotated = write_config(workdir, "[[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]")
        collector = t.Collector(lc, types)
        daemon = subprocess.Popen([compassd, "--config", rotated, "--foreground"],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        try:
            collector.spin(10, lambda: len(collector.calibrations) >= 3)
            first_cals = list(collector.calibrations)
            # 4. a reload that changes the mount starts a fresh calibration
            #    (the offset and W were in the old device frame).
            write_config(workdir)
            daemon.send_signal(signal.SIGHUP)
            collector.spin(3)
        finally:
            daemon.send_signal(signal.SIGTERM)
            _, err = daemon.communicate(timeout=20)
        print(err)
        t.check(daemon.returncode == 0, "compassd exits 0 on SIGTERM (rc %d)" % daemon.returncode)
        t.check("another mount" in err and os.path.exists(state + ".bad"),
                "a file of another mount is set aside (calibration.state.bad), the log says why")
        t.check(first_cals and
                first_cals[0].soft_iron_source == types.calibration_t.SOFT_IRON_IDENTITY,
                "under the new mount the stage learns from the identity")
        t.check("reload: [frames] magnetometer mount changed" in err and
                "starting a fresh calibration" in err,
                "a reload that changes the mount starts a fresh calibration (log)")


if __name__ == "__main__":
    main()
