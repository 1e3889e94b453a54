"""A bounded soak test of the real daemon: "a daemon that never needs babysitting".

The real compassd runs on the built-in sim sensor, stressed, for a bounded
time, in a fresh network namespace (real LCM over udpm://, loopback +
multicast route; compassd_lcm_testing.run_in_netns) and a private mount
namespace (for the read-only state directory below). systemd's side of
sd_notify is the test's NOTIFY_SOCKET with WATCHDOG_USEC set
(daemon_testlib.NotifySocket), so the daemon pets the watchdog as under a
unit with WatchdogSec.

Stress, for COMPASSD_SOAK_SECONDS (default 60) seconds:
  * the loop and the sim at RATE_HZ (500 Hz), every sample published as a
    heading_t, passing magnets MAGNETS_PER_MINUTE times a minute;
  * one Python LCM subscriber (its own thread) consuming every heading,
    calibration and status message;
  * round after round of: SIGHUP with a good changed config (in turn
    heading.declination_deg, calibration.rls.forgetting_factor (calibrator
    rebuilt), sensor.sim.seed (source reopened), lcm.status_rate_hz (LCM
    publisher and command listener rebuilt)); SIGHUP with a bad config (in
    turn: a value out of range, a valid change next to an invalid value, a
    TOML syntax error, an unknown key); compassctl status, save, reset,
    mode buffered, mode rls; garbage on the command channel
    (compassd_lcm_testing.garbage_commands); every third round a period with
    the state directory on a read-only bind mount (root ignores chmod; EROFS
    is what a read-only root file system gives), then writable again.
Checks:
  * every reload: a good one logs exactly the changed key and "applied" and
    takes effect (declination: true - magnetic heading of the received
    headings; "calibrator rebuilt", "sensor sim open"); a bad one logs "is invalid; keeping the running
    configuration" and FILE:LINE, and nothing of it is applied (the
    declination stays; the next good reload reports only its own change);
  * compassctl status exits 0 "healthy"; save/reset/mode are acknowledged
    and do what they say (log lines; reset: accepted_samples falls; save:
    the state file is rewritten and parses); garbage is counted in
    status_t.commands_rejected and ignored;
  * read-only state directory: the save fails, the daemon warns once per
    episode naming the file and the error; writable again, the next save
    succeeds and the file is valid;
  * sampled from /proc/PID every SAMPLE_PERIOD_S at quiet points: after the
    warm-up VmRSS grows at most RSS_GROWTH_BOUND_KIB, the open fd count and
    the thread count come back to their warm-up values; the process never
    exits (same PID, same start time);
  * WATCHDOG=1 keeps coming, never two further apart than WATCHDOG_USEC;
  * headings keep coming, judged by what the daemon is responsible for
    (below): the daemon's share of every gap between consecutive headings'
    time stamps is at most MAX_DAEMON_GAP_S, and every WINDOW_S window
    carries at least MIN_RATE_FRACTION of the configured rate over the time
    the host let the loop run;
  * status_t: samples keeps increasing (the loop cycles), no "since start"
    counter ever decreases (reloads rebuild the LCM sinks), publish_errors
    stays 0 (loopback); overruns and sensor errors are printed;
  * after the stress, calm (no magnets, a reset): the calibration converges
    again and the saved offset is the sim's within OFFSET_TOLERANCE_UT;
  * at the end SIGTERM exits 0 and leaves a valid state file that a
    restarted daemon restores: its first heading says "restored from the
    state file" with the file's offset.
A summary (duration, RSS, fds, threads, reloads, commands, headings,
overruns) is printed; timing numbers are reported, never asserted.

What the daemon is responsible for. The daemon runs here as the shipped
unit runs it: systemd/compassd.service gives the loop normal scheduling
(SCHED_OTHER, nice 0; realtime priority is an option the unit leaves
commented out), so on a loaded host the kernel may keep its runnable
threads off the CPU for as long as it likes — seen: a 1.1 s gap at a load
of 13-17 on 2 cores, no fault of the daemon. The kernel counts that time
per thread: /proc/PID/task/TID/schedstat's second field is the time the
thread spent runnable, waiting on a run queue. A probe process
(SchedProbe, `--sched-probe`) reads it for every daemon thread every
PROBE_PERIOD_S, with the probe's own wake-up lateness (what the host did to
any normal process at that moment) and the UDP drop count of the test's
subscriber socket (/proc/net/udp). A gap between two headings' time stamps
[a, b] (CLOCK_MONOTONIC, the loop's read time; the probe uses the same
clock) is then split:
  * host share: the run-queue wait, within the probe samples enclosing
    [a, b], of the loop thread — or, when the loop thread was replaced
    inside the gap (a reload or a mode switch stops and restarts it, and the
    control thread's work, the joins of the publisher and the saver, and the
    new loop's first wake-up follow one another), of all the daemon's
    threads together (an upper bound: threads waiting at the same moment
    count twice, in the daemon's favour);
  * daemon share: the rest (the daemon's own work, its pauses by design —
    a reload rebuilding the sensor, calibrator and LCM —, and I/O such as a
    reload waiting for a save's fsync).
A gap in which the subscriber's socket dropped datagrams is one the test
did not receive, not one the daemon did not send; those are counted and
printed (the subscriber asks for a large receive buffer to keep them rare).
Arrival gaps are the test's own scheduling on top and are printed only; the
daemon's sample-to-publish latency is its own status_t.publish_latency_*.
The watchdog is judged by the unit's WatchdogSec= (systemd's criterion).

Longer runs: COMPASSD_SOAK_SECONDS=N overrides the stress duration. CTest's
TIMEOUT for this test fits the default only; run a long soak directly
(as root), e.g.
  COMPASSD_SOAK_SECONDS=900 COMPASSD_SOAK_LOG=/tmp/soak-daemon.log \\
  PYTHONPATH=BUILD/src/lcm/lcmtypes/python:test/lcm/python \\
  python3 test/integration/daemon_soak_test.py BUILD/src/daemon/compassd BUILD/src/lcm/compassctl

usage: daemon_soak_test.py COMPASSD COMPASSCTL
"""

import collections
import ctypes
import math
import os
import re
import signal
import subprocess
import sys
import threading
import time

import compassd_lcm_testing as lt
import daemon_testlib as t

SOAK_SECONDS = float(os.environ.get("COMPASSD_SOAK_SECONDS", "60"))
URL = lt.DEFAULT_URL
# [loop] rate_hz allows up to 1000; 500 Hz is five times the shipped rate and
# still leaves the 2-core CI machine room for the test itself.
RATE_HZ = 500.0
# [sensor.sim] allows up to 60 a minute; each magnet lasts 2 s, so at 30 the
# field is disturbed about half of the time.
MAGNETS_PER_MINUTE = 30.0
TRUE_OFFSET_UT = (45.0, -30.0, 80.0)  # the sim's default hard-iron offset
OFFSET_TOLERANCE_UT = 3.0  # seen 0.1-1 uT in 50 s runs without magnets (noise 0.4 uT)
# The calm end converges (seen 6.1-6.5 s, ~3200 samples, at 500 Hz) within
# CALM_TIMEOUT_S of motion during which the daemon processed at least
# CALM_TIMEOUT_S * RATE_HZ samples: on a host that starves the loop the sim
# moves on while fewer samples are fitted, so both must have been given
# before it counts as a failure; CALM_CAP_S ends the wait regardless.
CALM_TIMEOUT_S = 30.0
CALM_CAP_S = 120.0


