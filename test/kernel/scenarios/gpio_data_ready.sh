# Data-ready wake-up from a real GPIO character device: gpio-sim (built out
# of tree) line 3 is the QMC5883L's DRDY pin; each motion step writes the
# registers and then pulses the line (pull-up, pull-down), and compassd,
# configured with [sensor.data_ready] on that line, must sample on the
# edges: about one sample per pulse (not the 50 Hz timer), calibration
# converged and the heading right at the holds.
# kernel: linux-6.1
# modules: i2c-stub i2c-dev configfs
# needs: compassd compassctl gpio-sim
# prepare: gen_motion.py --mag qmc5883l --accel mpu6050 --steps 240 --turns 2 --hold level:200:0:0 --hold-steps 40
# timeout: 240
gpiosim_setup 8 compassd-drdy
gpiosim_pull 3 down
stub_load 0x0d,0x68
reg_set 0x0d 0x0d 0xff
reg_set 0x0d 0x06 0x01
reg_set 0x68 0x75 0x68
reg_set 0x68 0x3a 0x01
preload_first_step /scenario/prepared.txt 0x0d 0x00 0x68 0x3b

cat > /etc/compassd/compassd.toml <<TOML
[sensor]
source = "i2c"
[sensor.i2c]
bus = "/dev/i2c-$STUB_BUS"
magnetometer_chip = "qmc5883l"
accelerometer_chip = "mpu6050"
[sensor.data_ready]
gpio_chip = "$GPIOSIM_CHIP"
line = 3
edge = "rising"
timeout_ms = 2000
[loop]
rate_hz = 50.0
[lcm]
url = "udpm://239.255.76.67:7667?ttl=0"
calibration_rate_hz = 5.0
status_rate_hz = 2.0
[persistence]
state_directory = "/var/lib/compassd"
TOML
compassd --check-config /etc/compassd/compassd.toml || fail "config rejected"
compassd --config /etc/compassd/compassd.toml --foreground > /tmp/compassd.log 2>&1 &
COMPASSD_PID=$!
compassctl watch --json --rate 0 --timeout 30 > /tmp/watch.jsonl 2>/tmp/watch.err &
WATCH_PID=$!
# Edges start the samples: nothing is published until the first pulse
# (or the 2 s data-ready timeout).
sleep 1
pulse() { gpiosim_pull 3 up; gpiosim_pull 3 down; }
pulse
wait_until 20 grep -q '"type":"heading"' /tmp/watch.jsonl ||
  { cat /tmp/compassd.log /tmp/watch.err; fail "no heading message from compassd"; }
wait_until 10 grep -q '"type":"status"' /tmp/watch.jsonl || fail "no status message from compassd"
s0=$(last_msg status | json_get samples)
t0=$(now_ms)
motion_play /scenario/prepared.txt 0x0d 0x00 0x68 0x3b 50 "$GPIOSIM_SYSFS/sim_gpio3/pull"
elapsed=$(( $(now_ms) - t0 ))
sleep 0.6
s1=$(last_msg status | json_get samples)
[ -n "$s0" ] && [ -n "$s1" ] || fail "no status messages with a sample count"
got=$((s1 - s0))
pulses=$MOTION_STEPS
note "$pulses pulses in $elapsed ms; compassd took $got samples (its 50 Hz timer alone would take $((elapsed / 20)))"
# Each pulse wakes the loop once; allow for the status messages' granularity.
[ "$got" -ge $((pulses * 8 / 10)) ] && [ "$got" -le $((pulses * 12 / 10 + 5)) ] ||
  fail "compassd took $got samples for $pulses data-ready edges (expected one per edge)"
check_calibration 25 -40 15 2.0
compassd_stop
