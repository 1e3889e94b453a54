"""Helpers for the daemon integration tests: start the real compassd binary
with a config in a temporary directory, collect its log lines, check state
files independently of the C++ code (CRC-32 via zlib).

The binary comes from $COMPASSD_BINARY (CTest sets it).
"""

import os
import re
import signal
import socket
import subprocess
import tempfile
import threading
import time
import zlib

BINARY = os.environ.get("COMPASSD_BINARY", "compassd")
SHARED = os.environ.get("COMPASSD_SHARED_DIR",
                        os.path.join(os.path.dirname(__file__), "..", "..", "..", "shared"))
BROAD = os.path.join(SHARED, "data", "broad")


def write_config(directory, body, name="compassd.toml"):
    """Writes a config whose state directory is `directory` and whose LCM
    traffic stays in the process (memq://), plus `body`."""
    path = os.path.join(directory, name)
    with open(path, "w") as f:
        f.write(body)
        if "[persistence]" not in body:
            f.write('\n[persistence]\nstate_directory = "%s"\n' % directory)
        if "[lcm]" not in body:
            f.write('\n[lcm]\nurl = "memq://"\n')
    return path


class Daemon:
    """A running compassd; log lines (stderr) are collected in a thread."""

    def __init__(self, config, env=None, args=None):
        full_env = dict(os.environ)
        full_env.pop("NOTIFY_SOCKET", None)
        full_env.pop("WATCHDOG_USEC", None)
        full_env.pop("STATE_DIRECTORY", None)
        full_env.pop("JOURNAL_STREAM", None)
        if env:
            full_env.update(env)
        self.lines = []
        self._cond = threading.Condition()
        self.proc = subprocess.Popen(
            [BINARY, "--config", config, "--foreground"] + (args or []),
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=full_env, text=True)
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self):
        for line in self.proc.stderr:
            with self._cond:
                self.lines.append(line.rstrip("\n"))
                self._cond.notify_all()

    def wait_for(self, pattern, timeout=10.0, start=0):
        """Returns the first log line (index >= start) matching the regex."""
        regex = re.compile(pattern)
        deadline = time.monotonic() + timeout
        with self._cond:
            while True:
                for line in self.lines[start:]:
                    if regex.search(line):
                        return line
                remaining = deadline - time.monotonic()
                if remaining <= 0 or (self.proc.poll() is not None and not self._reader.is_alive()):
                    raise AssertionError("no log line matching %r within %.1f s; log:\n%s" %
                                         (pattern, timeout, "\n".join(self.lines)))
                self._cond.wait(min(remaining, 0.1))

    def log(self):
        with self._cond:
            return "\n".join(self.lines)

    def signal(self, sig):
        self.proc.send_signal(sig)

    def wait(self, timeout=15.0):
        rc = self.proc.wait(timeout)
        self._reader.join(5)
        if not self._reader.is_alive():
            self.proc.stderr.close()
        return rc

    def stop(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                return self.wait(15)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.wait(5)
                raise
        return self.wait(5)


def run(args, env=None):
    """Runs compassd to completion; returns (exit code, stdout, stderr)."""
    p = subprocess.run([BINARY] + args, capture_output=True, text=True, timeout=30, env=env)
    return p.returncode, p.stdout, p.stderr


def read_text(path):
    with open(path) as f:
        return f.read()


def parse_state_file(text):
    """Independent check of the state-file format: returns a dict of the keys,
    or raises ValueError (torn, bad checksum, ...)."""
    if not text.endswith("\n"):
        raise ValueError("incomplete last line")
    lines = text.split("\n")[:-1]
    if not lines or not lines[-1].startswith("crc32 = "):
        raise ValueError("no crc32 line")
    body = text[: text.rfind("crc32 = ")]
    stored = int(lines[-1][len("crc32 = "):], 16)
    if zlib.crc32(body.encode()) != stored:
        raise ValueError("checksum mismatch")
    values = {}
    for line in lines[:-1]:
        if line.startswith("#") or not line:
            continue
        key, _, value = line.partition(" = ")
        values[key] = value
    for key in ("format_version", "source", "mode", "state", "offset_uT", "covariance",
                "accepted_samples"):
        if key not in values:
            raise ValueError("missing " + key)
    return values


class NotifySocket:
    """The systemd side of sd_notify: an AF_UNIX datagram socket."""

    def __init__(self, directory):
        self.path = os.path.join(directory, "notify.sock")
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
        self.sock.bind(self.path)
        self.messages = []  # (monotonic time, text)
        self._stop = False
        self._thread = threading.Thread(target=self._run, daemon=True)
        self.sock.settimeout(0.05)
        self._thread.start()

    def _run(self):
        while not self._stop:
            try:
                data = self.sock.recv(4096)
            except socket.timeout:
                continue
            except OSError:
                return
            self.messages.append((time.monotonic(), data.decode()))

    def times_of(self, assignment):
        return [t for t, m in list(self.messages) if assignment in m.split("\n")]

    def close(self):
        self._stop = True
        self._thread.join(2)
        self.sock.close()


def tempdir():
    return tempfile.TemporaryDirectory(prefix="compassd-it-")