def unit_watchdog_usec():
    """WatchdogSec= of the shipped unit (systemd/compassd.service), in µs:
    the daemon is given the deadline systemd gives it."""
    unit = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "systemd",
                        "compassd.service")
    with open(unit) as f:
        m = re.search(r"^WatchdogSec=(\d+)s\s*$", f.read(), re.M)
    if not m:
        raise SystemExit("%s: no WatchdogSec=Ns line" % unit)
    return int(m.group(1)) * 1000000


WATCHDOG_USEC = unit_watchdog_usec()  # 5 s: the daemon pets every 2.5 s
SAMPLE_PERIOD_S = 2.0
WARMUP_S = min(20.0, SOAK_SECONDS / 3)
# VmRSS after the warm-up may grow at most this much. Measured on the 2-core
# VM: VmRSS rises about 500 KiB in the first 20 s (every kind of reload, the
# first buffered calibrator, LCM's buffers, the arenas of rebuilt threads),
# then moved by 16-48 KiB over the rest of 60 s and 300 s runs (4 KiB page
# steps). 512 KiB is ten times the largest drift seen. Leaked LCM handles,
# sockets or threads show in the fd and thread counts at once; heap growth
# shows here once it exceeds the bound: about 2.5 KiB per operation in the
# default run (about 200 operations after the warm-up), about 0.5 KiB per
# operation in a 300 s run (the summary prints the growth per operation).
RSS_GROWTH_BOUND_KIB = 512
# The daemon's share of a heading gap (see the docstring). A reload's
# pause measured on an idle host is milliseconds; 1 s is what a 500 Hz
# consumer would call "the compass stopped".
MAX_DAEMON_GAP_S = 1.0
# Gaps at least this long are recorded and split (others cannot matter).
GAP_RECORD_S = 0.05
PROBE_PERIOD_S = 0.02
# The subscriber's socket receive buffer: 500 headings a second of ~300
# bytes (about 1 KiB of kernel memory each) is ~0.5 MiB a second; 4 MiB
# (the host's net.core.rmem_max caps it) bridges the test's own stalls.
SUBSCRIBER_RCVBUF = 4 << 20
# status_t counters documented as "since start" (src/lcm/types/status_t.lcm):
# no reload may reset them.
SINCE_START_COUNTERS = ("samples", "overruns", "sensor_errors", "rejected_samples",
                        "published_messages", "publish_errors", "commands_accepted",
                        "commands_rejected")
WINDOW_S = 5.0
MIN_RATE_FRACTION = 0.5
COMMAND_TIMEOUT_S = 5
# Caps of the waits for something the daemon does in reply (a reload's
# effect in the headings, garbage counted, a reset seen): conditions polled,
# so a generous cap costs nothing when they come (milliseconds on an idle
# host) and covers a loaded one.
REPLY_TIMEOUT_S = 20.0
# How long the read-only remount (and the umount after it) is retried while
# the daemon's save holds a file open on the state directory (EBUSY). A save
# writes ~1 KiB and fsyncs: milliseconds, seconds on a slow disk.
RO_REMOUNT_TIMEOUT_S = 10.0


# ---- the daemon's config -------------------------------------------------------

def config_text(state_dir, v, overrides=()):
    """The soak config for the values v; `overrides` = [(old, new), ...]
    text replacements (to make a bad file from a good one)."""
    text = """[sensor]
source = "sim"
[sensor.sim]
seed = %d
rate_hz = %.1f
magnets_per_minute = %.1f
[loop]
rate_hz = %.1f
[calibration.rls]
forgetting_factor = %s
[heading]
declination_deg = %.1f
[lcm]
url = "%s"
status_rate_hz = %.1f
calibration_rate_hz = 5.0
[persistence]
state_directory = "%s"
save_interval_s = 1.0
[log]
level = "debug"
""" % (v["seed"], RATE_HZ, v["magnets"], RATE_HZ, v["ff"], v["decl"], URL,
       v["status_rate"], state_dir)
    for old, new in overrides:
        assert old in text, old
        text = text.replace(old, new, 1)
    return text


def line_of(text, fragment):
    for number, line in enumerate(text.split("\n"), 1):
        if fragment in line:
            return number
    raise AssertionError(fragment)


# The good reloads, in turn: (key as the daemon names it, how to change v,
# a log line the change must produce besides "applied").
GOOD_RELOADS = [
    ("heading.declination_deg", lambda v: v.update(decl=20.0 if v["decl"] != 20.0 else -35.0),
     None),
    ("calibration.rls.forgetting_factor",
     lambda v: v.update(ff="0.998" if v["ff"] == "0.999" else "0.999"),
     r"reload: calibrator rebuilt"),
    ("sensor.sim.seed", lambda v: v.update(seed=v["seed"] + 1), r"reload: sensor sim open"),
    ("lcm.status_rate_hz", lambda v: v.update(status_rate=4.0 if v["status_rate"] == 5.0 else 5.0),
     None),
]


def bad_reloads(v):
    """The bad files, in turn: (replacements, the fragment of the line the
    error must name). Each also carries a valid declination change, which
    must not be applied either."""
    decl = "declination_deg = %.1f" % v["decl"]
    other = "declination_deg = %.1f" % (v["decl"] + 45.0)
    return [
        ([(decl, "declination_deg = 500.0")], "declination_deg = 500.0"),
        ([(decl, other), ("forgetting_factor = %s" % v["ff"], "forgetting_factor = 1.5")],
         "forgetting_factor = 1.5"),
        ([(decl, other), ("[loop]", "[loop")], "[loop"),
        ([(decl, other), ("[loop]\n", "[loop]\nrate = 5.0\n")], "rate = 5.0"),
    ]


# ---- the LCM subscriber ---------------------------------------------------------

def wrap180(x):
    return (x + 180.0) % 360.0 - 180.0


