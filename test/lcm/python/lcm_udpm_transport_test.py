"""LCM over real UDP multicast (in a network namespace), without the daemon:
lcm_udpm_peer (C++, LCM 1.3.1, LcmPublisher + CommandListener) publishes
headings with known values at 100 Hz; this Python client (PyPI lcm) decodes
every message with the lcm-gen types and checks every field; it sends valid
and garbage commands and checks the peer's counters echoed in status_t;
compassctl status / save run against the peer.

usage: lcm_udpm_transport_test.py PEER COMPASSCTL
"""

import json
import subprocess
import sys
import time

import compassd_lcm_testing as t

# lcm_udpm_peer's soft-iron correction (its KnownSoftIron()).
KNOWN_W = [[1.0625, 0.015625, 0.0], [0.015625, 0.9375, 0.0078125], [0.0, 0.0078125, 1.0]]


def main():
    t.run_in_netns(sys.argv)
    peer_path, compassctl = sys.argv[1], sys.argv[2]
    lcm = t.import_lcm()
    import compassd as types

    url = t.DEFAULT_URL
    lc = lcm.LCM(url)
    collector = t.Collector(lc, types)
    count = 600
    peer = subprocess.Popen([peer_path, "--url", url, "--count", str(count), "--rate", "100",
                             "--linger", "4"], stdout=subprocess.PIPE, text=True)
    try:
        t.check(collector.spin(5, lambda: collector.statuses),
                "a status_t arrives from the C++ publisher over udpm")

        # Commands: garbage first, then a valid one whose nonce must come back.
        garbage = t.garbage_commands(types)
        for data in garbage:
            lc.publish("COMPASS_COMMAND", data)
        nonce, data = t.encode_command(types, "reset")
        lc.publish("COMPASS_COMMAND", data)
        t.check(collector.spin(5, lambda: any(s.last_command_nonce == nonce
                                               for s in collector.statuses)),
                "the reset command's nonce is echoed in status_t")
        status = [s for s in collector.statuses if s.last_command_nonce == nonce][-1]
        t.check(status.commands_accepted == 1, "exactly one command accepted (got %d)"
                % status.commands_accepted)
        t.check(status.commands_rejected == len(garbage),
                "all %d garbage commands ignored and counted (got %d)"
                % (len(garbage), status.commands_rejected))

        # compassctl against the running peer.
        out = subprocess.run([compassctl, "status", "--url", url, "--timeout", "3"],
                             capture_output=True, text=True)
        t.check(out.returncode == 0 and "healthy" in out.stdout,
                "compassctl status: exit 0, healthy (rc %d, %s%s)"
                % (out.returncode, out.stdout, out.stderr))
        soft_lines = [l for l in out.stdout.splitlines() if l.startswith("soft iron")]
        t.check(len(soft_lines) == 1 and "soft iron  learnt  coverage 0.4" in soft_lines[0] and
                "deviation 0.0938  fits 7 adopted 2 fallbacks 1  fit cpu 123 us" in soft_lines[0]
                and "W [[1.0625, 0.0156, 0.0000], [0.0156, 0.9375, 0.0078], [0.0000, 0.0078, "
                    "1.0000]]" in soft_lines[0],
                "compassctl status shows the soft-iron state: %r" % soft_lines)
        out = subprocess.run([compassctl, "status", "--json", "--url", url, "--timeout", "3"],
                             capture_output=True, text=True)
        objects = [json.loads(line) for line in out.stdout.splitlines()]
        t.check(any(o["type"] == "status" and o["version"] == "peer-1.0" for o in objects) and
                any(o["type"] == "health" and o["healthy"] for o in objects),
                "compassctl status --json parses, names the version and the health")
        cal_json = [o for o in objects if o["type"] == "calibration"]
        t.check(len(cal_json) == 1 and cal_json[0]["soft_iron_source"] == "learnt" and
                cal_json[0]["soft_iron_coverage"] == 0.4375 and
                cal_json[0]["soft_iron_deviation"] == 0.09375 and
                (cal_json[0]["soft_iron_fits"], cal_json[0]["soft_iron_adoptions"],
                 cal_json[0]["soft_iron_fallbacks"]) == (7, 2, 1) and
                cal_json[0]["soft_iron_fit_cpu_ns"] == 123456 and
                cal_json[0]["soft_iron_correction_row_major"] == sum(KNOWN_W, []),
                "compassctl status --json carries the soft-iron fields: %r" % cal_json)
        out = subprocess.run([compassctl, "save", "--url", url, "--timeout", "3"],
                             capture_output=True, text=True)
        t.check(out.returncode == 0 and "acknowledged" in out.stdout,
                "compassctl save: acknowledged (rc %d, %s%s)"
                % (out.returncode, out.stdout, out.stderr))
        out = subprocess.run([compassctl, "watch", "--json", "--count", "5", "--rate", "0",
                              "--url", url, "--timeout", "3"], capture_output=True, text=True)
        lines = [json.loads(line) for line in out.stdout.splitlines()]
        t.check(out.returncode == 0 and len(lines) == 5, "compassctl watch --json --count 5")

        collector.spin(10, lambda: peer.poll() is not None)
        stdout, _ = peer.communicate(timeout=10)
    finally:
        if peer.poll() is None:
            peer.kill()
    t.check(peer.returncode == 0, "the peer exits 0")
    stats = json.loads(stdout.strip().splitlines()[-1])
    print("peer: " + json.dumps(stats), flush=True)
    t.check(stats["commands_accepted"] == 2, "peer accepted reset + save (got %d)"
            % stats["commands_accepted"])

    # Every heading, every field.
    got = {h.utime: h for h in collector.headings}
    t.check(collector.undecodable == 0, "every message decodes")
    t.check(len(got) >= count * 0.99,
            "received %d of %d headings over udpm loopback" % (len(got), count))
    bad = []
    for utime, h in got.items():
        i = (utime - 1000000) // 10000
        expected = {
            "magnetic_heading_deg": (7.0 * i) % 360.0,
            "true_heading_deg": (7.0 * i + 2.5) % 360.0,
            "pitch_deg": float(i % 61) - 30.0,
            "roll_deg": -(float(i % 61) - 30.0) / 2.0,
            "inclination_deg": 60.0,
            "confidence": (i % 101) / 100.0,
            "field_magnitude_uT": ((i % 50) ** 2 + 400 + 1600) ** 0.5,
        }
        for key, value in expected.items():
            if abs(getattr(h, key) - value) > 1e-9:
                bad.append("%d %s %r != %r" % (i, key, getattr(h, key), value))
        if list(h.mag_cal_device_uT) != [float(i % 50), -20.0, 40.0]:
            bad.append("%d mag_cal_device_uT %r" % (i, h.mag_cal_device_uT))
        if (h.quality, h.invalid_reason) != (types.heading_t.QUALITY_GOOD,
                                             types.heading_t.INVALID_NONE):
            bad.append("%d quality %d/%d" % (i, h.quality, h.invalid_reason))
        if h.calibration_state != (i // 100) % 4 or bool(h.disturbed) != (i % 7 == 0) \
                or not h.sensor_ok:
            bad.append("%d state/disturbed/sensor_ok" % i)
    t.check(not bad, "every field of every heading matches (%s)" % "; ".join(bad[:5]))
    cal = collector.calibrations[-1]
    t.check(list(cal.offset_uT) == [152.0, -87.0, 231.0] and
            cal.state == types.calibration_t.STATE_CALIBRATED and
            [list(r) for r in cal.soft_iron_correction] == KNOWN_W,
            "calibration_t decodes (offset, state, soft iron)")
    soft = (cal.soft_iron_source, cal.soft_iron_coverage, cal.soft_iron_deviation,
            cal.soft_iron_fits, cal.soft_iron_adoptions, cal.soft_iron_fallbacks,
            cal.soft_iron_fit_cpu_ns)
    t.check(soft == (types.calibration_t.SOFT_IRON_LEARNT, 0.4375, 0.09375, 7, 2, 1, 123456.0),
            "calibration_t's soft-iron fields decode (source, coverage, deviation, fits, "
            "adoptions, fallbacks, fit cpu): %r" % (soft,))
    t.check(0 < stats["latency_samples"] and stats["latency_max_us"] < 1e6,
            "the publisher measured its latency: p99 %s us, max %s us"
            % (stats["latency_p99_us"], stats["latency_max_us"]))


if __name__ == "__main__":
    main()
