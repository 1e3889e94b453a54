"""An LCM log of a running daemon, replayed: the round trip is exact.

In a fresh network namespace (loopback + multicast route):
  1. the real lcm-logger (Debian's liblcm-bin) records every channel while
     the real daemon runs on its simulated sensor, started WITHOUT a state
     file, raw_t enabled, every heading published; after SECONDS the daemon
     gets SIGTERM (exit 0), then the logger SIGINT;
  2. the log lost no raw sample: raw_t.sequence runs 0, 1, 2, ... without a
     gap, and there is a raw_t for every heading_t of the run;
  3. compass-replay reads the log (its raw_t channel, the same config) from
     the same start (no state) and writes one row per raw sample: at every
     heading_t of the live run the replayed heading equals the published one
     within the CSV's rounding (3 decimals), at every calibration_t the
     replayed offset equals the published one within its rounding (4
     decimals);
  4. the daemon itself replays the log ([sensor] source = "replay", pace
     "fast", file = the log) and ends with the same offset as compass-replay;
  5. compass-report renders the log (when given): the figures and the
     summary exist and the summary's final offset is the live run's.
Bad logs (truncated, wrong fingerprint, no such channel) are the unit tests'
job (test/io/lcm_log_reader_test.cc); here compass-replay's message for a
truncated copy of the real log is checked once (file and event named).

usage: lcm_log_roundtrip_test.py COMPASSD COMPASS_REPLAY [COMPASS_REPORT]
"""

import csv
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

import compassd_lcm_testing as t

URL = t.DEFAULT_URL
SECONDS = 25.0
RATE_HZ = 100.0
HEADING_ROUNDING_DEG = 0.0005 + 1e-9   # compass-replay writes headings with 3 decimals
OFFSET_ROUNDING_UT = 0.00005 + 1e-9    # and offsets with 4
RECENT_SAMPLES = 50                    # 0.5 s at 100 Hz


def lcm_logger():
    # Debian's /usr/bin/lcm-logger (liblcm-bin), not a pip shim earlier on PATH.
    for candidate in ("/usr/bin/lcm-logger", shutil.which("lcm-logger")):
        if candidate and os.access(candidate, os.X_OK):
            return candidate
    t.fail("lcm-logger not found (Debian: apt-get install liblcm-bin)")


def realtime_priority():
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))
    except OSError:
        os.nice(-10)


def write_config(directory, source_lines):
    path = os.path.join(directory, "compassd-%d.toml" % len(os.listdir(directory)))
    state = os.path.join(directory, "state-%d" % len(os.listdir(directory)))
    os.makedirs(state)
    with open(path, "w") as f:
        f.write(source_lines + """
[lcm]
url = "%s"
raw_enabled = true
heading_rate_hz = 0.0
calibration_rate_hz = 10.0
status_rate_hz = 2.0
[persistence]
state_directory = "%s"
""" % (URL, state))
    return path, state


def read_log(lcm, types, path):
    raws, headings, calibrations, statuses, recent_sample_times = [], [], [], [], []
    for event in lcm.EventLog(path, "r"):
        if event.channel == "COMPASS_STATUS":
            statuses.append(types.status_t.decode(event.data))
        elif event.channel == "COMPASS_RAW":
            raws.append(types.raw_t.decode(event.data))
        elif event.channel == "COMPASS_HEADING":
            headings.append(types.heading_t.decode(event.data))
        elif event.channel == "COMPASS_CALIBRATION":
            c = types.calibration_t.decode(event.data)
            # The samples received just before it (log order): the loop
            # publishes a sample's raw_t itself and hands its calibration_t
            # to the publisher thread, which sends it a little later.
            recent_sample_times.append([r.utime for r in raws[-RECENT_SAMPLES:]])
            calibrations.append(c)
    return raws, headings, calibrations, statuses, recent_sample_times


def saved_offset(state_directory):
    with open(os.path.join(state_directory, "calibration.state")) as f:
        for line in f:
            if line.startswith("offset_uT"):
                return [float(v) for v in line.split("=", 1)[1].replace(",", " ").split()]
    t.fail("no offset_uT in the state file of " + state_directory)


def wrap180(x):
    return (x + 180.0) % 360.0 - 180.0