class Subscriber(threading.Thread):
    """Consumes every heading, calibration and status message in its own
    thread (select() on the LCM fd, so the GIL is free while idle) and keeps
    aggregates, not the messages, so a long soak does not grow the test."""

    def __init__(self, lcm, types):
        super().__init__(daemon=True)
        self.types = types
        self.lc = lcm.LCM(URL + "&recv_buf_size=%d" % SUBSCRIBER_RCVBUF)
        self.lock = threading.Lock()
        # Every time-stamp gap >= GAP_RECORD_S: (utime before, utime after,
        # arrival before, arrival after), seconds; split by Soak.check_headings.
        self.gaps = collections.deque(maxlen=20000)
        self.headings = 0
        self.invalid_headings = 0
        self.undecodable = 0
        self.per_second = collections.Counter()  # int(arrival monotonic) -> headings
        self.max_utime_gap_s = 0.0
        self.max_utime_gap_at = 0.0
        self.max_arrival_gap_s = 0.0
        self.max_arrival_gap_at = 0.0
        self.last_utime = None
        self.last_arrival = None
        self.gap_check_from = None  # monotonic time from which gaps count
        self.recent = collections.deque(maxlen=4000)  # (arrival, declination or None)
        self.statuses = collections.deque(maxlen=2000)
        self.calibrations = collections.deque(maxlen=2000)
        self.counter_drops = []  # status_t "since start" counters that went down
        self._stopping = False
        for channel, handler in (("COMPASS_HEADING", self._heading),
                                 ("COMPASS_STATUS", self._status),
                                 ("COMPASS_CALIBRATION", self._calibration)):
            self.lc.subscribe(channel, handler).set_queue_capacity(100000)

    def run(self):
        import select
        fd = self.lc.fileno()
        while not self._stopping:
            ready, _, _ = select.select([fd], [], [], 0.1)
            if ready:
                self.lc.handle()

    def stop(self):
        self._stopping = True
        self.join(2)

    def _heading(self, channel, data):
        now = time.monotonic()
        try:
            h = self.types.heading_t.decode(data)
        except ValueError:
            self.undecodable += 1
            return
        with self.lock:
            self.headings += 1
            self.per_second[int(now)] += 1
            declination = None
            if h.quality == self.types.heading_t.QUALITY_INVALID:
                self.invalid_headings += 1
            else:
                declination = wrap180(h.true_heading_deg - h.magnetic_heading_deg)
            self.recent.append((now, declination))
            if self.gap_check_from is not None and now >= self.gap_check_from:
                if self.last_utime is not None:
                    gap = (h.utime - self.last_utime) * 1e-6
                    if gap >= GAP_RECORD_S:
                        self.gaps.append((self.last_utime * 1e-6, h.utime * 1e-6,
                                          self.last_arrival, now))
                    if gap > self.max_utime_gap_s:
                        self.max_utime_gap_s, self.max_utime_gap_at = gap, now
                    gap = now - self.last_arrival
                    if gap > self.max_arrival_gap_s:
                        self.max_arrival_gap_s, self.max_arrival_gap_at = gap, now
                self.last_utime = max(h.utime, self.last_utime or 0)
                self.last_arrival = now

    def _status(self, channel, data):
        try:
            s = self.types.status_t.decode(data)
        except ValueError:
            self.undecodable += 1
            return
        with self.lock:
            if self.statuses:
                previous = self.statuses[-1][1]
                for field in SINCE_START_COUNTERS:
                    if getattr(s, field) < getattr(previous, field):
                        self.counter_drops.append("%s %d -> %d at +%.1f s uptime" % (
                            field, getattr(previous, field), getattr(s, field), s.uptime_s))
            self.statuses.append((time.monotonic(), s))

    def _calibration(self, channel, data):
        try:
            c = self.types.calibration_t.decode(data)
        except ValueError:
            self.undecodable += 1
            return
        with self.lock:
            self.calibrations.append((time.monotonic(), c))

    def last_status(self):
        with self.lock:
            return self.statuses[-1][1] if self.statuses else None

    def statuses_since(self, since):
        with self.lock:
            return [s for when, s in self.statuses if when >= since]

    def calibrations_since(self, since):
        with self.lock:
            return [c for when, c in self.calibrations if when >= since]

    def declinations_since(self, since):
        with self.lock:
            return [d for when, d in self.recent if when >= since and d is not None]

    def wait(self, condition, timeout):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if condition():
                return True
            time.sleep(0.05)
        return condition()


# ---- the process, seen from /proc -----------------------------------------------

def proc_sample(pid):
    with open("/proc/%d/status" % pid) as f:
        fields = dict(line.split(":", 1) for line in f if ":" in line)
    with open("/proc/%d/stat" % pid) as f:
        start_time = f.read().rsplit(")", 1)[1].split()[19]
    return {
        "rss_kib": int(fields["VmRSS"].split()[0]),
        "threads": int(fields["Threads"]),
        "fds": len(os.listdir("/proc/%d/fd" % pid)),
        "start_time": start_time,
    }


def runs_under_asan(pid):
    """True when the daemon is an AddressSanitizer build (CI's test build)."""
    with open("/proc/%d/maps" % pid) as f:
        return any("libasan" in line for line in f)


def fd_targets(pid):
    targets = []
    for fd in sorted(os.listdir("/proc/%d/fd" % pid), key=int):
        try:
            targets.append("%s -> %s" % (fd, os.readlink("/proc/%d/fd/%s" % (pid, fd))))
        except OSError:
            pass
    return targets


def private_mount_namespace():
    """A mount namespace of this process (and the daemon it starts) alone:
    the read-only bind mount of the state directory never reaches the host.
    Called before any thread exists (unshare(CLONE_NEWNS) needs that)."""
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.unshare(0x00020000) != 0:  # CLONE_NEWNS
        lt.fail("unshare(CLONE_NEWNS): %s" % os.strerror(ctypes.get_errno()))
    subprocess.run(["mount", "--make-rprivate", "/"], check=True)


# ---- who stalled: the host or the daemon ------------------------------------------

def udp_socket_inodes(pid):
    inodes = set()
    for fd in os.listdir("/proc/%d/fd" % pid):
        try:
            target = os.readlink("/proc/%d/fd/%s" % (pid, fd))
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    return inodes


def udp_drops(inodes):
    """Datagrams the kernel dropped for these sockets (/proc/net/udp: the
    last column; receive buffer full)."""
    total = 0
    with open("/proc/net/udp") as f:
        next(f)
        for line in f:
            fields = line.split()
            if len(fields) >= 13 and fields[9] in inodes:
                total += int(fields[-1])
    return total


def sched_probe_main(pid, test_pid, out_path):
    """`--sched-probe PID TEST_PID OUT`: every PROBE_PERIOD_S, one line
      S <monotonic s> <own lateness s> <subscriber drops> TID:RUNQ_NS ...
    with RUNQ_NS the cumulative run-queue wait of each thread of PID
    (/proc/PID/task/TID/schedstat, field 2), and `C TID NAME` when a
    thread's name is first seen or changes. Ends when PID is gone or on
    SIGTERM. Its own lateness is what the host does to a normal process."""
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    inodes = udp_socket_inodes(test_pid)
    names = {}
    task_dir = "/proc/%d/task" % pid
    with open(out_path, "w", buffering=1 << 16) as out:
        due = time.monotonic()
        while True:
            due += PROBE_PERIOD_S
            pause = due - time.monotonic()
            if pause > 0:
                time.sleep(pause)
            now = time.monotonic()
            late = now - due
            if late > PROBE_PERIOD_S:
                due = now  # re-anchor after a stall (no burst of catch-up samples)
            try:
                tids = os.listdir(task_dir)
            except OSError:
                return
            fields = []
            for tid in tids:
                try:
                    with open("%s/%s/comm" % (task_dir, tid)) as f:
                        name = f.read().strip()
                    with open("%s/%s/schedstat" % (task_dir, tid)) as f:
                        runq_ns = f.read().split()[1]
                except (OSError, IndexError):
                    continue
                if names.get(tid) != name:
                    names[tid] = name
                    out.write("C %s %s\n" % (tid, name))
                fields.append("%s:%s" % (tid, runq_ns))
            try:
                drops = udp_drops(inodes)
            except OSError:
                drops = 0
            out.write("S %.6f %.6f %d %s\n" % (now, max(late, 0.0), drops, " ".join(fields)))


