"""Who may command compassd (issue 14), with real LCM between two hosts.

Two network namespaces joined by a veth pair stand for the device and a
LAN: the device's multicast route points at the veth (as on a boat's or
robot's network), the daemon publishes with ttl=1 so its headings and
status reach the LAN. Nothing leaves the namespaces this test creates.

With [lcm] commands = "local" (the default):
  * from the LAN, an unsigned reset and a correctly signed one are refused
    (status_t.commands_rejected_not_local counts both; the kernel filter
    cut them to an empty payload), the calibration is untouched;
  * compassctl on the device (unsigned) is accepted.
With commands = "authenticated" and a key created by `compassctl
create-key`:
  * from the LAN, each refused and counted under its own reason, the
    calibration untouched: unsigned (not_local), signed with another key
    (bad_mac), signed with an old time stamp (stale), a replayed capture of
    a valid command compassctl sent from the device (replayed), a version-1
    command_t (old_version); after a restart the same capture
    (wrong_instance);
  * from the LAN, a command signed with the right key (this test's own
    Python signer, following command_t.lcm's documented layout) and
    compassctl --key are accepted;
  * on the device: compassctl with the key is accepted, unsigned is
    accepted (this host), with a missing key file or one it may not read
    (run as nobody) it fails with exit 77 naming the file and the needed
    permission; compassctl from the LAN with a wrong key prints the
    daemon's reason (exit 3).

usage: command_auth_test.py COMPASSD COMPASSCTL
"""

import json
import os
import random
import re
import subprocess
import sys
import tempfile
import threading
import time

import compassd_lcm_testing as t

URL = "udpm://239.255.76.67:7667?ttl=1"
WINDOW_S = 3.0


# ---- the LAN side: a long-lived client driven over stdin/stdout ----------

def lan_client():
    lc = t.import_lcm().LCM(URL)
    import compassd as types
    statuses = []
    calibrations = []
    captured = {}

    def on_status(channel, data):
        statuses.append(types.status_t.decode(data))

    def on_calibration(channel, data):
        calibrations.append(types.calibration_t.decode(data))

    def on_command(channel, data):
        if len(data) >= 24:
            captured[int.from_bytes(data[16:24], "big", signed=True)] = data

    lc.subscribe("COMPASS_STATUS", on_status).set_queue_capacity(10000)
    lc.subscribe("COMPASS_CALIBRATION", on_calibration).set_queue_capacity(10000)
    lc.subscribe("COMPASS_COMMAND", on_command).set_queue_capacity(10000)

    def spin(seconds, until):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            if until():
                return True
            lc.handle_timeout(50)
        return until()

    def fresh_status():
        # What queued while this client was idle is old: drain it first.
        while lc.handle_timeout(0) > 0:
            pass
        n = len(statuses)
        spin(5, lambda: len(statuses) > n)
        return statuses[-1] if statuses else None

    fields = ("utime", "command_instance_id", "commands_accepted", "commands_rejected",
              "commands_rejected_not_local", "commands_rejected_bad_mac",
              "commands_rejected_wrong_instance", "commands_rejected_stale",
              "commands_rejected_replayed", "commands_rejected_old_version",
              "commands_rejected_invalid", "last_command_nonce", "last_rejected_nonce",
              "last_command_rejection")
    for line in sys.stdin:
        request = json.loads(line)
        action = request["action"]
        reply = {}
        if action == "status":
            s = fresh_status()
            reply = {f: getattr(s, f) for f in fields} if s else {}
            seen = [c.accepted_samples for c in calibrations[request.get("since", 0):]]
            # A reset restarts the calibration: accepted_samples falls.
            reply["untouched_since"] = all(b >= a for a, b in zip(seen, seen[1:]))
            reply["calibrations"] = len(calibrations)
        elif action == "send":
            s = fresh_status()
            key = bytes.fromhex(request["key"]) if request.get("key") else None
            utime = s.utime + int(request.get("utime_offset_us", 0)) if key else 0
            nonce, data = t.encode_command(types, request["command"], key=key,
                                           instance_id=s.command_instance_id if key else 0,
                                           utime=utime)
            lc.publish("COMPASS_COMMAND", data)
            reply = {"nonce": nonce}
        elif action == "raw":
            lc.publish("COMPASS_COMMAND", bytes.fromhex(request["hex"]))
        elif action == "replay":
            nonce = int(request["nonce"])
            spin(2, lambda: nonce in captured)
            if nonce in captured:
                lc.publish("COMPASS_COMMAND", captured[nonce])
            reply = {"replayed": nonce in captured,
                     "hex": captured[nonce].hex() if nonce in captured else ""}
        print(json.dumps(reply), flush=True)
        spin(0.05, lambda: False)


