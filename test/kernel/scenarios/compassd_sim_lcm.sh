# compassd runs inside the VM with its built-in simulated device and
# publishes over LCM on the VM's loopback (multicast route on lo); compassctl
# hears heading, calibration and status, and SIGTERM stops the daemon
# cleanly with its calibration saved. The plumbing every hardware scenario
# relies on, without any hardware.
# kernel: linux-6.1
# needs: compassd compassctl
# timeout: 120
cat > /etc/compassd/compassd.toml <<'TOML'
[sensor]
source = "sim"
[loop]
rate_hz = 50.0
[lcm]
url = "udpm://239.255.76.67:7667?ttl=0"
[persistence]
state_directory = "/var/lib/compassd"
save_interval_s = 1.0
TOML
compassd_start /etc/compassd/compassd.toml
wait_until 10 grep -q '"type":"status"' /tmp/watch.jsonl || fail "no status message"
wait_until 10 grep -q '"type":"calibration"' /tmp/watch.jsonl || fail "no calibration message"
s=$(last_msg status)
note "status: $s"
rate=$(echo "$s" | json_get loop_rate_hz)
num_le 40 "$rate" || fail "loop rate $rate Hz, configured 50 Hz"
compassctl status --json > /tmp/status.json; rc=$?
note "compassctl status exit $rc: $(head -c 300 /tmp/status.json)"
[ "$rc" -ne 2 ] || fail "compassctl status did not hear compassd"
compassd_stop
