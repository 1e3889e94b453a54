"""compassd over real LCM UDP multicast, checked against a recording's truth.

In a fresh network namespace (loopback + multicast route) the real daemon
replays a BROAD recording (known hard-iron offset, motion-capture heading)
and a Python client (PyPI lcm + the lcm-gen types) checks what it publishes:

Phase A — pace "fast", the whole recording, per-sample headings (the
heading filter off), then the daemon exits 0:
  * the last calibration_t offset is within OFFSET_TOLERANCE_UT of the true
    offset, state calibrated;
  * every calibrated heading (all orientations of the rotation) equals the
    heading computed from the same raw sample with the true offset
    (IDEAL_P95_DEG);
  * on the final still segment, heading_t's magnetic heading matches the
    motion-capture truth once the constant optical-north difference is
    removed: single samples within the data's own noise, 2 s means within
    HEADING_WINDOW_DEG.
Phase B — pace "recorded", looping, for the command line and the commands:
  * compassctl status (exit 0, healthy), status --json, watch --json;
  * garbage on the command channel is ignored and counted (status_t), the
    daemon keeps running;
  * compassctl reset is acknowledged and restarts the calibration
    (accepted_samples falls); compassctl save is acknowledged and writes the
    state file;
  * the sample-to-publish latency (status_t.publish_latency_p99_us) is
    printed (measured, not asserted: performance is reported, not tested).
  * SIGTERM: exit 0.

usage: lcm_daemon_replay_test.py COMPASSD COMPASSCTL RECORDING.csv
"""

import csv
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time

import compassd_lcm_testing as t

OFFSET_TOLERANCE_UT = 2.0
# Daemon vs the true-offset heading, any orientation. The estimate is still
# settling while the device turns (an offset error of 1 uT on this
# recording's ~20 uT horizontal field is ~3 deg); a frame/sign convention
# error would be tens of degrees.
IDEAL_P95_DEG = 4.0
IDEAL_MEDIAN_DEG = 2.0
HEADING_P95_DEG = 7.0      # single samples vs truth (data noise: 5.2 with the true offset)
HEADING_MAX_DEG = 12.0     # (data noise: 9.7)
HEADING_WINDOW_DEG = 2.5   # 2 s means vs truth (data: 0.64 with the true offset; seen 1.6)
URL = t.DEFAULT_URL


def write_config(directory, recording, pace, loop, rates, heading_filter=True):
    path = os.path.join(directory, "compassd.toml")
    with open(path, "w") as f:
        f.write("""[heading.filter]
enabled = %s
[sensor]
source = "replay"
[sensor.replay]
file = "%s"
pace = "%s"
loop = %s
[lcm]
url = "%s"
heading_rate_hz = %g
calibration_rate_hz = %g
status_rate_hz = %g
[persistence]
state_directory = "%s"
""" % ("true" if heading_filter else "false", recording, pace, "true" if loop else "false",
       URL, rates[0], rates[1], rates[2], os.path.join(directory, "state")))
    os.makedirs(os.path.join(directory, "state"), exist_ok=True)
    return path


def read_truth(recording):
    truth = {}
    with open(recording) as f:
        for row in csv.DictReader(f):
            utime = round(float(row["time_s"]) * 1e6)
            truth[utime] = row
    return truth


def wrap180(x):
    return (x + 180.0) % 360.0 - 180.0


