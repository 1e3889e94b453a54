# A real recording through a real driver: BROAD trial 03 (slow rotation over
# the whole sphere, real sensor noise and mild soft iron, a hard-iron offset
# of about (151.3, −86.3, 230.2) µT — the recording's truth_offset columns),
# every 20th sample written as mag3110 + mxc4005 register counts into
# i2c-stub while compassd polls the kernel drivers: the RLS offset must come
# within 3 µT of the truth (the README's "about 1 µT is as well as the data
# allows", plus the mag3110's 0.1 µT counts and subsampling).
# kernel: linux-6.1
# modules: i2c-stub i2c-dev mag3110 mxc4005
# needs: compassd compassctl
# prepare: gen_motion.py --mag mag3110 --accel mxc4005 --csv {shared}/data/broad/03_undisturbed_slow_rotation_C.csv --every 20
# timeout: 300
mag3110_mxc4005_setup

cat > /etc/compassd/compassd.toml <<'TOML'
[sensor]
source = "iio"
[sensor.iio]
magnetometer = "mag3110"
accelerometer = "mxc4005"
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
sleep 0.5
check_calibration 151.3 -86.3 230.2 3.0
compassd_stop
