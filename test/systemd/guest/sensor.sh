#!/bin/bash
# compassd-vmtest-sensor.service: the board's sensors on i2c-stub (see the unit).
. /usr/lib/compassd-vmtest/vmlib.sh
mkdir -p /run/compassd-vmtest
motion=/usr/lib/compassd-vmtest/motion.txt
stub_load 0x0e,0x15
reg_set 0x0e 0x07 0xc4          # mag3110 WHO_AM_I
reg_set 0x0e 0x00 0x07          # DR_STATUS: X, Y, Z data ready
preload_first_step "$motion" 0x0e 0x01 0x15 0x03 2>/dev/null  # (grep | head: EPIPE noise)
modprobe mag3110 || fail "modprobe mag3110"
modprobe mxc4005 || fail "modprobe mxc4005"
dev_bind mag3110 0x0e
iio_wait mag3110
MAG=$IIO
dev_bind mxc4005 0x15
iio_wait mxc4005
udevadm settle --timeout=30
echo "$STUB_BUS" > /run/compassd-vmtest/bus
ip link set lo up
ip link set lo multicast on
ip route add 224.0.0.0/4 dev lo 2>/dev/null || true
# What is on disk before compassd starts (the reboot and power-cut checks).
if [ -e /var/lib/private/compassd/calibration.state ]; then
  cp /var/lib/private/compassd/calibration.state /run/compassd-vmtest/state-at-boot
fi
ls -la /var/lib/private/compassd/ > /run/compassd-vmtest/state-dir-at-boot 2>&1 || true
note "sensors ready on i2c-$STUB_BUS: mag3110 $MAG, mxc4005 $IIO"