def main():
    t.run_in_netns(sys.argv)
    compassd, replay = sys.argv[1:3]
    report = sys.argv[3] if len(sys.argv) > 3 else None
    lcm = t.import_lcm()
    import compassd as types
    with tempfile.TemporaryDirectory(prefix="compassd-lcmlog-") as workdir:
        log = os.path.join(workdir, "run.lcmlog")
        config, state = write_config(workdir, """[sensor]
source = "sim"
[sensor.sim]
seed = 7
rate_hz = %g
""" % RATE_HZ)
        t.check(not os.listdir(state), "the daemon starts without a state file")
        # Debian's lcm-logger (LCM 1.3.1) keeps LCM's default subscription
        # queue of 30 messages: when its main thread does not run for
        # 30 / 200 messages per second = 150 ms, LCM drops what arrives (seen
        # on a 2-core host running builds, load 12: 4, 11 and 5 of ~2400
        # samples, with 0 failed sends in the daemon). The recorder gets a
        # real-time priority so that the test checks compassd, not the host's
        # scheduler.
        logger_url = URL + "&recv_buf_size=4194304"
        logger = subprocess.Popen([lcm_logger(), "-q", "-f", "--lcm-url=" + logger_url, log],
                                  preexec_fn=realtime_priority)
        time.sleep(1.0)  # the logger subscribes before the first message
        daemon = subprocess.Popen([compassd, "--config", config, "--foreground"])
        try:
            time.sleep(SECONDS)
            daemon.send_signal(signal.SIGTERM)
            t.check(daemon.wait(timeout=15) == 0, "live run: SIGTERM -> compassd exits 0")
            time.sleep(1.0)  # the last datagrams reach the logger
        finally:
            if daemon.poll() is None:
                daemon.kill()
            logger.send_signal(signal.SIGINT)
            logger.wait(timeout=10)

        # (2) Nothing lost.
        raws, headings, calibrations, statuses, recent = read_log(lcm, types, log)
        send_errors = statuses[-1].publish_errors if statuses else -1
        sequences = [r.sequence for r in raws]
        t.check(len(raws) >= 0.8 * SECONDS * RATE_HZ,
                "live run: the log holds %d raw_t, %d heading_t, %d calibration_t (%.0f s at "
                "%.0f Hz)" % (len(raws), len(headings), len(calibrations), SECONDS, RATE_HZ))
        gaps = [(a, b) for a, b in zip(sequences, sequences[1:]) if b != a + 1]
        t.check(sequences[0] == 0 and not gaps,
                "no raw sample lost: raw_t.sequence runs 0..%d without a gap (first %d, gaps %s; "
                "the daemon counted %d failed sends)" % (sequences[-1], sequences[0], gaps[:5],
                                                         send_errors))
        raw_times = {r.utime for r in raws}
        heading_times = [h.utime for h in headings if h.sensor_ok]
        missing = [u for u in heading_times if u not in raw_times]
        t.check(not missing, "a raw_t for each of the %d headings of the run (missing %d)"
                % (len(heading_times), len(missing)))

        # (3) compass-replay from the same start.
        out = os.path.join(workdir, "replay.csv")
        result = subprocess.run([replay, "--config", config, log, "-o", out],
                                capture_output=True, text=True, timeout=120)
        t.check(result.returncode == 0, "compass-replay reads the log: " + result.stderr.strip())
        with open(out) as f:
            rows = {round(float(r["time_s"]) * 1e6): r for r in csv.DictReader(f)}
        t.check(len(rows) == len(raws), "compass-replay wrote one row per raw sample (%d, %d)"
                % (len(rows), len(raws)))
        worst_heading, compared, valid_mismatch = 0.0, 0, 0
        for h in headings:
            row = rows.get(h.utime)
            if row is None or not h.sensor_ok:
                continue
            replay_valid = row["heading_deg"] != ""
            live_valid = h.quality != types.heading_t.QUALITY_INVALID
            if replay_valid != live_valid:
                valid_mismatch += 1
                continue
            if live_valid:
                worst_heading = max(worst_heading,
                                    abs(wrap180(float(row["heading_deg"]) - h.true_heading_deg)))
                compared += 1
        t.check(compared >= 0.5 * len(headings) and valid_mismatch == 0,
                "%d headings compared, %d disagree on validity" % (compared, valid_mismatch))
        t.check(worst_heading <= HEADING_ROUNDING_DEG,
                "replayed headings equal the live run's: worst difference %.6f deg (rounding "
                "%.4f)" % (worst_heading, HEADING_ROUNDING_DEG))
        # Offsets: at every sample, the live offset is raw - corrected (heading_t
        # carries the corrected field of the raw_t with the same utime; hard
        # iron only); at every calibration_t, the replayed row where as many
        # samples had been accepted (calibration_t.utime is the loop's
        # monotonic clock, not a sample time; the offset moves only with an
        # accepted sample).
        raw_by_time = {r.utime: r for r in raws}
        worst_offset, samples_compared = 0.0, 0
        for h in headings:
            row, raw = rows.get(h.utime), raw_by_time.get(h.utime)
            if row is None or raw is None or not h.sensor_ok:
                continue
            for i, axis in enumerate("xyz"):
                live = raw.mag_device_uT[i] - h.mag_cal_device_uT[i]
                worst_offset = max(worst_offset, abs(float(row["offset_%s_uT" % axis]) - live))
            samples_compared += 1
        t.check(samples_compared == len(heading_times) and worst_offset <= OFFSET_ROUNDING_UT,
                "replayed offsets equal the live run's at all %d samples: worst difference "
                "%.6f uT (rounding %.5f)" % (samples_compared, worst_offset, OFFSET_ROUNDING_UT))
        worst_calibration, states = 0.0, 0
        for c, recent_times in zip(calibrations, recent):
            if c.state == types.calibration_t.STATE_UNCALIBRATED or not recent_times:
                continue
            best = min(max(abs(float(rows[u]["offset_%s_uT" % axis]) - c.offset_uT[i])
                           for i, axis in enumerate("xyz"))
                       for u in recent_times if u in rows)
            worst_calibration = max(worst_calibration, best)
            states += 1
        t.check(states >= 0.5 * len(calibrations) and worst_calibration <= OFFSET_ROUNDING_UT,
                "replayed offsets equal the live calibration_t's (%d of %d, each at one of "
                "the %d samples logged before it): worst difference %.6f uT; final live offset (%.3f, %.3f, "
                "%.3f) uT" % (states, len(calibrations), RECENT_SAMPLES, worst_calibration,
                              *calibrations[-1].offset_uT))
        last_row = rows[max(rows)]
        print("MEASURED round trip: %d raw samples, %d headings worst %.6f deg, %d calibrations "
              "worst %.6f uT, %d samples' offsets worst %.6f uT"
              % (len(raws), compared, worst_heading, states, worst_calibration, samples_compared,
                 worst_offset),
              flush=True)

        # (4) The daemon's replay source reads the log; at the end of the
        # recording it saves its calibration (the state file keeps every
        # digit), which must be compass-replay's final offset.
        config2, state2 = write_config(workdir, """[sensor]
source = "replay"
[sensor.replay]
file = "%s"
pace = "fast"
""" % log)
        daemon = subprocess.run([compassd, "--config", config2, "--foreground"],
                                capture_output=True, text=True, timeout=120)
        t.check(daemon.returncode == 0, "compassd replays the log (source = replay, pace fast) "
                "and exits 0" + ("" if daemon.returncode == 0 else ": " + daemon.stderr))
        saved = saved_offset(state2)
        difference = max(abs(saved[i] - float(last_row["offset_%s_uT" % a]))
                         for i, a in enumerate("xyz"))
        t.check(difference <= OFFSET_ROUNDING_UT,
                "the daemon's replay of the log saves compass-replay's final offset (%.4f, %.4f, "
                "%.4f) uT (difference %.6f uT)" % (*saved, difference))
        live_saved = saved_offset(state)
        t.check(max(abs(a - b) for a, b in zip(saved, live_saved)) < 1e-9,
                "and the live run saved the same offset at SIGTERM (%.6f, %.6f, %.6f) uT"
                % tuple(live_saved))

        # Truncated copy: a clear error naming the file and the event.
        truncated = os.path.join(workdir, "truncated.lcmlog")
        with open(log, "rb") as src, open(truncated, "wb") as dst:
            data = src.read()
            dst.write(data[:len(data) - 7])
        result = subprocess.run([replay, truncated, "-o", os.path.join(workdir, "x.csv")],
                                capture_output=True, text=True, timeout=60)
        t.check(result.returncode == 2 and truncated + ": event " in result.stderr and
                "truncated" in result.stderr and not os.path.exists(os.path.join(workdir, "x.csv")),
                "a truncated log: exit 2, " + result.stderr.strip())

        # (5) compass-report.
        if report:
            outdir = os.path.join(workdir, "report", "nested")
            result = subprocess.run([report, log, "-o", outdir], capture_output=True, text=True,
                                    timeout=120, env=dict(os.environ, COMPASSD_PLOT_CHECK="1"))
            t.check(result.returncode == 0, "compass-report: " + result.stderr.strip())
            t.check(os.path.exists(os.path.join(outdir, "summary.txt")),
                    "compass-report wrote %s" % sorted(os.listdir(outdir)))
            with open(os.path.join(outdir, "summary.txt")) as f:
                summary = dict(line.split(": ", 1) for line in f.read().splitlines()
                               if ": " in line)
            final = [float(v) for v in summary["final_offset_uT"].split()[:3]]
            t.check(max(abs(a - b) for a, b in zip(final, calibrations[-1].offset_uT)) <= 0.0005
                    and summary["raw_samples_lost"].split()[0] == "0"
                    and int(summary["raw_messages"]) == len(raws),
                    "the report's summary: final offset %s uT, %s raw samples, %s lost"
                    % (summary["final_offset_uT"], summary["raw_messages"],
                       summary["raw_samples_lost"].split()[0]))
        # COMPASSD_LCMLOG_KEEP=DIR keeps the recorded log (and its report).
        keep = os.environ.get("COMPASSD_LCMLOG_KEEP")
        if keep:
            os.makedirs(keep, exist_ok=True)
            shutil.copy(log, keep)
            if report:
                shutil.copytree(os.path.join(workdir, "report", "nested"),
                                os.path.join(keep, "report"), dirs_exist_ok=True)


if __name__ == "__main__":
    main()
