"""compassd as a process: command line, config errors, calibrate → SIGTERM →
restart with the saved calibration, SIGHUP reload (good and bad), a bad
state file at start-up. Starts the real binary."""

import os
import re
import shutil
import signal
import subprocess
import time
import unittest

import daemon_testlib as t

# A BROAD recording (real phone, known offset), replayed as fast as possible.
RECORDING = os.path.join(t.BROAD, "21_undisturbed_fast_combined.csv")
TRUE_OFFSET = (151.334, -86.959, 231.622)


class CommandLineTest(unittest.TestCase):
    def test_version_and_help(self):
        rc, out, _ = t.run(["--version"])
        self.assertEqual(rc, 0)
        self.assertRegex(out, r"^compassd \d+\.\d+\.\d+")
        rc, out, _ = t.run(["--help"])
        self.assertEqual(rc, 0)
        for option in ("--config", "--check-config", "--foreground", "--watch", "--version"):
            self.assertIn(option, out)

    def test_unknown_option_is_a_usage_error(self):
        rc, _, err = t.run(["--frobnicate"])
        self.assertEqual(rc, 2)
        self.assertIn('unknown option "--frobnicate"', err)
        rc, _, err = t.run(["--config"])
        self.assertEqual(rc, 2)
        self.assertIn("--config needs a FILE", err)

    def test_check_config(self):
        with t.tempdir() as d:
            good = t.write_config(d, "[loop]\nrate_hz = 50.0\n")
            rc, out, _ = t.run(["--check-config", good])
            self.assertEqual(rc, 0)
            self.assertIn("valid", out)

            bad = t.write_config(d, "[loop]\nrate_hz = 50.0\n[calibration.rls]\n"
                                    "forgetting_factor = 1.5\n", name="bad.toml")
            rc, _, err = t.run(["--check-config", bad])
            self.assertEqual(rc, 1)
            self.assertIn(bad + ":4:", err, "names FILE:LINE")
            self.assertIn("forgetting_factor", err)

            syntax = t.write_config(d, "[loop\nrate_hz = 5\n", name="syntax.toml")
            rc, _, err = t.run(["--check-config", syntax])
            self.assertEqual(rc, 1)
            self.assertIn(syntax + ":1", err)

            rc, _, err = t.run(["--check-config", os.path.join(d, "missing.toml")])
            self.assertEqual(rc, 1)
            self.assertIn("missing.toml", err)

    def test_bad_config_stops_the_daemon_with_the_errors(self):
        with t.tempdir() as d:
            bad = t.write_config(d, "[sensor]\nsource = \"gyroscope\"\n")
            daemon = t.Daemon(bad)
            rc = daemon.wait(10)
            self.assertEqual(rc, 1)
            log = daemon.log()
            self.assertIn("cannot start", log)
            self.assertIn(bad + ":2:", log)
            self.assertIn("--check-config", log, "says how to check it")

    def test_sensor_missing_at_start_is_retried_then_calibration_restored(self):
        with t.tempdir() as d:
            recording = os.path.join(d, "rec.csv")
            shutil.copy(RECORDING, recording)
            cfg = t.write_config(d, '[sensor]\nsource = "replay"\n[sensor.replay]\n'
                                    'file = "%s"\npace = "fast"\n' % recording)
            self.assertEqual(t.Daemon(cfg).wait(60), 0)  # calibrate, save
            os.rename(recording, recording + ".away")
            cfg = t.write_config(d, '[sensor]\nsource = "replay"\n[sensor.replay]\n'
                                    'file = "%s"\npace = "recorded"\n'
                                    '[sensor.faults]\nretry_initial_ms = 50\n'
                                    'retry_max_ms = 200\n' % recording, name="recorded.toml")
            daemon = t.Daemon(cfg)
            # The device is missing: a warning naming it, retried in the background,
            # and the saved calibration neither applied nor moved aside yet.
            line = daemon.wait_for(r"rec\.csv.*retrying in the background", timeout=10)
            time.sleep(0.5)
            self.assertIsNone(daemon.proc.poll())
            self.assertNotIn("ignoring saved calibration", daemon.log())
            self.assertTrue(os.path.exists(os.path.join(d, "calibration.state")))
            # It appears: opened, the calibration restored, headings calibrated.
            os.rename(recording + ".away", recording)
            daemon.wait_for(r"sensor replay .*rec\.csv.* open", timeout=10)
            daemon.wait_for(r"restored calibration from")
            line = daemon.wait_for(r"first heading")
            self.assertIn("calibration calibrated", line)
            self.assertEqual(daemon.stop(), 0)


