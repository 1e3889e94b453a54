# compassd's own userspace chip drivers over i2c-dev, no kernel driver
# bound: a QMC5883L (0x0d) and an MPU-6050 (0x68) on i2c-stub (SMBus byte
# and I²C block transfers, what the drivers use). The registers play
# gen_motion.py's motion (datasheet counts: 3000 LSB/gauss at ±8 G, 16384
# LSB/g) with a hard-iron offset of (25, −40, 15) µT and the magnetometer
# mounted rotated 180° about X (upside down); calibration must converge
# (2 µT) and the heading match the truth (3°) at both holds.
# kernel: linux-6.1
# modules: i2c-stub i2c-dev
# needs: compassd compassctl
# prepare: gen_motion.py --mag qmc5883l --mag-gain-index 1 --accel mpu6050 --mag-mount 1,0,0,0,-1,0,0,0,-1 --steps 300 --turns 3 --hold level:75:0:0 --hold tilted:300:-25:10 --hold-steps 40
# timeout: 240
stub_load 0x0d,0x68
reg_set 0x0d 0x0d 0xff     # QMC5883L chip ID
reg_set 0x0d 0x06 0x01     # status: data ready
reg_set 0x68 0x75 0x68     # MPU-6050 WHO_AM_I
reg_set 0x68 0x3a 0x01     # INT_STATUS: data ready
preload_first_step /scenario/prepared.txt 0x0d 0x00 0x68 0x3b

cat > /etc/compassd/compassd.toml <<TOML
[sensor]
source = "i2c"
[sensor.i2c]
bus = "/dev/i2c-$STUB_BUS"
magnetometer_chip = "qmc5883l"
accelerometer_chip = "mpu6050"
[loop]
rate_hz = 50.0
[frames]
mag_mount_matrix = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]
[lcm]
url = "udpm://239.255.76.67:7667?ttl=0"
calibration_rate_hz = 5.0
status_rate_hz = 2.0
[persistence]
state_directory = "/var/lib/compassd"
save_interval_s = 1.0
TOML
compassd_start /etc/compassd/compassd.toml
motion_play /scenario/prepared.txt 0x0d 0x00 0x68 0x3b 50
check_calibration 25 -40 15 2.0
compassd_stop
check_saved
