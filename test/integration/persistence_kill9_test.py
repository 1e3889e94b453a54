"""kill -9 at random moments, 200 times, while compassd saves: the state
file must always be the old or the new complete file, never torn.

Each round starts the daemon on the sim sensor with the state file of the
previous round, lets it run a random while, then sends SIGTERM (which saves
the calibration: the number of samples changed, so the file changes) and,
after a random delay of 0–30 ms (the whole shutdown path), SIGKILL — the race systemd's stop timeout
runs. Some rounds are killed before, some during, some after the save. The
file is checked with an independent parser (zlib CRC-32)."""

import os
import random
import signal
import subprocess
import time
import unittest

import daemon_testlib as t

ROUNDS = int(os.environ.get("COMPASSD_KILL_ROUNDS", "200"))


class Kill9Test(unittest.TestCase):
    def test_state_file_is_never_torn(self):
        rng = random.Random(20261213)
        with t.tempdir() as d:
            state = os.path.join(d, "calibration.state")
            cfg = t.write_config(d, "[log]\nlevel = \"warning\"\n")
            env = dict(os.environ)
            for k in ("NOTIFY_SOCKET", "WATCHDOG_USEC", "STATE_DIRECTORY"):
                env.pop(k, None)
            previous = None
            outcomes = {"old": 0, "new": 0, "none": 0}
            tmp_left = 0
            start = time.monotonic()
            for round_index in range(ROUNDS):
                round_start_ns = time.time_ns()
                p = subprocess.Popen([t.BINARY, "--config", cfg, "--foreground"],
                                     stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)
                time.sleep(rng.uniform(0.02, 0.12))
                p.send_signal(signal.SIGTERM)
                time.sleep(rng.uniform(0.0, 0.03))
                p.send_signal(signal.SIGKILL)
                p.wait(10)
                err = p.stderr.read().decode()
                p.stderr.close()
                self.assertNotIn("ignoring saved calibration", err,
                                 "round %d: the daemon found a bad file:\n%s" % (round_index, err))
                if (os.path.exists(state + ".tmp") and
                        os.stat(state + ".tmp").st_mtime_ns >= round_start_ns):
                    tmp_left += 1  # killed between creating the temp file and the rename
                if not os.path.exists(state):
                    self.assertIsNone(previous, "round %d: the state file vanished" % round_index)
                    outcomes["none"] += 1
                    continue
                text = t.read_text(state)
                try:
                    t.parse_state_file(text)
                except ValueError as e:
                    self.fail("round %d: torn or corrupt state file (%s):\n%s" % (round_index, e, text))
                if text == previous:
                    outcomes["old"] += 1
                else:
                    outcomes["new"] += 1
                previous = text
            self.assertFalse(os.path.exists(state + ".bad"))
            print("\n%d rounds in %.1f s: old file kept %d, new file %d, none yet %d; "
                  "killed mid-save (temp file left) %d" %
                  (ROUNDS, time.monotonic() - start, outcomes["old"], outcomes["new"],
                   outcomes["none"], tmp_left))
            self.assertGreater(outcomes["new"], 0, "saves happened")
            self.assertGreater(outcomes["old"], 0, "some kills came before the save finished")


if __name__ == "__main__":
    unittest.main(verbosity=2)