class SchedProbe:
    """The probe process (see the module docstring) and its record."""

    def __init__(self, pid, workdir):
        self.path = os.path.join(workdir, "sched-probe.txt")
        self.proc = subprocess.Popen([sys.executable, os.path.abspath(__file__), "--sched-probe",
                                      str(pid), str(os.getpid()), self.path])

    def stop(self):
        if self.proc.poll() is None:
            self.proc.terminate()
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(5)

    def load(self, pid):
        """Reads the record: self.times [s], self.lateness [s], self.drops
        [count], self.runq {tid: [ns or None per sample]}, self.names
        {tid: set of names}."""
        self.times, self.lateness, self.drops = [], [], []
        self.names = collections.defaultdict(set)
        columns = {}
        with open(self.path) as f:
            for line in f:
                parts = line.split()
                if not parts:
                    continue
                if parts[0] == "C" and len(parts) >= 3:
                    self.names[int(parts[1])].add(parts[2])
                elif parts[0] == "S" and len(parts) >= 4:
                    i = len(self.times)
                    self.times.append(float(parts[1]))
                    self.lateness.append(float(parts[2]))
                    self.drops.append(int(parts[3]))
                    for item in parts[4:]:
                        tid, ns = item.split(":")
                        columns.setdefault(int(tid), {})[i] = int(ns)
        n = len(self.times)
        self.runq = {tid: [v.get(i) for i in range(n)] for tid, v in columns.items()}
        self.main_tid = pid
        self.loop_tids = {tid for tid, names in self.names.items() if "compassd-loop" in names}

    def _span(self, a, b):
        """Indices of the probe samples enclosing [a, b]."""
        import bisect
        i0 = max(bisect.bisect_right(self.times, a) - 1, 0)
        i1 = min(bisect.bisect_left(self.times, b), len(self.times) - 1)
        return i0, i1

    def _waited(self, tid, i0, i1):
        """Run-queue wait of tid between samples i0 and i1, seconds (a
        thread born inside starts from 0, one that ended stops at its last
        value)."""
        series = self.runq[tid]
        start = series[i0]
        if start is None:
            start = 0
        end = next((series[i] for i in range(i1, i0 - 1, -1) if series[i] is not None), start)
        return max(end - start, 0) * 1e-9

    def split(self, a, b):
        """(host share s, how, probe's own max lateness s, subscriber
        drops) of the interval [a, b] (CLOCK_MONOTONIC seconds)."""
        i0, i1 = self._span(a, b)
        if i1 <= i0:
            return 0.0, "no probe samples", 0.0, 0
        lateness = max(self.lateness[i0:i1 + 1])
        drops = self.drops[i1] - self.drops[i0]
        spanning = [tid for tid in self.loop_tids
                    if self.runq[tid][i0] is not None and self.runq[tid][i1] is not None]
        if len(spanning) == 1:
            return self._waited(spanning[0], i0, i1), "loop thread", lateness, drops
        total = sum(self._waited(tid, i0, i1) for tid in self.runq)
        return total, "loop restarted: all threads", lateness, drops


# ---- the soak -------------------------------------------------------------------

