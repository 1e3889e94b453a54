# Real kernel IIO drivers probe on i2c-stub and read what the registers say:
# hmc5883l (drivers/iio/magnetometer/hmc5843_i2c) at 0x1e and the mxc4005
# accelerometer at 0x15. Rewriting the data registers changes the next sysfs
# read: the mechanism every compassd IIO scenario uses to move the device.
# kernel: linux-6.1
# modules: i2c-stub i2c-dev hmc5843_i2c mxc4005
# timeout: 90
stub_load 0x1e,0x15

# HMC5883L: identification 'H' '4' '3', status RDY, data X=+300 Z=-200 Y=+100
# (big-endian, order X Z Y on the 5883 family).
reg_set 0x1e 0x0a 0x48 0x34 0x33
reg_set 0x1e 0x09 0x01
reg_set 0x1e 0x03 0x01 0x2c 0xff 0x38 0x00 0x64
modprobe hmc5843_i2c || fail "modprobe hmc5843_i2c"
dev_bind hmc5883l 0x1e
iio_wait hmc5883l
MAG=$IIO
note "hmc5883l bound as $MAG"
expect_eq "hmc5883l in_magn_x_raw" 300 "$(cat $MAG/in_magn_x_raw)"
expect_eq "hmc5883l in_magn_y_raw" 100 "$(cat $MAG/in_magn_y_raw)"
expect_eq "hmc5883l in_magn_z_raw" -200 "$(cat $MAG/in_magn_z_raw)"
# Gain register B = 0x20 (gain 1, 1090 LSB/G) after the driver's init.
expect_eq "hmc5883l in_magn_scale" 0.000009174 "$(cat $MAG/in_magn_scale)"
[ -r "$MAG/in_mount_matrix" ] || fail "no in_mount_matrix in $MAG"
note "mount matrix: $(cat $MAG/in_mount_matrix)"

# The device moves: new registers, new reading.
reg_set 0x1e 0x03 0xfe 0x0c 0x00 0x10 0x02 0x00
expect_eq "hmc5883l in_magn_x_raw after move" -500 "$(cat $MAG/in_magn_x_raw)"
expect_eq "hmc5883l in_magn_y_raw after move" 512 "$(cat $MAG/in_magn_y_raw)"
expect_eq "hmc5883l in_magn_z_raw after move" 16 "$(cat $MAG/in_magn_z_raw)"

# MXC4005: 12-bit left-aligned big-endian; 1 g = 1024 LSB at +-2 g.
# X=0, Y=0, Z=+1024 (face up, +9.81 on Z).
reg_set 0x15 0x03 0x00 0x00 0x00 0x00 0x40 0x00
modprobe mxc4005 || fail "modprobe mxc4005"
dev_bind mxc4005 0x15
iio_wait mxc4005
ACC=$IIO
expect_eq "mxc4005 in_accel_z_raw" 1024 "$(cat $ACC/in_accel_z_raw)"
expect_eq "mxc4005 in_accel_x_raw" 0 "$(cat $ACC/in_accel_x_raw)"
reg_set 0x15 0x03 0xc0 0x00
expect_eq "mxc4005 in_accel_x_raw after tilt" -1024 "$(cat $ACC/in_accel_x_raw)"
note "mxc4005 scale $(cat $ACC/in_accel_scale)"

# Unbind and re-bind: the device disappears and comes back readable.
dev_unbind 0x1e
iio_find hmc5883l >/dev/null && fail "hmc5883l still present after delete_device"
dev_bind hmc5883l 0x1e
iio_wait hmc5883l
expect_eq "hmc5883l in_magn_x_raw after re-bind" -500 "$(cat $IIO/in_magn_x_raw)"
