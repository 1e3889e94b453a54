"""Sample-to-publish latency benchmark of the LCM publisher (not a test:
it reports, never asserts).

Runs lcm_udpm_peer (the daemon's thread hand-off, used for transports other
than udpm:// and with --watch: 100 Hz producer thread -> SpscQueue + futex
wake -> publisher thread -> LcmPublisher -> lcm_publish on udpm; the daemon
itself publishes from its loop over udpm://, measured by
test/bench/daemon_footprint.py --url udpm) in a fresh network namespace with one Python subscriber on the heading
channel (as in the field: lcm_publish on loopback also delivers to every
local subscriber), and prints the latency histogram the publisher kept.

usage: python3 lcm_latency_bench.py PEER [SECONDS] [FIFO_PRIORITY]
  (PYTHONPATH = the generated Python types dir : this dir; run as root)
"""

import json
import subprocess
import sys

import compassd_lcm_testing as t


def main():
    t.run_in_netns(sys.argv)
    peer = sys.argv[1]
    seconds = float(sys.argv[2]) if len(sys.argv) > 2 else 30.0
    fifo = sys.argv[3] if len(sys.argv) > 3 else "0"
    lcm = t.import_lcm()
    lc = lcm.LCM(t.DEFAULT_URL)
    received = [0]

    def on_heading(channel, data):
        received[0] += 1
    lc.subscribe("COMPASS_HEADING", on_heading).set_queue_capacity(100000)
    proc = subprocess.Popen([peer, "--url", t.DEFAULT_URL, "--count", str(int(seconds * 100)),
                             "--rate", "100", "--linger", "0", "--fifo", fifo],
                            stdout=subprocess.PIPE, text=True)
    while proc.poll() is None:
        lc.handle_timeout(50)
    stats = json.loads(proc.stdout.read().strip().splitlines()[-1])
    print("headings published %d, received by the subscriber %d" % (stats["headings"], received[0]))
    print("sample queued -> lcm_publish returned (us): p50 %(latency_p50_us)s  p90 %(latency_p90_us)s"
          "  p99 %(latency_p99_us)s  p99.9 %(latency_p999_us)s  max %(latency_max_us)s" % stats)
    print("  of which queue wait (us): p50 %(queue_wait_p50_us)s  p99 %(queue_wait_p99_us)s;"
          "  encode+send (us): p50 %(send_p50_us)s  p99 %(send_p99_us)s" % stats)
    print("(percentiles are histogram bucket upper edges: 1 us below 100 us, 10 us to 1 ms)")
    print(json.dumps(stats))


if __name__ == "__main__":
    main()
