# compassd in IIO buffered mode on the 6.12 kernel: the mag3110's triggered
# buffer (/dev/iio:deviceN scans) is driven by an hrtimer trigger that
# compassd creates itself through configfs ([sensor.iio] trigger =
# "hrtimer:compassd", 40 Hz); the mxc4005 accelerometer is polled beside it.
# The registers play gen_motion.py's motion: calibration must converge (2 µT)
# and the heading match the truth (3°) at the holds; on SIGTERM compassd
# removes the trigger it created.
# kernel: linux-6.12
# modules: i2c-stub i2c-dev mag3110 mxc4005 iio-trig-hrtimer
# needs: compassd compassctl
# prepare: gen_motion.py --mag mag3110 --accel mxc4005 --steps 300 --turns 3 --hold level:330:0:0 --hold tilted:45:-20:25 --hold-steps 40
# timeout: 240
mag3110_mxc4005_setup iio-trig-hrtimer

cat > /etc/compassd/compassd.toml <<'TOML'
[sensor]
source = "iio"
[sensor.iio]
magnetometer = "mag3110"
accelerometer = "mxc4005"
mode = "buffered"
trigger = "hrtimer:compassd"
sampling_frequency_hz = 40.0
buffer_length = 64
watermark = 1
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
[ -d /sys/kernel/config/iio/triggers/hrtimer/compassd ] || fail "compassd did not create the hrtimer trigger"
expect_eq "mag3110 current_trigger" compassd "$(cat $MAG/trigger/current_trigger)"
expect_eq "mag3110 buffer enabled" 1 "$(cat $MAG/buffer/enable)"
motion_play /scenario/prepared.txt 0x0e 0x01 0x15 0x03 50
rate=$(last_msg status | json_get loop_rate_hz)
note "loop rate $rate Hz (trigger 40 Hz)"
check_calibration 25 -40 15 2.0
compassd_stop
[ -d /sys/kernel/config/iio/triggers/hrtimer/compassd ] && fail "hrtimer trigger left behind after SIGTERM"
expect_eq "mag3110 buffer after stop" 0 "$(cat $MAG/buffer/enable)"
