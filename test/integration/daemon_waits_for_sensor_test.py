"""The packaged config on a device whose sensor is not there yet.

The Debian package's /etc/compassd/compassd.toml selects [sensor] source =
"iio" with auto-detection (magnetometer = "", accelerometer = ""). At boot
the driver may load after compassd starts, or the sensor may be unplugged:
the daemon must then start anyway, tell systemd READY=1 (a unit that waits
for the sensor fails its start timeout and is restarted in a loop), say in a
log line and in STATUS= what it waits for, publish the heading as invalid,
keep petting the watchdog, and pick the sensor up by itself once it appears.

The IIO devices are a sysfs-like tree in a temporary directory ([sensor.iio]
sysfs_root), written the way the kernel lays it out (iio:deviceN/name,
in_magn_{x,y,z}_raw, in_magn_scale, in_accel_*): the daemon's real IIO
scanner and polled reader read it. Python 3 standard library only."""

import os
import time
import unittest

import daemon_testlib as t

WATCHDOG_USEC = 2000000


def ready_messages(notify, timeout=5.0):
    """The READY=1 datagrams, once at least one arrived (the daemon logs
    right after sending; the socket's thread may not have read it yet)."""
    deadline = time.monotonic() + timeout
    while True:
        ready = [m for _, m in list(notify.messages) if "READY=1" in m.split("\n")]
        if ready or time.monotonic() > deadline:
            return ready
        time.sleep(0.05)


def add_iio_device(sysfs, index, name, kind, raw, scale):
    """An IIO device directory as the kernel shows it (polled channels)."""
    directory = os.path.join(sysfs, "iio:device%d" % index)
    os.makedirs(directory + ".new")
    files = {"name": name, "in_%s_scale" % kind: scale}
    for axis, value in zip("xyz", raw):
        files["in_%s_%s_raw" % (kind, axis)] = str(value)
    for file_name, value in files.items():
        with open(os.path.join(directory + ".new", file_name), "w") as f:
            f.write(value + "\n")
    os.rename(directory + ".new", directory)  # appears at once, complete


class WaitsForSensorTest(unittest.TestCase):
    def test_starts_ready_without_a_sensor_and_picks_it_up(self):
        with t.tempdir() as d:
            sysfs = os.path.join(d, "sys", "bus", "iio", "devices")
            os.makedirs(sysfs)
            notify = t.NotifySocket(d)
            config = t.write_config(d, """[sensor]
source = "iio"
[sensor.iio]
sysfs_root = "%s"
[sensor.faults]
stuck_after_s = 0.0
retry_initial_ms = 100
retry_max_ms = 500
""" % sysfs)
            daemon = t.Daemon(config, env={"NOTIFY_SOCKET": notify.path,
                                           "WATCHDOG_USEC": str(WATCHDOG_USEC)})
            try:
                warning = daemon.wait_for(r"warning: sensor iio: no IIO magnetometer")
                self.assertIn(sysfs, warning)
                self.assertIn("heading invalid until it opens", warning)
                line = daemon.wait_for(r"ready: waiting for sensor iio: heading invalid until "
                                       r"it appears")
                self.assertIn("every 0.5 s", line)
                ready = ready_messages(notify)
                self.assertEqual(len(ready), 1, notify.messages)
                self.assertIn("STATUS=waiting for sensor iio (heading invalid)", ready[0])
                # The watchdog is petted while it waits (the loop cycles).
                time.sleep(2.5)
                self.assertIsNone(daemon.proc.poll(), daemon.log())
                self.assertGreaterEqual(len(notify.times_of("WATCHDOG=1")), 2, notify.messages)
                self.assertFalse([l for l in daemon.lines if "first sample" in l], daemon.log())

                # The driver loads: a magnetometer (Gauss per count, 0.001 G =
                # 0.1 uT) and an accelerometer (m/s^2 per count), level.
                n = len(daemon.lines)
                add_iio_device(sysfs, 0, "mag3110", "magn", (200, 0, -400), "0.001")
                add_iio_device(sysfs, 1, "lis3dh", "accel", (0, 0, 981), "0.01")
                daemon.wait_for(r"sensor iio re-opened after \d+ failed attempts", start=n,
                                timeout=10)
                daemon.wait_for(r"sensor iio .*\(mag3110\) appeared: first sample processed", start=n)
                opened = [l for l in daemon.lines[n:] if l.endswith("(mag3110) open")]
                self.assertEqual(len(opened), 1, daemon.log())
                # STATUS=running follows the log line from the maintenance
                # thread's next status update: wait for it, do not race it.
                deadline = time.monotonic() + 5.0
                while not notify.times_of("STATUS=running") and time.monotonic() < deadline:
                    time.sleep(0.05)
                self.assertTrue(notify.times_of("STATUS=running"), notify.messages)
                self.assertEqual(len([m for _, m in notify.messages
                                      if "READY=1" in m.split("\n")]), 1, notify.messages)
                self.assertFalse([l for l in daemon.lines if "ready: first sample" in l])
                self.assertEqual(daemon.stop(), 0, daemon.log())
            finally:
                if daemon.proc.poll() is None:
                    daemon.proc.kill()
                    daemon.wait(5)
                notify.close()

    def test_a_sensor_present_at_start_is_ready_on_its_first_sample(self):
        """The usual start is unchanged: READY=1 after the first sample."""
        with t.tempdir() as d:
            sysfs = os.path.join(d, "sys", "bus", "iio", "devices")
            os.makedirs(sysfs)
            add_iio_device(sysfs, 0, "mag3110", "magn", (200, 0, -400), "0.001")
            add_iio_device(sysfs, 1, "lis3dh", "accel", (0, 0, 981), "0.01")
            notify = t.NotifySocket(d)
            config = t.write_config(d, '[sensor]\nsource = "iio"\n[sensor.iio]\n'
                                       'sysfs_root = "%s"\n[sensor.faults]\n'
                                       'stuck_after_s = 0.0\n' % sysfs)
            daemon = t.Daemon(config, env={"NOTIFY_SOCKET": notify.path})
            try:
                daemon.wait_for(r"ready: first sample processed")
                ready = ready_messages(notify)
                self.assertEqual(len(ready), 1, notify.messages)
                self.assertIn("STATUS=running", ready[0])
                self.assertFalse([l for l in daemon.lines if "waiting for sensor" in l])
                self.assertEqual(daemon.stop(), 0, daemon.log())
            finally:
                if daemon.proc.poll() is None:
                    daemon.proc.kill()
                    daemon.wait(5)
                notify.close()


if __name__ == "__main__":
    unittest.main(verbosity=2)