class RestartTest(unittest.TestCase):
    def test_calibrate_stop_restart_first_heading_is_calibrated(self):
        with t.tempdir() as d:
            state = os.path.join(d, "calibration.state")
            # 1. Calibrate: replay the whole recording fast; the end of the
            #    stream saves and exits 0.
            cfg = t.write_config(d, '[sensor]\nsource = "replay"\n[sensor.replay]\n'
                                    'file = "%s"\npace = "fast"\n' % RECORDING)
            first = t.Daemon(cfg)
            self.assertEqual(first.wait(60), 0, first.log())
            self.assertIn("no saved calibration", first.log())
            saved = t.parse_state_file(t.read_text(state))
            self.assertEqual(saved["state"], "calibrated", saved)
            offset = [float(x) for x in saved["offset_uT"].split()]
            for got, want in zip(offset, TRUE_OFFSET):
                self.assertAlmostEqual(got, want, delta=3.0)

            # 2. Restart at recorded pace: the saved calibration is applied
            #    before the first heading; SIGTERM saves and exits 0.
            cfg = t.write_config(d, '[sensor]\nsource = "replay"\n[sensor.replay]\n'
                                    'file = "%s"\npace = "recorded"\n' % RECORDING)
            second = t.Daemon(cfg)
            second.wait_for(r"restored calibration from " + re.escape(state))
            line = second.wait_for(r"first heading")
            self.assertIn("calibration calibrated", line)
            self.assertIn("restored from the state file", line)
            m = re.search(r"offset \(([-\d.]+), ([-\d.]+), ([-\d.]+)\)", line)
            for got, want in zip(m.groups(), offset):
                self.assertAlmostEqual(float(got), want, delta=0.01,
                                       msg="the first heading uses the saved offset")
            before = os.stat(state).st_mtime_ns
            time.sleep(0.5)
            second.signal(signal.SIGTERM)
            self.assertEqual(second.wait(15), 0, second.log())
            self.assertIn("received Terminated", second.log())
            self.assertIn("saved calibration to " + state, second.log())
            self.assertGreater(os.stat(state).st_mtime_ns, before)
            t.parse_state_file(t.read_text(state))
            self.assertFalse(os.path.exists(state + ".tmp"))

    def test_bad_state_file_is_moved_aside_and_a_fresh_start(self):
        with t.tempdir() as d:
            state = os.path.join(d, "calibration.state")
            with open(state, "w") as f:
                f.write("format_version = 1\noffset_uT = 1 2 3\n")  # torn
            daemon = t.Daemon(t.write_config(d, ""))
            line = daemon.wait_for(r"ignoring saved calibration")
            self.assertIn(state, line)
            self.assertIn("corrupt", line)
            self.assertIn(state + ".bad", line)
            daemon.wait_for(r"first heading")
            self.assertEqual(daemon.stop(), 0)
            self.assertTrue(os.path.exists(state + ".bad"))
            t.parse_state_file(t.read_text(state))  # a fresh, valid file

    def test_foreign_sensor_state_is_not_applied(self):
        with t.tempdir() as d:
            # Calibrate on the replay sensor, then start the sim sensor.
            cfg = t.write_config(d, '[sensor]\nsource = "replay"\n[sensor.replay]\n'
                                    'file = "%s"\npace = "fast"\n' % RECORDING)
            self.assertEqual(t.Daemon(cfg).wait(60), 0)
            daemon = t.Daemon(t.write_config(d, '[sensor]\nsource = "sim"\n', name="sim.toml"))
            line = daemon.wait_for(r"ignoring saved calibration")
            self.assertIn("foreign-sensor", line)
            self.assertIn("different sensor", line)
            line = daemon.wait_for(r"first heading")
            self.assertNotIn("restored", line)
            self.assertEqual(daemon.stop(), 0)