class Lan:
    def __init__(self, netns):
        env = dict(os.environ)
        self.proc = subprocess.Popen(
            ["ip", "netns", "exec", netns, sys.executable, os.path.abspath(__file__),
             "--lan-client"], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env)

    def ask(self, **request):
        if request.get("action") == "status" and "since" not in request:
            request["since"] = getattr(self, "since", 0)
        self.proc.stdin.write(json.dumps(request) + "\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        if not line:
            t.fail("the LAN client died")
        return json.loads(line)

    def close(self):
        self.proc.stdin.close()
        self.proc.wait(10)


# ---- the device side --------------------------------------------------------

class Daemon:
    def __init__(self, netns, binary, config):
        self.lines = []
        self.proc = subprocess.Popen(["ip", "netns", "exec", netns, binary, "--config", config,
                                      "--foreground"], stdout=subprocess.DEVNULL,
                                     stderr=subprocess.PIPE, text=True)
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def _read(self):
        for line in self.proc.stderr:
            self.lines.append(line.rstrip("\n"))

    def accepted_lines(self, start=0):
        return [l for l in self.lines[start:] if "LCM command accepted" in l]

    def stop(self):
        self.proc.terminate()
        rc = self.proc.wait(15)
        self.reader.join(5)
        return rc


def write_config(directory, policy, key_file):
    path = os.path.join(directory, "compassd-%s.toml" % policy)
    with open(path, "w") as f:
        f.write("""[sensor]
source = "sim"
[lcm]
url = "%s"
heading_rate_hz = 5.0
calibration_rate_hz = 5.0
status_rate_hz = 5.0
commands = "%s"
command_key_file = "%s"
command_window_s = %g
[persistence]
state_directory = "%s"
""" % (URL, policy, key_file, WINDOW_S, os.path.join(directory, "state")))
    os.makedirs(os.path.join(directory, "state"), exist_ok=True)
    return path


def main():
    if "--lan-client" in sys.argv:
        lan_client()
        return
    compassd, compassctl = sys.argv[1], sys.argv[2]
    if os.geteuid() != 0:
        t.fail("needs root (network namespaces)")
    tag = "%d%d" % (os.getpid() % 10000, random.randint(0, 99))
    dev, lan = "cmdauth-dev-" + tag, "cmdauth-lan-" + tag
    veth_dev, veth_lan = "cad%s" % tag, "cal%s" % tag
    created = []
    work = tempfile.mkdtemp(prefix="compassd-auth-")
    os.chmod(work, 0o755)  # so "nobody" reaches the key file and is refused by its mode
    try:
        for ns in (dev, lan):
            subprocess.run(["ip", "netns", "add", ns], check=True)
            created.append(ns)
        subprocess.run(["ip", "link", "add", veth_dev, "netns", dev, "type", "veth", "peer",
                        "name", veth_lan, "netns", lan], check=True)
        for ns, dev_name, address in ((dev, veth_dev, "10.214.0.1/24"),
                                      (lan, veth_lan, "10.214.0.2/24")):
            for cmd in (["ip", "link", "set", "lo", "up"],
                        ["ip", "link", "set", dev_name, "up"],
                        ["ip", "addr", "add", address, "dev", dev_name],
                        ["ip", "route", "add", "224.0.0.0/4", "dev", dev_name]):
                subprocess.run(["ip", "netns", "exec", ns] + cmd, check=True)
        run_phases(compassd, compassctl, dev, lan, work)
    finally:
        for ns in created:
            subprocess.run(["ip", "netns", "delete", ns], check=False)
        subprocess.run(["rm", "-rf", work], check=False)


def ctl(netns, compassctl, args, user=None):
    prefix = ["ip", "netns", "exec", netns]
    if user:
        prefix += ["setpriv", "--reuid=%d" % user, "--regid=%d" % user, "--clear-groups"]
    p = subprocess.run(prefix + [compassctl, "--url", URL, "--timeout", "5"] + args,
                       capture_output=True, text=True, timeout=30)
    return p.returncode, p.stdout, p.stderr


def wait_counter(lan, name, value, timeout=5.0):
    end = time.monotonic() + timeout
    status = {}
    while time.monotonic() < end:
        status = lan.ask(action="status")
        if status.get(name, -1) >= value:
            return status
    t.fail("status_t.%s did not reach %d: %s" % (name, value, status))


def run_phases(compassd, compassctl, dev, lan, work):
    key_file = os.path.join(work, "command.key")
    rc, out, err = ctl(dev, compassctl, ["create-key", key_file])
    t.check(rc == 0 and os.stat(key_file).st_mode & 0o777 == 0o640,
            "compassctl create-key wrote %s mode 0640 (%s%s)" % (key_file, out.strip(), err.strip()))
    key_hex = open(key_file).read().strip()
    other_key = os.path.join(work, "other.key")
    ctl(dev, compassctl, ["create-key", other_key])
    other_hex = open(other_key).read().strip()

    # ---- policy "local" ----
    daemon = Daemon(dev, compassd, write_config(work, "local", key_file))
    client = Lan(lan)
    try:
        s = wait_counter(client, "commands_rejected_not_local", 0, 15)
        t.check(s.get("command_instance_id", 0) != 0, "local: the LAN hears the daemon's status")
        start_log = len(daemon.lines)
        client.since = s["calibrations"]
        client.ask(action="send", command="reset")
        client.ask(action="send", command="reset", key=key_hex)
        s = wait_counter(client, "commands_rejected_not_local", 2)
        t.check(s["commands_accepted"] == 0 and not daemon.accepted_lines(start_log),
                "local: an unsigned and a signed reset from the LAN are both refused as not local "
                "(not_local = %d)" % s["commands_rejected_not_local"])
        t.check(s["untouched_since"],
                "local: the calibration is untouched (accepted_samples never fell)")
        rc, out, err = ctl(dev, compassctl, ["reset"])
        t.check(rc == 0 and "acknowledged" in out,
                "local: compassctl reset on the device is accepted (%s%s)" % (out.strip(), err.strip()))
        rc, out, err = ctl(lan, compassctl, ["reset"])
        t.check(rc == 3 and "not local" in err,
                "local: compassctl reset from the LAN is refused, reason printed: %s" % err.strip())
    finally:
        client.close()
        t.check(daemon.stop() == 0, "local: the daemon exits 0")

    # ---- policy "authenticated" ----
    config = write_config(work, "authenticated", key_file)
    daemon = Daemon(dev, compassd, config)
    client = Lan(lan)
    try:
        s = wait_counter(client, "commands_rejected_not_local", 0, 15)
        first_instance = s["command_instance_id"]
        client.since = s["calibrations"]
        start_log = len(daemon.lines)
        client.ask(action="send", command="reset")
        wait_counter(client, "commands_rejected_not_local", 1)
        client.ask(action="send", command="reset", key=other_hex)
        wait_counter(client, "commands_rejected_bad_mac", 1)
        client.ask(action="send", command="reset", key=key_hex,
                   utime_offset_us=-int((WINDOW_S + 1) * 1e6))
        wait_counter(client, "commands_rejected_stale", 1)
        old = (bytes.fromhex("e6d2f353652542fa") + (1).to_bytes(8, "big") +
               (4242).to_bytes(8, "big") + (6).to_bytes(4, "big") + b"reset\0" +
               (1).to_bytes(4, "big") + b"\0")
        client.ask(action="raw", hex=old.hex())
        s = wait_counter(client, "commands_rejected_old_version", 1)
        t.check(s["commands_accepted"] == 0 and not daemon.accepted_lines(start_log) and
                s["untouched_since"],
                "authenticated: from the LAN unsigned (not_local %d), another key (bad_mac %d), "
                "an old time stamp (stale %d), a version-1 command_t (old_version %d) are refused; "
                "calibration untouched" % (s["commands_rejected_not_local"],
                                           s["commands_rejected_bad_mac"],
                                           s["commands_rejected_stale"],
                                           s["commands_rejected_old_version"]))
        t.check("old command_t version" in s["last_command_rejection"],
                "status_t.last_command_rejection names it: %s" % s["last_command_rejection"])

        # A valid signed command from the device, captured on the LAN, replayed.
        rc, out, err = ctl(dev, compassctl, ["--json", "--key", key_file, "save"])
        t.check(rc == 0 and '"signed":true' in out,
                "authenticated: compassctl --key save on the device is accepted (%s%s)"
                % (out.strip(), err.strip()))
        captured_nonce = json.loads(out)["nonce"]
        before = client.ask(action="status")
        replay = client.ask(action="replay", nonce=captured_nonce)
        t.check(replay["replayed"], "the LAN captured the device's signed command")
        capture_hex = replay["hex"]
        s = wait_counter(client, "commands_rejected_replayed", 1)
        t.check(s["commands_accepted"] == before["commands_accepted"],
                "authenticated: the replayed capture is refused (replayed %d)"
                % s["commands_rejected_replayed"])

        # Correctly signed from the LAN: accepted.
        accepted = s["commands_accepted"]
        nonce = client.ask(action="send", command="save", key=key_hex)["nonce"]
        s = wait_counter(client, "commands_accepted", accepted + 1)
        t.check(s["last_command_nonce"] == nonce,
                "authenticated: a save signed in Python with the documented layout is accepted")
        rc, out, err = ctl(lan, compassctl, ["--key", key_file, "reset"])
        t.check(rc == 0 and "acknowledged" in out,
                "authenticated: compassctl --key reset from the LAN is accepted (%s%s)"
                % (out.strip(), err.strip()))
        rc, out, err = ctl(lan, compassctl, ["--key", other_key, "save"])
        t.check(rc == 3 and "bad mac" in err,
                "authenticated: compassctl with the wrong key prints the daemon's reason: %s"
                % err.strip())
        rc, out, err = ctl(dev, compassctl, ["save"])
        t.check(rc == 0, "authenticated: unsigned compassctl on the device is accepted")
        rc, out, err = ctl(dev, compassctl, ["--key", os.path.join(work, "absent.key"), "save"])
        t.check(rc == 77 and "absent.key" in err and "create-key" in err,
                "compassctl with a missing key file: exit 77, %s" % err.strip())
        rc, out, err = ctl(dev, compassctl, ["--key", key_file, "save"], user=65534)
        t.check(rc == 77 and key_file in err and "group" in err,
                "compassctl as a user who may not read the key: exit 77, %s" % err.strip())
    finally:
        client.close()
        t.check(daemon.stop() == 0, "authenticated: the daemon exits 0")

    # ---- a restart: the capture names the old instance ----
    daemon = Daemon(dev, compassd, config)
    client = Lan(lan)
    try:
        s = wait_counter(client, "commands_rejected_not_local", 0, 15)
        t.check(s["command_instance_id"] not in (0, first_instance),
                "a restart draws a new instance id")
        client.ask(action="raw", hex=capture_hex)
        s = wait_counter(client, "commands_rejected_wrong_instance", 1)
        t.check(s["commands_accepted"] == 0,
                "after a restart the replayed capture is refused (wrong_instance %d)"
                % s["commands_rejected_wrong_instance"])
        ignored = [l for l in daemon.lines if "LCM command ignored" in l]
        t.check(any("wrong instance" in l for l in ignored),
                "the daemon logs the reason: %s" % (ignored[-1] if ignored else "nothing"))
    finally:
        client.close()
        t.check(daemon.stop() == 0, "restart: the daemon exits 0")
    print("PASS")


if __name__ == "__main__":
    main()
