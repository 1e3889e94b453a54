# The magnetometer's kernel driver is unbound (delete_device) while compassd
# runs, then bound again: compassd must not crash, must publish the heading
# as invalid while the device is gone, recover by itself once it is back,
# and keep the calibration it had learnt (same offset, still calibrated).
# kernel: linux-6.1
# modules: i2c-stub i2c-dev mag3110 mxc4005
# needs: compassd compassctl
# prepare: gen_motion.py --mag mag3110 --accel mxc4005 --steps 240 --turns 2 --hold before:40:0:0 --hold-steps 40
# timeout: 240
mag3110_mxc4005_setup

cat > /etc/compassd/compassd.toml <<'TOML'
[sensor]
source = "iio"
[sensor.iio]
magnetometer = "mag3110"
accelerometer = "mxc4005"
[sensor.faults]
retry_initial_ms = 100
retry_max_ms = 500
[loop]
rate_hz = 50.0
[lcm]
url = "udpm://239.255.76.67:7667?ttl=0"
calibration_rate_hz = 5.0
status_rate_hz = 2.0
[persistence]
state_directory = "/var/lib/compassd"
TOML
compassd_start /etc/compassd/compassd.toml
motion_play /scenario/prepared.txt 0x0e 0x01 0x15 0x03 50
check_calibration 25 -40 15 2.0
before=$(last_msg calibration | json_get offset_uT)

# Keep the device "held" (fresh noise-free but varying readings are not
# needed while it is gone). Unbind the magnetometer's driver.
mark=$(wc -l < /tmp/watch.jsonl)
dev_unbind 0x0e
note "mag3110 unbound"
sleep 2
compassd_alive
tail -n +$((mark + 1)) /tmp/watch.jsonl > /tmp/unbound.jsonl
grep '"type":"status"' /tmp/unbound.jsonl | grep -q '"sensor_ok":false' ||
  fail "no status with sensor_ok=false in the 2 s after the magnetometer vanished: $(grep '"type":"status"' /tmp/unbound.jsonl | tail -n 1)"
h=$(grep '"type":"heading"' /tmp/unbound.jsonl | tail -n 1)
note "while unbound: ${h:-no heading published}"
if [ -n "$h" ]; then
  [ "$(echo "$h" | json_get quality)" = "invalid" ] ||
    fail "heading still '$(echo "$h" | json_get quality)' 2 s after the magnetometer vanished: $h"
fi
note "compassd alive; status says sensor_ok=false; heading ${h:+invalid}${h:-not published}"

# Bind it again (it may come back as another iio:deviceN) and keep the
# device held at the same orientation (the hold's noisy steps: no two
# readings identical, so nothing looks stuck).
dev_bind mag3110 0x0e
iio_wait mag3110
note "mag3110 bound again as $IIO"
mark=$(wc -l < /tmp/watch.jsonl)
play_hold() {
  vm_i2c_player --bus "$STUB_BUS" --mag 0x0e:0x01 --accel 0x15:0x03 --pause-ms 50 \
      --phase hold:before /scenario/prepared.txt > /tmp/play.out || fail "vm_i2c_player: $(cat /tmp/play.out)"
}
ok=0
for round in 1 2 3; do
  play_hold
  if tail -n +$((mark + 1)) /tmp/watch.jsonl | grep '"type":"heading"' | tail -n 1 |
       grep -q '"quality":"good"'; then
    ok=1; break
  fi
done
compassd_alive
[ "$ok" = 1 ] || fail "heading not valid again within 3 held passes after re-binding: $(last_msg heading)"
note "heading valid again after re-bind: $(last_msg heading | json_get magnetic_heading_deg)°"
play_hold
check_hold after 40
sleep 0.5
after=$(last_msg calibration | json_get offset_uT)
note "offset before unbind ($before), after re-bind ($after)"
echo "$before $after" | tr ',' ' ' | awk '{ for (i = 1; i <= 3; ++i) { d = $i - $(i + 3); if (d < 0) d = -d; if (d > 0.5) exit 1 } }' ||
  fail "calibration changed across the unbind: ($before) -> ($after)"
check_calibration 25 -40 15 2.0
compassd_stop
