# compassd polls real IIO drivers: mag3110 (drivers/iio/magnetometer/
# mag3110, 0x0e) and mxc4005 (0x15) on i2c-stub; the magnetometer is mounted
# rotated 90° about Z, which compassd's [frames] mag_mount_matrix undoes.
# The registers play gen_motion.py's motion — three turns while tilting ±35°
# with a hard-iron offset of (25, −40, 15) µT — then hold two orientations:
# the RLS calibration must converge to the offset (2 µT) and the published
# heading match the truth (3°) at both holds; SIGTERM saves the state.
# kernel: linux-6.1
# modules: i2c-stub i2c-dev mag3110 mxc4005
# needs: compassd compassctl
# prepare: gen_motion.py --mag mag3110 --accel mxc4005 --mag-mount 0,1,0,-1,0,0,0,0,1 --steps 300 --turns 3 --hold level:120:0:0 --hold tilted:250:20:-15 --hold-steps 40
# timeout: 240
mag3110_mxc4005_setup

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
motion_play /scenario/prepared.txt 0x0e 0x01 0x15 0x03 50
check_calibration 25 -40 15 2.0
compassd_stop
check_saved
