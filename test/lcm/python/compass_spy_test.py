"""compass-spy: lcm-spy decodes every compassd type.

1. `compass-spy --check` (headless): lcm-spy's own type scan
   (lcm.spy.LCMTypeDatabase) finds all five types; their fingerprints equal
   the C++ (LCM 1.3.1 lcm-gen) and Python ones.
2. Under Xvfb, in a network namespace: the real lcm.spy.Spy window runs on
   the class path compass-spy uses while lcm_udpm_peer publishes; its channel
   table (read by SpyProbe) shows each channel decoded with compassd's class,
   no decode errors; and the compass-spy launcher itself starts lcm-spy on
   Java 17 and keeps running (Debian's lcm-spy wrapper dies: -Xincgc).

usage: compass_spy_test.py COMPASS_SPY PEER PROBE_CLASSES [XVFB_RUN]
"""

import os
import signal
import subprocess
import sys
import time

import compassd_lcm_testing as t


def main():
    t.run_in_netns(sys.argv)
    spy, peer_path, probe_classes = sys.argv[1:4]
    xvfb_run = sys.argv[4] if len(sys.argv) > 4 else ""
    import compassd as types

    out = subprocess.run([spy, "--check"], capture_output=True, text=True)
    print(out.stdout + out.stderr)
    t.check(out.returncode == 0, "compass-spy --check: lcm-spy's type scan finds every type")
    java_fp = {}
    for line in out.stdout.splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[0].startswith("compassd."):
            java_fp[parts[0][len("compassd."):]] = int(parts[1], 16)
    cpp = subprocess.run([peer_path, "--fingerprints", "1"], capture_output=True, text=True,
                         check=True).stdout
    cpp_fp = {name: int(value, 16) for name, value in (l.split() for l in cpp.splitlines())}
    for name in ("heading_t", "calibration_t", "status_t", "raw_t", "command_t"):
        py = int.from_bytes(getattr(types, name)._get_packed_fingerprint(), "big")
        t.check(java_fp.get(name) == cpp_fp.get(name) == py,
                "%s fingerprint: Java 0x%016x, C++ 0x%016x, Python 0x%016x"
                % (name, java_fp.get(name, 0), cpp_fp.get(name, 0), py))

    if not xvfb_run:
        t.fail("xvfb-run not found at configure time: apt-get install xvfb xauth")
    url = t.DEFAULT_URL
    classpath = subprocess.run([spy, "--print-classpath"], capture_output=True, text=True,
                               check=True).stdout.strip()
    peer = subprocess.Popen([peer_path, "--url", url, "--count", "1500", "--rate", "100",
                             "--linger", "0"], stdout=subprocess.DEVNULL)
    try:
        probe = subprocess.run([xvfb_run, "-a", "java", "-cp", classpath + ":" + probe_classes,
                                "compassd.spy.SpyProbe", url, "6"],
                               capture_output=True, text=True, timeout=60)
        print(probe.stdout + probe.stderr)
        t.check(probe.returncode == 0,
                "lcm-spy (under Xvfb) decoded heading/calibration/status with compassd's classes")
        t.check("soft_iron_source=2 soft_iron_coverage=0.4375 soft_iron_deviation=0.09375 "
                "soft_iron_fits=7 soft_iron_adoptions=2 soft_iron_fallbacks=1 "
                "soft_iron_correction[0][0]=1.0625" in probe.stdout,
                "lcm-spy shows calibration_t's soft-iron fields as the peer published them")

        launcher = subprocess.Popen([xvfb_run, "-a", spy, "--lcm-url=" + url],
                                    stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                    start_new_session=True)
        time.sleep(5)
        alive = launcher.poll() is None
        os.killpg(launcher.pid, signal.SIGTERM)
        output = launcher.communicate(timeout=20)[0]
        print(output)
        t.check(alive and "Exception" not in output and "Unrecognized option" not in output,
                "compass-spy starts lcm-spy on this JVM and keeps running")
    finally:
        peer.kill()
        peer.wait()


if __name__ == "__main__":
    main()
