# compassd polls real IIO drivers: hmc5883l (drivers/iio/magnetometer/
# hmc5843_i2c, 0x1e) and mxc4005 (0x15) on i2c-stub; the magnetometer is
# mounted rotated 90° about Z, which compassd's [frames] mag_mount_matrix
# undoes. The registers hold the datasheet counts (1090 LSB/gauss, the
# driver's default gain) of gen_motion.py's motion — three turns while
# tilting ±35° with a hard-iron offset of (25, −40, 15) µT — then two holds:
# the RLS calibration must converge to the offset (2 µT) and the heading
# match the truth (3°). Note: the kernel driver's in_magn_scale for this chip
# is 100× smaller than the datasheet's gauss per count (hmc5883l_regval_to_
# nanoscale = 1e7/gain as nano-units); compassd must cope with that.
# kernel: linux-6.1
# modules: i2c-stub i2c-dev hmc5843_i2c mxc4005
# needs: compassd compassctl
# prepare: gen_motion.py --mag hmc5883l --mag-gain-index 1 --accel mxc4005 --mag-mount 0,1,0,-1,0,0,0,0,1 --steps 300 --turns 3 --hold level:120:0:0 --hold tilted:250:20:-15 --hold-steps 40
# timeout: 240
stub_load 0x1e,0x15
reg_set 0x1e 0x0a 0x48 0x34 0x33   # identification 'H' '4' '3'
reg_set 0x1e 0x09 0x01             # status: data ready
preload_first_step /scenario/prepared.txt 0x1e 0x03 0x15 0x03
modprobe hmc5843_i2c || fail "modprobe hmc5843_i2c"
modprobe mxc4005 || fail "modprobe mxc4005"
dev_bind hmc5883l 0x1e
iio_wait hmc5883l
dev_bind mxc4005 0x15
iio_wait mxc4005
note "hmc5883l scale $(cat $(iio_find hmc5883l)/in_magn_scale) gauss/count"

cat > /etc/compassd/compassd.toml <<'TOML'
[sensor]
source = "iio"
[sensor.iio]
magnetometer = "hmc5883l"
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
motion_play /scenario/prepared.txt 0x1e 0x03 0x15 0x03 50
check_calibration 25 -40 15 2.0
compassd_stop
check_saved