class ReloadTest(unittest.TestCase):
    def test_sighup_good_and_bad(self):
        with t.tempdir() as d:
            cfg = t.write_config(d, "[heading]\ndeclination_deg = 0.0\n")
            daemon = t.Daemon(cfg)
            daemon.wait_for(r"ready: first sample")

            # A bad file: logged with its errors, the running config kept.
            n = len(daemon.lines)
            t.write_config(d, "[heading]\ndeclination_deg = 500.0\n")
            daemon.signal(signal.SIGHUP)
            daemon.wait_for(r"reload: .* is invalid; keeping the running configuration", start=n)
            daemon.wait_for(re.escape(cfg) + r":2: .*declination_deg", start=n)
            time.sleep(0.2)
            self.assertIsNone(daemon.proc.poll(), "still running")

            # A good file: the changed key is logged and applied.
            n = len(daemon.lines)
            t.write_config(d, "[heading]\ndeclination_deg = 5.0\n")
            daemon.signal(signal.SIGHUP)
            daemon.wait_for(r"reload: heading\.declination_deg", start=n)
            daemon.wait_for(r"reload: .* applied", start=n)

            # A calibration change rebuilds the calibrator, keeping the estimate.
            n = len(daemon.lines)
            t.write_config(d, "[heading]\ndeclination_deg = 5.0\n"
                              "[calibration.rls]\nforgetting_factor = 0.99\n")
            daemon.signal(signal.SIGHUP)
            daemon.wait_for(r"calibrator rebuilt, keeping the current estimate", start=n)

            # A sensor change reopens the source.
            n = len(daemon.lines)
            t.write_config(d, "[heading]\ndeclination_deg = 5.0\n"
                              "[calibration.rls]\nforgetting_factor = 0.99\n"
                              "[sensor.sim]\nseed = 7\n")
            daemon.signal(signal.SIGHUP)
            daemon.wait_for(r"reload: sensor sim open", start=n)
            daemon.wait_for(r"reload: .* applied", start=n)
            self.assertEqual(daemon.stop(), 0, daemon.log())


# One `compassd --watch` line (see src/daemon/watch_printer.h).
WATCH_LINE = re.compile(
    r"^heading +\d+\.\d\u00b0 \u00b1 \d+\.\d\u00b0 \(true +\d+\.\d\u00b0, declination [-+]\d+\.\d\u00b0 (fixed|WMM)\)  "
    r"turning +[-+]\d+\.\d\u00b0/s  pitch +-?\d+\.\d\u00b0  "
    r"roll +-?\d+\.\d\u00b0  field +\d+\.\d \u00b5T  "
    r"(uncalibrated|converging|calibrated|disturbed)  "
    r"offset \(-?\d+\.\d, -?\d+\.\d, -?\d+\.\d\) \u00b5T  conf [01]\.\d\d(  DISTURBED)?(  BLACKOUT ZONE .*)?$")


def run_watch(config, seconds, **popen_args):
    """Runs `compassd --config CONFIG --watch` for SECONDS, then SIGINT (as
    Ctrl-C would); returns (exit code, stdout lines, stderr)."""
    env = dict(os.environ)
    for name in ("NOTIFY_SOCKET", "WATCHDOG_USEC", "STATE_DIRECTORY", "JOURNAL_STREAM"):
        env.pop(name, None)
    proc = subprocess.Popen([t.BINARY, "--config", config, "--watch"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, encoding="utf-8", env=env,
                            **popen_args)
    try:
        time.sleep(seconds)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=15)
    except BaseException:
        proc.kill()
        proc.communicate()
        raise
    return proc.returncode, out.splitlines(), err


class WatchTest(unittest.TestCase):
    def test_watch_prints_heading_lines_and_ctrl_c_exits_0(self):
        with t.tempdir() as d:
            cfg = t.write_config(d, '[sensor]\nsource = "sim"\n')
            rc, out, err = run_watch(cfg, 2.6)
            self.assertEqual(rc, 0, err)
            self.assertIn("received Interrupt", err)
            self.assertTrue(out, "no --watch lines on stdout; stderr:\n" + err)
            for line in out:
                self.assertRegex(line, WATCH_LINE, "every stdout line is a watch line")
            # About two lines a second (the first at the first heading).
            self.assertGreaterEqual(len(out), 3, out)
            self.assertLessEqual(len(out), 8, out)
            self.assertNotIn("heading ", err.replace("first heading", ""),
                             "watch lines go to stdout only")

    def test_unwritable_state_directory_warns_once_and_runs_on(self):
        with t.tempdir() as d:
            os.chmod(d, 0o755)
            state_dir = os.path.join(d, "state")
            os.mkdir(state_dir, 0o555)
            cfg = t.write_config(d, '[sensor]\nsource = "sim"\n[persistence]\n'
                                    'state_directory = "%s"\n' % state_dir)
            os.chmod(cfg, 0o644)
            # root can write anything: run as nobody, as a newcomer's user would.
            user = {"user": 65534, "group": 65534, "extra_groups": []} if os.geteuid() == 0 else {}
            rc, out, err = run_watch(cfg, 2.0, **user)
            self.assertEqual(rc, 0, err)
            warnings = [l for l in err.splitlines() if ": warning: " in l]
            self.assertEqual(len(warnings), 1, err)
            self.assertIn("state directory " + state_dir + " is not writable", warnings[0])
            self.assertIn("state_directory", warnings[0], "names the fix")
            self.assertTrue(out and all(WATCH_LINE.match(l) for l in out), out)
            self.assertFalse(os.path.exists(os.path.join(state_dir, "calibration.state")))


if __name__ == "__main__":
    unittest.main(verbosity=2)
