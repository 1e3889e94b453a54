#!/usr/bin/env python3
"""Footprint of the real compassd on the sim source at 100 Hz (a benchmark:
numbers are printed, never asserted).

  daemon_footprint.py COMPASSD [--seconds N] [--mode rls|buffered ...]

For each mode: starts the daemon (sim source, loop 100 Hz, LCM memq://, a
temporary state directory, NOTIFY_SOCKET bound here), skips 2 s of warm-up,
then over N seconds measures
  * CPU: utime+stime of the whole process from /proc/PID/stat, % of one core;
  * RSS: VmRSS and VmHWM from /proc/PID/status at the end;
  * loop jitter p99: the daemon's STATUS= lines (its wake-up lateness
    histogram, per status period), the median and worst of the periods;
  * start to first published heading with a saved calibration: a second
    start on the state file the first run saved, wall time from exec to the
    "first heading" log line (includes exec, dynamic loading and the pipe).
"""

import argparse
import os
import re
import signal
import statistics
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "integration"))
import daemon_testlib as t  # noqa: E402

CLK_TCK = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid):
    with open("/proc/%d/stat" % pid) as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def status_kb(pid, key):
    with open("/proc/%d/status" % pid) as f:
        for line in f:
            if line.startswith(key + ":"):
                return int(line.split()[1])
    return -1


def measure(binary, mode, seconds):
    t.BINARY = binary
    with tempfile.TemporaryDirectory(prefix="compassd-bench-") as d:
        cfg = t.write_config(d, '[sensor]\nsource = "sim"\n[loop]\nrate_hz = 100.0\n'
                                '[calibration]\nmode = "%s"\n[log]\ncpu_cost_interval_s = 5.0\n'
                                '[lcm]\nurl = "memq://"\n' % mode)
        notify = t.NotifySocket(d)
        daemon = t.Daemon(cfg, env={"NOTIFY_SOCKET": notify.path})
        daemon.wait_for("ready")
        time.sleep(2.0)
        pid = daemon.proc.pid
        c0, w0 = cpu_seconds(pid), time.monotonic()
        n0 = len(notify.messages)
        time.sleep(seconds)
        c1, w1 = cpu_seconds(pid), time.monotonic()
        rss, hwm = status_kb(pid, "VmRSS"), status_kb(pid, "VmHWM")
        jitter = [float(m) for _, msg in notify.messages[n0:]
                  for m in re.findall(r"jitter p99 (\d+) us", msg)]
        costs = [line for line in daemon.lines if "cpu cost" in line]
        assert daemon.stop() == 0
        notify.close()
        # Second start on the saved state: time to the first heading.
        starts = []
        for _ in range(5):
            begin = time.monotonic()
            again = t.Daemon(cfg)
            line = again.wait_for("first heading")
            starts.append((time.monotonic() - begin) * 1e3)
            restored = "restored" in line
            again.stop()
        print("mode %-8s CPU %.3f %% of one core over %.0f s" %
              (mode, 100.0 * (c1 - c0) / (w1 - w0), w1 - w0))
        print("              RSS %.1f MB (peak %.1f MB)" % (rss / 1024, hwm / 1024))
        if jitter:
            print("              loop jitter p99 per 1 s period: median %.0f us, worst %.0f us (%d periods)"
                  % (statistics.median(jitter), max(jitter), len(jitter)))
        print("              start to first heading (saved calibration %s): median %.1f ms, max %.1f ms"
              % ("restored" if restored else "NOT restored", statistics.median(starts), max(starts)))
        for line in costs[-1:]:
            print("              " + line.split("info: ", 1)[-1])


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("compassd")
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--mode", action="append")
    args = parser.parse_args()
    for mode in args.mode or ["rls", "buffered"]:
        measure(os.path.abspath(args.compassd), mode, args.seconds)


if __name__ == "__main__":
    main()