def phase_a(lcm, types, compassd, recording, workdir):
    truth = read_truth(recording)
    any_row = next(iter(truth.values()))
    true_offset = [float(any_row["truth_offset_%s_uT" % a]) for a in "xyz"]
    # Per-sample headings (no [heading.filter]): phase A compares each one
    # with the per-sample heading of the true offset, which checks the
    # calibration and the frame conventions; the smoothing has its own tests
    # (test/core/heading_filter_test.cc, test/tools).
    # 5 headings per second of recording: a fast replay publishes them in
    # about a second, and more would only test how many datagrams a busy
    # host's receive buffers hold.
    config = write_config(workdir, recording, "fast", False, (5.0, 50.0, 50.0),
                          heading_filter=False)
    lc = lcm.LCM(URL)
    collector = t.Collector(lc, types)
    daemon = subprocess.Popen([compassd, "--config", config, "--foreground"])
    try:
        collector.spin(180, lambda: daemon.poll() is not None)
        collector.spin(1.0)  # the last datagrams
    finally:
        if daemon.poll() is None:
            daemon.kill()
    t.check(daemon.wait() == 0, "phase A: compassd replays the recording and exits 0")
    t.check(collector.undecodable == 0, "phase A: every message decodes")
    t.check(len(collector.headings) > 500 and collector.calibrations,
            "phase A: %d headings, %d calibrations, %d statuses received"
            % (len(collector.headings), len(collector.calibrations), len(collector.statuses)))

    final = collector.calibrations[-1]
    error = math.dist(list(final.offset_uT), true_offset)
    t.check(error <= OFFSET_TOLERANCE_UT,
            "phase A: offset (%.2f, %.2f, %.2f) uT is %.2f uT from the truth "
            "(%.2f, %.2f, %.2f) (tolerance %.1f)" % (*final.offset_uT, error, *true_offset,
                                                     OFFSET_TOLERANCE_UT))
    t.check(final.state == types.calibration_t.STATE_CALIBRATED,
            "phase A: final calibration state calibrated (got %d)" % final.state)

    # Heading on still rows of the last still segment, once calibrated.
    last_time = max(truth)
    still_start = last_time
    for utime in sorted(truth, reverse=True):
        if truth[utime]["truth_still"] != "1":
            break
        still_start = utime
    diffs = []
    ideal_diffs = []
    for h in collector.headings:
        row = truth.get(h.utime)
        if row is None or h.quality == types.heading_t.QUALITY_INVALID or \
                h.calibration_state != types.calibration_t.STATE_CALIBRATED:
            continue
        if not row["truth_y_up"] or abs(float(row["truth_y_up"])) > 0.8:
            continue
        ideal = ideal_heading(row)
        if ideal is not None:
            ideal_diffs.append(abs(wrap180(h.magnetic_heading_deg - ideal)))
        if h.utime >= still_start + 1000000 and row["truth_heading_deg"]:  # 1 s settling
            diffs.append((h.utime, wrap180(h.magnetic_heading_deg -
                                           float(row["truth_heading_deg"]))))

    # (1) Every orientation of the rotation: the daemon's heading equals the
    # heading computed here from the same raw sample with the TRUE offset
    # (frame convention of the brief, implemented independently below), so a
    # convention error or a wrong offset shows; no constant is removed.
    ideal_diffs.sort()
    t.check(len(ideal_diffs) >= 500, "phase A: %d calibrated headings (all orientations) to "
            "compare with the true-offset heading" % len(ideal_diffs))
    p95 = ideal_diffs[int(0.95 * (len(ideal_diffs) - 1))]
    median = ideal_diffs[len(ideal_diffs) // 2]
    t.check(p95 <= IDEAL_P95_DEG and median <= IDEAL_MEDIAN_DEG,
            "phase A: |heading - heading with the true offset| p95 %.2f deg (<= %.1f), "
            "median %.2f deg (<= %.1f)" % (p95, IDEAL_P95_DEG, median, IDEAL_MEDIAN_DEG))

    # (2) Against the motion-capture truth on the final still segment, after
    # removing the constant optical-north difference. Single samples carry
    # the sensor's noise (the data itself, with the true offset, gives p95
    # 5.2 deg, max 9.7 deg here); 2 s means must agree within HEADING_WINDOW_DEG.
    t.check(len(diffs) >= 100, "phase A: %d valid calibrated headings on the final still "
            "segment (%.1f s to %.1f s)" % (len(diffs), still_start / 1e6, last_time / 1e6))
    mean = circular_mean([d for _, d in diffs])
    residuals = sorted(abs(wrap180(d - mean)) for _, d in diffs)
    p95 = residuals[int(0.95 * (len(residuals) - 1))]
    t.check(p95 <= HEADING_P95_DEG and residuals[-1] <= HEADING_MAX_DEG,
            "phase A: heading vs truth after removing the optical-north difference %.2f deg: "
            "p95 %.2f deg (<= %.1f), max %.2f deg (<= %.1f)"
            % (mean, p95, HEADING_P95_DEG, residuals[-1], HEADING_MAX_DEG))
    windows = {}
    for utime, d in diffs:
        windows.setdefault(utime // 2000000, []).append(d)
    worst = max(abs(wrap180(circular_mean(v) - mean)) for v in windows.values() if len(v) >= 5)
    t.check(worst <= HEADING_WINDOW_DEG, "phase A: 2 s mean heading vs truth within %.2f deg "
            "(<= %.1f)" % (worst, HEADING_WINDOW_DEG))


def circular_mean(angles_deg):
    return math.degrees(math.atan2(sum(math.sin(math.radians(a)) for a in angles_deg),
                                   sum(math.cos(math.radians(a)) for a in angles_deg)))


def ideal_heading(row):
    """Heading of +Y clockwise from magnetic north from the raw sample minus
    the TRUE offset: up = a/|a|; north = horizontal part of the field;
    east = north x up; heading = atan2(Y_h . east, Y_h . north)."""
    m = [float(row["mag_%s_uT" % a]) - float(row["truth_offset_%s_uT" % a]) for a in "xyz"]
    a = [float(row["accel_%s_mps2" % k]) for k in "xyz"]
    norm = math.sqrt(sum(x * x for x in a))
    if norm < 3.0:
        return None
    up = [x / norm for x in a]
    dot = lambda p, q: sum(x * y for x, y in zip(p, q))
    north = [m[i] - dot(m, up) * up[i] for i in range(3)]
    if dot(north, north) < 1.0:
        return None
    east = [north[1] * up[2] - north[2] * up[1], north[2] * up[0] - north[0] * up[2],
            north[0] * up[1] - north[1] * up[0]]
    y_h = [(1.0 if i == 1 else 0.0) - up[1] * up[i] for i in range(3)]
    return math.degrees(math.atan2(dot(y_h, east), dot(y_h, north))) % 360.0


def compassctl(binary, *args):
    out = subprocess.run([binary, *args, "--url", URL, "--timeout", "5"],
                         capture_output=True, text=True, timeout=30)
    return out.returncode, out.stdout, out.stderr


def trimmed_recording(recording, workdir, start_s):
    """The recording from start_s on (a derived temporary file): phase B starts
    in the rotation, so the calibration has accepted samples to reset."""
    path = os.path.join(workdir, "rotation.csv")
    with open(recording) as src, open(path, "w") as dst:
        header = src.readline()
        dst.write(header)
        for line in src:
            if float(line.split(",", 1)[0]) >= start_s:
                dst.write(line)
    return path


def phase_b(lcm, types, compassd, ctl, recording, workdir):
    recording = trimmed_recording(recording, workdir, 50.0)
    config = write_config(workdir, recording, "recorded", True, (0.0, 2.0, 2.0))
    state_dir = os.path.join(workdir, "state")
    lc = lcm.LCM(URL)
    collector = t.Collector(lc, types)
    daemon = subprocess.Popen([compassd, "--config", config, "--foreground"])
    try:
        t.check(collector.spin(15, lambda: len(collector.statuses) >= 2),
                "phase B: status_t arrives from the running daemon")
        rc, out, err = compassctl(ctl, "status")
        t.check(rc == 0 and "healthy" in out,
                "phase B: compassctl status exit 0, healthy:\n%s%s" % (out, err))
        rc, out, err = compassctl(ctl, "status", "--json")
        objs = [json.loads(line) for line in out.splitlines()]
        t.check(rc == 0 and any(o["type"] == "health" and o["healthy"] for o in objs),
                "phase B: compassctl status --json")
        rc, out, err = compassctl(ctl, "watch", "--json", "--count", "20", "--rate", "0")
        objs = [json.loads(line) for line in out.splitlines()]
        t.check(rc == 0 and len(objs) == 20 and any(o["type"] == "heading" for o in objs),
                "phase B: compassctl watch --json --count 20")
        rc, out, err = compassctl(ctl, "watch", "--count", "3")
        t.check(rc == 0 and out.count("\n") == 3, "phase B: compassctl watch (text):\n" + out)

        garbage = t.garbage_commands(types)
        for data in garbage:
            lc.publish("COMPASS_COMMAND", data)
        start = len(collector.statuses)
        t.check(collector.spin(5, lambda: any(s.commands_rejected >= len(garbage)
                                               for s in collector.statuses[start:])),
                "phase B: %d garbage commands ignored and counted in status_t" % len(garbage))
        t.check(daemon.poll() is None, "phase B: the daemon survived the garbage")

        # Let the calibration accumulate, then reset.
        collector.spin(4)
        before = collector.calibrations[-1].accepted_samples
        t.check(before > 0, "phase B: the calibration is learning (%d samples accepted)" % before)
        rc, out, err = compassctl(ctl, "reset")
        t.check(rc == 0 and "acknowledged" in out, "phase B: compassctl reset acknowledged: "
                + out + err)
        mark = len(collector.calibrations)
        t.check(collector.spin(5, lambda: any(c.accepted_samples < before
                                               for c in collector.calibrations[mark:])),
                "phase B: after reset the calibration restarts (accepted_samples < %d)" % before)

        files_before = {f: os.stat(os.path.join(state_dir, f)).st_mtime_ns
                        for f in os.listdir(state_dir)}
        rc, out, err = compassctl(ctl, "save")
        t.check(rc == 0 and "acknowledged" in out, "phase B: compassctl save acknowledged: "
                + out + err)

        def saved():
            for f in os.listdir(state_dir):
                m = os.stat(os.path.join(state_dir, f)).st_mtime_ns
                if files_before.get(f) != m and not f.startswith("."):
                    return True
            return False
        t.check(collector.spin(5, saved), "phase B: save wrote the state file in %s (%s)"
                % (state_dir, os.listdir(state_dir)))
        rc, out, err = compassctl(ctl, "mode", "buffered")
        t.check(rc == 0, "phase B: compassctl mode buffered acknowledged: " + out + err)

        collector.spin(10)
        s = collector.statuses[-1]
        print("MEASURED publish latency (sample queued -> lcm_publish returned), daemon at "
              "%.1f Hz: p99 %.0f us, max %.0f us over %d samples"
              % (s.loop_rate_hz, s.publish_latency_p99_us, s.publish_latency_max_us, s.samples),
              flush=True)
        daemon.send_signal(signal.SIGTERM)
        t.check(daemon.wait(timeout=15) == 0, "phase B: SIGTERM -> exit 0")
    finally:
        if daemon.poll() is None:
            daemon.kill()
            daemon.wait()


def main():
    t.run_in_netns(sys.argv)
    compassd, ctl, recording = sys.argv[1:4]
    if not os.path.exists(recording):
        t.fail("recording %s not found (COMPASSD_SHARED_DIR)" % recording)
    lcm = t.import_lcm()
    import compassd as types
    with tempfile.TemporaryDirectory(prefix="compassd-lcm-") as workdir:
        phase_a(lcm, types, compassd, recording, workdir)
    with tempfile.TemporaryDirectory(prefix="compassd-lcm-") as workdir:
        phase_b(lcm, types, compassd, ctl, recording, workdir)


if __name__ == "__main__":
    main()
