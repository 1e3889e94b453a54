"""Helpers for compassd's LCM transport tests (test/lcm, test/integration).

Real LCM over UDP multicast, isolated in a network namespace: the test
re-executes itself inside a fresh namespace whose loopback is up and has a
multicast route, so nothing leaks onto (or depends on) the host's network and
parallel tests cannot hear each other. Needs root (CAP_SYS_ADMIN) and
iproute2; tests run as root here and in CI.

The Python side uses the `lcm` package from PyPI (pip install lcm); the
message classes are the ones lcm-gen generated from src/lcm/types at build
time (PYTHONPATH points at them).
"""

import os
import random
import signal
import struct
import subprocess
import sys
import time

DEFAULT_URL = "udpm://239.255.76.67:7667?ttl=0"
INSIDE_FLAG = "--inside-netns"


def fail(message):
    print("FAIL: " + message, file=sys.stderr, flush=True)
    sys.exit(1)


def check(condition, message):
    if not condition:
        fail(message)
    print("ok: " + message, flush=True)


def import_lcm():
    try:
        import lcm  # noqa: F401
    except ImportError as e:
        fail("the Python 'lcm' package is missing (%s): pip install lcm" % e)
    import lcm
    return lcm


def run_in_netns(argv):
    """If not yet inside, runs this script again inside a new network
    namespace (loopback up, 224.0.0.0/4 routed to lo) and exits with its
    status. Inside, returns normally."""
    if INSIDE_FLAG in argv:
        argv.remove(INSIDE_FLAG)
        return
    if os.geteuid() != 0:
        fail("this test needs root to create a network namespace (ip netns add)")
    name = "compassd-lcm-%d-%d" % (os.getpid(), random.randint(0, 1 << 30))
    subprocess.run(["ip", "netns", "add", name], check=True)
    try:
        for cmd in (["ip", "link", "set", "lo", "up"],
                    ["ip", "route", "add", "224.0.0.0/4", "dev", "lo"]):
            subprocess.run(["ip", "netns", "exec", name] + cmd, check=True)
        # `ip netns exec` execs the interpreter, so the child's pid is the
        # test's: SIGTERM/SIGINT (CTest's timeout, ^C) is passed on and
        # waited for, so the test inside cleans up (its daemon, mounts,
        # temporary directory) instead of being killed with it.
        child = subprocess.Popen(["ip", "netns", "exec", name, sys.executable] +
                                 argv + [INSIDE_FLAG])
        forward = lambda signum, _frame: child.send_signal(signum)
        previous = {sig: signal.signal(sig, forward) for sig in (signal.SIGTERM, signal.SIGINT)}
        try:
            code = child.wait()
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
    finally:
        subprocess.run(["ip", "netns", "delete", name], check=False)
    sys.exit(code)


class Collector:
    """Subscribes to compassd's channels and keeps every decoded message."""

    def __init__(self, lc, types, heading="COMPASS_HEADING",
                 calibration="COMPASS_CALIBRATION", status="COMPASS_STATUS"):
        self.lc = lc
        self.headings = []
        self.calibrations = []
        self.statuses = []
        self.undecodable = 0
        for channel, cls, store in ((heading, types.heading_t, self.headings),
                                    (calibration, types.calibration_t, self.calibrations),
                                    (status, types.status_t, self.statuses)):
            subscription = lc.subscribe(channel, self._handler(cls, store))
            # LCM keeps only 30 undelivered messages per subscription by
            # default; the test is busy elsewhere (running compassctl) for
            # seconds at a time while 100 headings a second arrive.
            subscription.set_queue_capacity(100000)

    def _handler(self, cls, store):
        def handle(channel, data):
            try:
                store.append(cls.decode(data))
            except ValueError:
                self.undecodable += 1
        return handle

    def spin(self, seconds, until=None):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            if until is not None and until():
                return True
            self.lc.handle_timeout(50)
        return until() if until is not None else True


def encode_command(types, command, argument="", nonce=None, key=None, instance_id=0,
                   utime=0):
    """An unsigned command_t (what this host may send), or with `key` (32
    bytes) one signed as src/lcm/types/command_t.lcm documents: HMAC-SHA-256
    over the whole encoding with the 32 mac bytes zero. A signed command
    needs the daemon's status_t.command_instance_id and a recent
    status_t.utime."""
    import hashlib
    import hmac
    msg = types.command_t()
    msg.utime = utime
    msg.nonce = nonce if nonce is not None else random.randint(1, (1 << 62))
    msg.instance_id = instance_id
    msg.auth = types.command_t.AUTH_NONE if key is None else types.command_t.AUTH_HMAC_SHA256
    msg.mac = bytes(32)
    msg.command = command
    msg.argument = argument
    data = msg.encode()
    if key is not None:
        msg.mac = hmac.new(key, data, hashlib.sha256).digest()
        data = msg.encode()
        assert data[33:65] == msg.mac  # the documented offset of mac
    return msg.nonce, data


def garbage_commands(types):
    """Messages the daemon must ignore, with the counter each one hits."""
    rng = random.Random(7)
    _, valid = encode_command(types, "reset", nonce=99)
    heading = types.heading_t().encode()
    bad_length = bytearray(valid)
    bad_length[65:69] = struct.pack(">i", 0)  # the lcm-gen 1.3.1 decoder trap
    return [
        bytes(rng.getrandbits(8) for _ in range(40)),     # random bytes
        valid[:20],                                       # truncated
        valid + b"\x00",                                  # trailing byte
        heading,                                          # another type: fingerprint
        bytes(bad_length),                                # zero string length
        encode_command(types, "explode")[1],              # unknown command
        encode_command(types, "mode", "fast")[1],         # bad argument
    ]