class Soak:
    def __init__(self, lcm, types, ctl, workdir):
        self.lcm, self.types, self.ctl = lcm, types, ctl
        self.workdir = workdir
        self.state_dir = os.path.join(workdir, "state")
        os.makedirs(self.state_dir)
        self.state_path = os.path.join(self.state_dir, "calibration.state")
        self.values = {"seed": 1, "ff": "0.999", "decl": 0.0, "status_rate": 5.0,
                       "magnets": MAGNETS_PER_MINUTE}
        self.config = t.write_config(workdir, config_text(self.state_dir, self.values))
        self.publisher = lcm.LCM(URL)  # garbage goes out on its own handle
        self.counts = collections.Counter()
        self.samples = []  # (monotonic, proc_sample, status_t or None)
        self.ro_warnings = 0
        self.failed_saves_logged = 0
        self.ro_remount_retries = 0  # remounts refused busy: a save was writing

    # -- helpers
    def compassctl(self, *args):
        p = subprocess.run([self.ctl, *args, "--url", URL, "--timeout", str(COMMAND_TIMEOUT_S)],
                           capture_output=True, text=True, timeout=30)
        self.counts["compassctl " + " ".join(args)] += 1
        return p.returncode, p.stdout, p.stderr

    def command(self, *args, expect_log):
        n = len(self.daemon.lines)
        rc, out, err = self.compassctl(*args)
        if rc != 0 or "acknowledged" not in out:
            lt.fail("compassctl %s: exit %d, not acknowledged:\n%s%s" %
                    (" ".join(args), rc, out, err))
        self.daemon.wait_for(r"LCM command accepted: %s" % re.escape(" ".join(args)), start=n,
                             timeout=REPLY_TIMEOUT_S)
        if expect_log:
            return self.daemon.wait_for(expect_log, start=n, timeout=REPLY_TIMEOUT_S)
        return None

    def write(self, text):
        with open(self.config + ".new", "w") as f:
            f.write(text)
        os.rename(self.config + ".new", self.config)

    def sample(self):
        s = proc_sample(self.daemon.proc.pid)
        self.samples.append((time.monotonic(), s, self.sub.last_status()))
        return s

    def alive(self, where):
        if self.daemon.proc.poll() is not None:
            lt.fail("compassd exited (%s) with %s during the soak; log tail:\n%s" %
                    (self.daemon.proc.returncode, where, "\n".join(self.daemon.lines[-40:])))

    # -- operations
    def good_reload(self, index):
        key, change, extra = GOOD_RELOADS[index % len(GOOD_RELOADS)]
        before = dict(self.values)
        change(self.values)
        self.write(config_text(self.state_dir, self.values))
        n = len(self.daemon.lines)
        self.daemon.signal(signal.SIGHUP)
        self.daemon.wait_for(r"reload: %s applied" % re.escape(self.config), start=n,
                             timeout=REPLY_TIMEOUT_S)
        if extra:
            self.daemon.wait_for(extra, start=n, timeout=REPLY_TIMEOUT_S)
        changed = [l for l in self.daemon.lines[n:] if re.search(r"reload: [a-z_.]+: .* -> ", l)]
        if len(changed) != 1 or key not in changed[0]:
            lt.fail("good reload changing only %s (%s -> %s) reported %s" %
                    (key, before, self.values, changed))
        if key == "heading.declination_deg":
            applied = time.monotonic()
            want = self.values["decl"]
            if not self.sub.wait(lambda: any(abs(wrap180(d - want)) < 0.01 for d in
                                             self.sub.declinations_since(applied)),
                               REPLY_TIMEOUT_S):
                lt.fail("declination %.1f deg reloaded but headings do not show it" % want)
        self.counts["good reloads"] += 1

    def bad_reload(self, index):
        overrides, fragment = bad_reloads(self.values)[index % 4]
        text = config_text(self.state_dir, self.values, overrides)
        line = line_of(text, fragment)
        self.write(text)
        n = len(self.daemon.lines)
        self.daemon.signal(signal.SIGHUP)
        self.daemon.wait_for(r"reload: %s is invalid; keeping the running configuration"
                             % re.escape(self.config), start=n, timeout=REPLY_TIMEOUT_S)
        self.daemon.wait_for(re.escape("%s:%d:" % (self.config, line)), start=n,
                             timeout=REPLY_TIMEOUT_S)
        # Nothing of it applies: the headings keep the running declination.
        rejected = time.monotonic()
        time.sleep(0.5)
        want = self.values["decl"]
        seen = self.sub.declinations_since(rejected)
        wrong = [d for d in seen if abs(wrap180(d - want)) > 0.01]
        if not seen or wrong:
            lt.fail("after a rejected reload the declination must stay %.1f deg: %d headings, "
                    "%d with another declination (%s)" % (want, len(seen), len(wrong), wrong[:3]))
        self.alive("a bad reload")
        # The good file again (unchanged for the daemon: "unchanged").
        self.write(config_text(self.state_dir, self.values))
        self.counts["bad reloads"] += 1

    def status(self):
        rc, out, err = self.compassctl("status")
        if rc != 0 or "healthy" not in out:
            lt.fail("compassctl status: exit %d:\n%s%s" % (rc, out, err))

    def garbage(self):
        before = self.sub.last_status().commands_rejected
        garbage = lt.garbage_commands(self.types)
        for data in garbage:
            self.publisher.publish("COMPASS_COMMAND", data)
        since = time.monotonic()
        if not self.sub.wait(lambda: any(s.commands_rejected >= before + len(garbage)
                                         for s in self.sub.statuses_since(since)),
                               REPLY_TIMEOUT_S):
            lt.fail("%d garbage commands not counted in status_t.commands_rejected (was %d, "
                    "now %d)" % (len(garbage), before, self.sub.last_status().commands_rejected))
        self.counts["garbage messages"] += len(garbage)

    def save(self):
        before = os.stat(self.state_path).st_mtime_ns if os.path.exists(self.state_path) else 0
        self.command("save", expect_log=r"saved calibration to %s \(requested, save \d+\)"
                     % re.escape(self.state_path))
        after = os.stat(self.state_path).st_mtime_ns
        if after == before:
            lt.fail("save logged success but %s was not rewritten" % self.state_path)
        t.parse_state_file(t.read_text(self.state_path))

    def reset(self):
        # accepted_samples only grows until the reset; the first calibration_t
        # after it (5 Hz: within 0.2 s, <= 100 samples at 500 Hz) is below.
        calibrations = self.sub.calibrations_since(0)
        before = calibrations[-1].accepted_samples if calibrations else 0
        since = time.monotonic()
        self.command("reset", expect_log=None)
        if before >= 200 and not self.sub.wait(
                lambda: any(c.accepted_samples < before for c in self.sub.calibrations_since(since)),
                REPLY_TIMEOUT_S):
            lt.fail("after reset accepted_samples did not fall below %d" % before)

    def modes(self):
        self.command("mode", "buffered", expect_log=r"calibrator switched to buffered by command")
        time.sleep(0.5)
        self.command("mode", "rls", expect_log=r"calibrator switched to rls by command")

    def read_only_period(self):
        """The state directory on a read-only bind mount: saves fail with
        EROFS (also for root), once warned; then writable again, saved.

        The remount races the daemon's own saves (save_interval_s = 1 s):
        while a save has the temporary file open for writing the kernel
        refuses to make the mount read-only (EBUSY, "mount point is busy").
        That is the daemon working, not failing: retry until the save has
        closed its file (a save takes milliseconds; RO_REMOUNT_TIMEOUT_S is
        far above it). The bind mount is undone whatever happens, or the
        test's temporary directory cannot be removed."""
        # The log position before the remount: a save already past its
        # open() when the remount succeeds fails at its rename() with EROFS,
        # and that warning (naming the .tmp file too) belongs to this episode.
        n = len(self.daemon.lines)
        subprocess.run(["mount", "--bind", self.state_dir, self.state_dir], check=True)
        try:
            self.remount_read_only()
            self.read_only_checks(n)
        finally:
            self.undo_bind_mount()
        self.save()  # writable again: the next save succeeds
        self.counts["read-only periods"] += 1

    def remount_read_only(self):
        deadline = time.monotonic() + RO_REMOUNT_TIMEOUT_S
        attempts = 0
        while True:
            attempts += 1
            p = subprocess.run(["mount", "-o", "remount,bind,ro", self.state_dir],
                               capture_output=True, text=True)
            if p.returncode == 0:
                break
            busy = "busy" in p.stderr
            if not busy or time.monotonic() > deadline:
                lt.fail("mount -o remount,bind,ro %s: exit %d after %d attempts%s: %s" % (
                    self.state_dir, p.returncode, attempts,
                    " (busy for %.0f s: a save never ended?)" % RO_REMOUNT_TIMEOUT_S
                    if busy else "", p.stderr.strip()))
            time.sleep(0.02)
        self.ro_remount_retries += attempts - 1

    def undo_bind_mount(self):
        """umount the bind mount; busy (a save opening a file at that moment
        is refused with EROFS, but an open directory fd may linger) is
        retried, then detached lazily so the directory can always go."""
        deadline = time.monotonic() + RO_REMOUNT_TIMEOUT_S
        while True:
            p = subprocess.run(["umount", self.state_dir], capture_output=True, text=True)
            if p.returncode == 0:
                return
            if "busy" not in p.stderr or time.monotonic() > deadline:
                subprocess.run(["umount", "--lazy", self.state_dir], check=False)
                lt.fail("umount %s: %s (detached lazily)" % (self.state_dir, p.stderr.strip()))
            time.sleep(0.02)

    def read_only_checks(self, n):
        try:
            with open(os.path.join(self.state_dir, "probe"), "w"):
                pass
            lt.fail("the read-only bind mount of %s is writable" % self.state_dir)
        except OSError as e:
            if e.errno != 30:  # EROFS
                raise
        self.command("save", expect_log=None)
        line = self.daemon.wait_for(r"warning: cannot save the calibration: ", start=n,
                                    timeout=REPLY_TIMEOUT_S)
        for part in (self.state_path + ".tmp", "Read-only file system",
                     "further failures are logged at debug level"):
            if part not in line:
                lt.fail("the save-failure warning must name %r: %s" % (part, line))
        # The saver keeps trying (save_interval_s = 1 s, offset moving):
        # failures after the first are debug lines, not more warnings.
        self.command("reset", expect_log=None)
        time.sleep(2.0)
        self.command("save", expect_log=None)
        self.daemon.wait_for(r"debug: cannot save the calibration: ", start=n,
                             timeout=REPLY_TIMEOUT_S)
        episode = self.daemon.lines[n:]
        warnings = [l for l in episode if "warning: cannot save the calibration" in l]
        if len(warnings) != 1:
            lt.fail("one warning per read-only episode, got %d:\n%s" %
                    (len(warnings), "\n".join(warnings)))
        self.ro_warnings += 1
        self.failed_saves_logged += sum("cannot save the calibration" in l for l in episode)
        self.alive("a read-only state directory")

    # -- the run
    def run(self):
        notify = t.NotifySocket(self.workdir)
        self.sub = Subscriber(self.lcm, self.types)
        self.sub.start()
        self.daemon = t.Daemon(self.config, env={"NOTIFY_SOCKET": notify.path,
                                                 "WATCHDOG_USEC": str(WATCHDOG_USEC)})
        self.probe = None
        try:
            self.daemon.wait_for(r"ready: first sample", timeout=REPLY_TIMEOUT_S)
            self.probe = SchedProbe(self.daemon.proc.pid, self.workdir)
            if not self.sub.wait(lambda: self.sub.last_status() is not None and
                                 self.sub.headings > 100, 10):
                lt.fail("no headings/status over %s within 10 s" % URL)
            pid = self.daemon.proc.pid
            first = self.sample()
            start = time.monotonic()
            self.sub.gap_check_from = start
            self.flow_start = (self.sub.headings, self.sub.last_status().samples)
            baseline = None
            next_sample = start + SAMPLE_PERIOD_S
            index = 0
            operations = [
                lambda i: self.good_reload(i),
                lambda i: self.status(),
                lambda i: self.garbage(),
                lambda i: self.bad_reload(i),
                lambda i: self.save(),
                lambda i: self.reset(),
                lambda i: self.modes(),
                lambda i: self.read_only_period() if i % 3 == 2 else None,
            ]
            while time.monotonic() - start < SOAK_SECONDS:
                for op in operations:
                    op(index)
                    self.alive("an operation")
                    now = time.monotonic()
                    if now >= next_sample:
                        s = self.sample()
                        next_sample = now + SAMPLE_PERIOD_S
                        if baseline is None and now - start >= WARMUP_S:
                            baseline = s
                            self.ops_at_baseline = sum(self.counts.values())
                            print("warm-up done after %.1f s: RSS %d KiB, %d fds, %d threads"
                                  % (now - start, s["rss_kib"], s["fds"], s["threads"]),
                                  flush=True)
                    if time.monotonic() - start >= SOAK_SECONDS:
                        break
                index += 1
            stress_s = time.monotonic() - start
            self.flow_end = (self.sub.headings, self.sub.last_status().samples)
            time.sleep(0.5)
            end = self.sample()
            self.probe.stop()
            self.probe.load(pid)
            self.check_process(first, baseline, end, pid)
            self.check_watchdog(notify, start)
            self.check_headings(start, stress_s)
            self.check_status()
            self.finish(stress_s, first, baseline, end)
        except BaseException:  # a failed check, a wait that timed out, SIGTERM
            keep = os.environ.get("COMPASSD_SOAK_LOG")
            if keep:
                with open(keep, "w") as f:
                    f.write(self.daemon.log() + "\n")
            print("daemon log (last 60 lines; COMPASSD_SOAK_LOG=FILE keeps all):\n  " + "\n  ".join(self.daemon.lines[-60:]),
                  file=sys.stderr, flush=True)
            raise
        finally:
            if self.probe is not None:
                self.probe.stop()
            if self.daemon.proc.poll() is None:
                self.daemon.proc.kill()
                self.daemon.wait(5)
            self.sub.stop()
            notify.close()

    # -- the checks
    def check_process(self, first, baseline, end, pid):
        self.alive("the end of the stress")
        lt.check(all(s["start_time"] == first["start_time"] for _, s, _ in self.samples) and
                 self.daemon.proc.pid == pid,
                 "the daemon never exited or restarted (pid %d, %d samples)" %
                 (pid, len(self.samples)))
        if baseline is None:
            lt.fail("the soak ended before the warm-up (%.0f s); COMPASSD_SOAK_SECONDS too small"
                    % WARMUP_S)
        at = next(i for i, (_, s, _) in enumerate(self.samples) if s is baseline)
        after = [s for _, s, _ in self.samples[at:]]
        growth = max(s["rss_kib"] for s in after) - baseline["rss_kib"]
        if runs_under_asan(pid):
            # ASan's quarantine keeps freed memory out of reuse (up to 256 MB),
            # so RSS grows without a leak; LeakSanitizer checks for leaks
            # exactly when the daemon exits (ASAN_OPTIONS=detect_leaks=1 in
            # CI), and the exit status check below then fails.
            print("note: AddressSanitizer build: VmRSS grew %d KiB after the warm-up "
                  "(%d -> %d KiB), not bounded; leaks are LeakSanitizer's at exit"
                  % (growth, baseline["rss_kib"], end["rss_kib"]), flush=True)
        else:
            lt.check(growth <= RSS_GROWTH_BOUND_KIB,
                     "VmRSS after the warm-up grew at most %d KiB (bound %d KiB; %d -> %d KiB)"
                     % (growth, RSS_GROWTH_BOUND_KIB, baseline["rss_kib"], end["rss_kib"]))
        # fds and threads: the quiet-point samples may catch a save in flight
        # (one more fd for a moment), so the end is the smallest of three
        # fresh samples; it must equal the warm-up value.
        fds = []
        for _ in range(3):
            time.sleep(0.2)
            fds.append(proc_sample(pid)["fds"])
        fds = min(fds)
        fds_baseline = baseline["fds"]
        if fds != fds_baseline:
            print("open fds now:\n  " + "\n  ".join(fd_targets(pid)), flush=True)
        lt.check(fds == fds_baseline, "open fds stable: %d after the warm-up, %d at the end "
                 "(max seen %d)" % (fds_baseline, fds, max(s["fds"] for s in after)))
        lt.check(end["threads"] == baseline["threads"],
                 "threads stable: %d after the warm-up, %d at the end (seen %s)"
                 % (baseline["threads"], end["threads"],
                    sorted(set(s["threads"] for _, s, _ in self.samples))))

    def check_watchdog(self, notify, start):
        pets = [p for p in notify.times_of("WATCHDOG=1") if p >= start - 1.0]
        gaps = [b - a for a, b in zip(pets, pets[1:])]
        gaps.append(time.monotonic() - pets[-1] if pets else float("inf"))
        self.max_pet_gap = max(gaps)
        lt.check(len(pets) >= 2 and self.max_pet_gap < WATCHDOG_USEC / 1e6,
                 "WATCHDOG=1 kept coming: %d pets, largest gap %.2f s (< %.1f s WATCHDOG_USEC)"
                 % (len(pets), self.max_pet_gap, WATCHDOG_USEC / 1e6))
        self.pets = len(pets)

    def check_headings(self, start, stress_s):
        sub, probe = self.sub, self.probe
        with sub.lock:
            lt.check(sub.undecodable == 0, "every LCM message decodes")
            gaps = list(sub.gaps)
            per_second = dict(sub.per_second)
            # The stress's figures (the subscriber goes on through the calm end).
            self.stress_max_gaps = (sub.max_utime_gap_s, sub.max_arrival_gap_s)
        # Each recorded gap split into the host's and the daemon's share.
        if not probe.runq:
            print("note: no /proc/%d/task/*/schedstat (a kernel without CONFIG_SCHED_INFO): "
                  "every gap is judged whole, as the daemon's" % probe.main_tid, flush=True)
        judged, reception = [], []
        for a, b, arrived_a, arrived_b in gaps:
            host, how, probe_late, drops = probe.split(a, b)
            entry = {"at": b - start, "gap": b - a, "host": min(host, b - a), "how": how,
                     "probe_late": probe_late, "drops": drops,
                     "arrival_gap": arrived_b - arrived_a}
            entry["daemon"] = entry["gap"] - entry["host"]
            (reception if drops > 0 else judged).append(entry)
        self.gap_report = (judged, reception)
        worst = max(judged, key=lambda e: e["daemon"], default=None)
        largest = max(judged, key=lambda e: e["gap"], default=None)
        for label, e in (("largest gap", largest), ("largest daemon share", worst)):
            if e is not None:
                print("  %s: %.3f s at +%.1f s = %.3f s host (run-queue wait, %s; the probe "
                      "itself was up to %.3f s late) + %.3f s daemon" % (
                          label, e["gap"], e["at"], e["host"], e["how"], e["probe_late"],
                          e["daemon"]), flush=True)
        lt.check(worst is None or worst["daemon"] <= MAX_DAEMON_GAP_S,
                 "the daemon's share of every heading gap is at most %.1f s: %d gaps >= %.2f s "
                 "(largest %.3f s), largest daemon share %.3f s; %d gaps with datagrams dropped "
                 "by the test's socket not judged" % (
                     MAX_DAEMON_GAP_S, len(judged), GAP_RECORD_S,
                     largest["gap"] if largest else 0.0, worst["daemon"] if worst else 0.0,
                     len(reception)))
        # The rate, over the time the host let the loop thread run.
        windows = []
        w = start
        while w + WINDOW_S <= start + stress_s:
            got = sum(per_second.get(sec, 0) for sec in range(int(w), int(w + WINDOW_S)))
            host, _, _, drops = probe.split(int(w), int(w + WINDOW_S))
            ran_s = max(WINDOW_S - host, 0.0)
            windows.append((got / WINDOW_S, got / max(ran_s, 1e-3), ran_s, drops, w - start))
            w += WINDOW_S
        judged_windows = [x for x in windows if x[3] == 0]
        self.min_window_rate = min(x[0] for x in windows) if windows else 0.0
        slowest = min(judged_windows, key=lambda x: x[1], default=None)
        lt.check(windows and slowest is not None and slowest[1] >= MIN_RATE_FRACTION * RATE_HZ,
                 "headings arrive at >= %.0f per second of the time the host ran the loop in "
                 "every %g s window (configured %.0f Hz): slowest %.0f/s (%.0f/s over the whole "
                 "window, the loop ran %.2f s of %g at +%.0f s); %d windows, %d with datagrams "
                 "dropped by the test's socket not judged" % (
                     MIN_RATE_FRACTION * RATE_HZ, WINDOW_S, RATE_HZ,
                     slowest[1] if slowest else 0, slowest[0] if slowest else 0,
                     slowest[2] if slowest else 0, WINDOW_S, slowest[4] if slowest else 0,
                     len(windows), len(windows) - len(judged_windows)))

    def check_status(self):
        statuses = [s for _, _, s in self.samples if s is not None]
        samples = [s.samples for s in statuses]
        lt.check(len(samples) >= 2 and all(b > a for a, b in zip(samples, samples[1:])),
                 "status_t.samples increases between all %d /proc samples (the loop cycles): "
                 "%d ... %d%s" % (len(samples), samples[0], samples[-1],
                                  "" if all(b > a for a, b in zip(samples, samples[1:]))
                                  else " (all: %s)" % samples))
        with self.sub.lock:
            drops = list(self.sub.counter_drops)
        lt.check(not drops, "status_t's since-start counters never decrease over %d reloads "
                 "(%d went down: %s)" % (self.counts["good reloads"], len(drops), drops[:4]))
        last = self.sub.last_status()
        lt.check(last.publish_errors == 0, "status_t.publish_errors stays 0 on loopback "
                 "(%d published)" % last.published_messages)
        lt.check(last.sensor_ok, "status_t.sensor_ok at the end")
        self.last_status = last

    # -- shutdown and restart
    def finish(self, stress_s, first, baseline, end):
        # A calm end: no more magnets, the sim restarted on seed 1's motion
        # (a reload; measured: calibrated about 6.5 s after its start, while
        # a random seed may turn the device flat for longer than any bound),
        # a reset; after all the stress the calibration must still converge
        # on the sim's offset. (With magnets this frequent the RLS calibrator
        # may lock on a wrong estimate from a fresh start, a calibrator
        # limitation seen without any stress too; the soak checks the daemon,
        # so the end is calm.)
        self.values["magnets"] = 0.0
        self.values["seed"] = 1
        self.write(config_text(self.state_dir, self.values))
        n = len(self.daemon.lines)
        self.daemon.signal(signal.SIGHUP)
        self.daemon.wait_for(r"reload: %s applied" % re.escape(self.config), start=n,
                             timeout=REPLY_TIMEOUT_S)
        self.command("reset", expect_log=None)
        since = time.monotonic()
        samples_at_reset = self.sub.last_status().samples

        def calibrated():
            return any(c.state == self.types.calibration_t.STATE_CALIBRATED
                       for c in self.sub.calibrations_since(since))

        def given_up():
            processed = self.sub.last_status().samples - samples_at_reset
            return (time.monotonic() - since >= CALM_TIMEOUT_S and
                    processed >= CALM_TIMEOUT_S * RATE_HZ)

        self.sub.wait(lambda: calibrated() or given_up(), CALM_CAP_S)
        converge_s = time.monotonic() - since
        processed = self.sub.last_status().samples - samples_at_reset
        lt.check(calibrated(), "after the soak the calibration converges again (calm, reset): "
                 "calibrated after %.1f s and %d samples (at most %.0f s with %.0f samples "
                 "processed; cap %.0f s)" % (converge_s, processed, CALM_TIMEOUT_S,
                                             CALM_TIMEOUT_S * RATE_HZ, CALM_CAP_S))
        time.sleep(1.0)
        log_before_stop = len(self.daemon.lines)
        self.daemon.signal(signal.SIGTERM)
        rc = self.daemon.wait(15)
        lt.check(rc == 0, "SIGTERM: exit 0")
        self.daemon.wait_for(r"received Terminated", start=log_before_stop, timeout=REPLY_TIMEOUT_S)
        saved = t.parse_state_file(t.read_text(self.state_path))
        lt.check(not os.path.exists(self.state_path + ".tmp"), "no temporary state file left")
        offset = [float(x) for x in saved["offset_uT"].split()]
        error = math.dist(offset, TRUE_OFFSET_UT)
        lt.check(saved["state"] == "calibrated" and error < OFFSET_TOLERANCE_UT,
                 "the saved calibration after the soak is the sim's offset: (%.2f, %.2f, "
                 "%.2f) uT, %.2f uT off (tolerance %.1f; state %s)"
                 % (*offset, error, OFFSET_TOLERANCE_UT, saved["state"]))

        # The state file is the daemon's own: a restart restores it.
        restart = t.Daemon(self.config)
        try:
            restart.wait_for(r"restored calibration from " + re.escape(self.state_path),
                             timeout=REPLY_TIMEOUT_S)
            line = restart.wait_for(r"first heading", timeout=REPLY_TIMEOUT_S)
            m = re.search(r"offset \(([-\d.]+), ([-\d.]+), ([-\d.]+)\)", line)
            lt.check("restored from the state file" in line and m and
                     all(abs(float(g) - w) < 0.01 for g, w in zip(m.groups(), offset)),
                     "the restarted daemon's first heading uses the saved calibration: " + line)
            lt.check(restart.stop() == 0, "the restarted daemon stops with exit 0")
        finally:
            if restart.proc.poll() is None:
                restart.proc.kill()
                restart.wait(5)

        s = self.last_status
        sub = self.sub
        print("SUMMARY soak %.0f s of stress (COMPASSD_SOAK_SECONDS=%g) at %.0f Hz, %g magnets/min"
              % (stress_s, SOAK_SECONDS, RATE_HZ, MAGNETS_PER_MINUTE))
        print("  RSS %d KiB at start, %d KiB after %.0f s warm-up, %d KiB at the end (max %d)"
              % (first["rss_kib"], baseline["rss_kib"], WARMUP_S, end["rss_kib"],
                 max(x["rss_kib"] for _, x, _ in self.samples)))
        ops = sum(self.counts.values()) - self.ops_at_baseline
        print("  after the warm-up: %d operations (reloads, commands, garbage messages), RSS %+d "
              "KiB (%.2f KiB per operation)" % (ops, end["rss_kib"] - baseline["rss_kib"],
                                                (end["rss_kib"] - baseline["rss_kib"]) /
                                                max(ops, 1)))
        print("  fds %d / %d / %d, threads %d / %d / %d (start / warm-up / end)"
              % (first["fds"], baseline["fds"], end["fds"], first["threads"],
                 baseline["threads"], end["threads"]))
        print("  reloads %d good, %d bad; read-only periods %d (%d failed-save log lines, "
              "%d read-only remounts retried while a save was writing)"
              % (self.counts["good reloads"], self.counts["bad reloads"],
                 self.counts["read-only periods"], self.failed_saves_logged,
                 self.ro_remount_retries))
        print("  commands: " + ", ".join("%s %d" % (k, v) for k, v in sorted(self.counts.items())
                                         if k.startswith("compassctl") or k.startswith("garbage")))
        print("  headings received %d (%d invalid), slowest %g s window %.0f/s, largest gap "
              "during the stress %.3f s (time stamps) / %.3f s (arrival)"
              % (sub.headings, sub.invalid_headings, WINDOW_S, self.min_window_rate,
                 *self.stress_max_gaps))
        judged, reception = self.gap_report
        probe = self.probe
        late = sorted(probe.lateness)
        print("  heading gaps >= %.2f s: %d (%d over 0.5 s), daemon share max %.3f s, host share "
              "max %.3f s; %d gaps with test-socket drops (%d datagrams dropped in all)"
              % (GAP_RECORD_S, len(judged), sum(e["gap"] > 0.5 for e in judged),
                 max((e["daemon"] for e in judged), default=0.0),
                 max((e["host"] for e in judged), default=0.0), len(reception),
                 probe.drops[-1] - probe.drops[0] if probe.drops else 0))
        for e in sorted(judged + reception, key=lambda e: -e["gap"])[:8]:
            if e["gap"] >= 0.2:
                print("    gap %.3f s at +%.1f s: host %.3f s (%s), daemon %.3f s, probe late "
                      "%.3f s, %d dropped, arrival gap %.3f s" % (
                          e["gap"], e["at"], e["host"], e["how"], e["daemon"], e["probe_late"],
                          e["drops"], e["arrival_gap"]))
        if late:
            print("  host stalls seen by the probe (%.0f ms period, %d samples): lateness p99 "
                  "%.3f s, max %.3f s; loop threads seen %d"
                  % (PROBE_PERIOD_S * 1e3, len(late), late[int(0.99 * (len(late) - 1))],
                     late[-1], len(probe.loop_tids)))
        try:
            load = open("/proc/loadavg").read().split()[:3]
            print("  host load average at the end: %s" % " ".join(load))
        except OSError:
            pass
        received = self.flow_end[0] - self.flow_start[0]
        processed = self.flow_end[1] - self.flow_start[1]
        print("  during the stress: %d samples processed (%.0f/s), %d headings received (%.1f %%)"
              % (processed, processed / stress_s, received, 100.0 * received / max(processed, 1)))
        print("  status_t: samples %d, overruns %d, sensor errors %d, rejected samples %d, "
              "publish errors %d of %d, commands %d accepted / %d rejected, loop %.1f Hz, "
              "jitter p99 %.0f us, publish latency p99 %.0f us max %.0f us, cpu %.1f %%"
              % (s.samples, s.overruns, s.sensor_errors, s.rejected_samples, s.publish_errors,
                 s.published_messages, s.commands_accepted, s.commands_rejected,
                 s.loop_rate_hz, s.loop_jitter_p99_us, s.publish_latency_p99_us,
                 s.publish_latency_max_us, s.cpu_percent))
        print("  watchdog: %d pets, largest gap %.2f s; final calibration %s after %.1f s calm"
              % (self.pets, self.max_pet_gap, saved["state"], converge_s))
        warnings = [l for l in self.daemon.lines if ": warning: " in l and
                    "cannot save the calibration" not in l]
        print("  other warnings in the log: %d%s" % (len(warnings), "".join(
            "\n    " + l for l in warnings[:10])), flush=True)


def raise_on_sigterm():
    """SIGTERM (CTest's timeout, a user's kill) unwinds like a failed check:
    the daemon is killed, the bind mount undone, the temporary directory
    removed."""
    def handler(signum, _frame):
        raise SystemExit("daemon_soak: %s" % signal.Signals(signum).name)
    signal.signal(signal.SIGTERM, handler)


def main():
    if len(sys.argv) == 5 and sys.argv[1] == "--sched-probe":
        sched_probe_main(int(sys.argv[2]), int(sys.argv[3]), sys.argv[4])
        return
    raise_on_sigterm()
    lt.run_in_netns(sys.argv)
    private_mount_namespace()
    compassd, ctl = sys.argv[1:3]
    t.BINARY = compassd
    lcm = lt.import_lcm()
    import compassd as types
    with t.tempdir() as workdir:
        Soak(lcm, types, ctl, workdir).run()
    print("PASS", flush=True)


if __name__ == "__main__":
    main()
