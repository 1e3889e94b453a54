# compassd polls a real IIO driver: mag3110 (drivers/iio/magnetometer/
# mag3110) at 0x0e and mxc4005 at 0x15 on i2c-stub, the magnetometer mounted
# rotated 90° about Z (compassd's [frames] mag_mount_matrix undoes it). The
# registers play gen_motion.py's motion — three turns while tilting ±35°,
# with a hard-iron offset of (25, −40, 15) µT — then hold two orientations:
# the RLS calibration must converge to the offset and the published heading
# must match the truth at both holds.
# kernel: linux-6.1
# modules: i2c-stub i2c-dev mag3110 mxc4005
# needs: compassd compassctl
# prepare: gen_motion.py --mag mag3110 --mag-mount 0,1,0,-1,0,0,0,0,1 --steps 300 --turns 3 --hold level:120:0:0 --hold tilted:250:20:-15 --hold-steps 40
# timeout: 240
stub_load 0x0e,0x15
reg_set 0x0e 0x07 0xc4          # WHO_AM_I
reg_set 0x0e 0x00 0x07          # DR_STATUS: X, Y, Z data ready
modprobe mag3110 || fail "modprobe mag3110"
modprobe mxc4005 || fail "modprobe mxc4005"
first=$(grep -v '^#' /scenario/prepared.txt | head -n 1)
set -- $first
reg_set 0x0e 0x01 $3 $4 $5 $6 $7 $8
reg_set 0x15 0x03 $9 ${10} ${11} ${12} ${13} ${14}
dev_bind mag3110 0x0e
iio_wait mag3110
dev_bind mxc4005 0x15
iio_wait mxc4005

cat > /etc/compassd/compassd.toml <<'TOML'
[sensor]
source = "iio"
[sensor.iio]
magnetometer = "mag3110"
accelerometer = "mxc4005"
mode = "polled"
[loop]
rate_hz = 50.0
[frames]
mag_mount_matrix = [[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
[lcm]
url = "udpm://239.255.76.67:7667?ttl=0"
calibration_rate_hz = 5.0
status_rate_hz = 2.0
[persistence]
state_directory = "/var/lib/compassd"
save_interval_s = 1.0
TOML
compassd_start /etc/compassd/compassd.toml

on_hold() {
  compassd_alive
  sleep 0.3
  h=$(last_msg heading)
  got=$(echo "$h" | json_get magnetic_heading_deg)
  q=$(echo "$h" | json_get quality)
  st=$(echo "$h" | json_get calibration_state)
  err=$(angle_diff "$got" "$2")
  note "hold $1: truth ${2}°, compassd ${got}° (error ${err}°, quality $q, calibration $st)"
  [ "$q" = "good" ] || fail "hold $1: heading quality '$q', expected good: $h"
  num_le "$err" 3.0 || fail "hold $1: heading ${got}° is ${err}° from the truth ${2}° (limit 3°)"
}
motion_play /scenario/prepared.txt 0x0e 0x01 0x15 0x03 0.05

c=$(last_msg calibration)
note "calibration: $c"
off=$(echo "$c" | json_get offset_uT)
state=$(echo "$c" | json_get state)
[ "$state" = "calibrated" ] || fail "calibration state '$state', expected calibrated"
set -- $(echo "$off" | tr ',' ' ')
for pair in "x $1 25" "y $2 -40" "z $3 15"; do
  set -- $pair
  d=$(awk -v a="$2" -v b="$3" 'BEGIN { d = a - b; if (d < 0) d = -d; print d }')
  num_le "$d" 2.0 || fail "offset $1 = $2 µT, truth $3 µT (limit 2 µT)"
done
note "offset ($off) µT within 2 µT of the truth (25, -40, 15)"
compassd_stop
ls /var/lib/compassd | grep -q . || fail "no calibration saved in /var/lib/compassd after SIGTERM"
note "saved: $(ls /var/lib/compassd)"
