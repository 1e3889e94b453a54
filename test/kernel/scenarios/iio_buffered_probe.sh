# Buffered IIO capture from a real driver: mag3110 on i2c-stub, its
# triggered buffer driven by an hrtimer trigger (configfs, 6.12 kernel),
# scans read from /dev/iio:deviceN. Rewriting the data registers mid-capture
# changes the scans that follow — what compassd's buffered mode consumes.
# kernel: linux-6.12
# modules: i2c-stub i2c-dev mag3110 iio-trig-hrtimer
# timeout: 120
stub_load 0x0e
reg_set 0x0e 0x07 0xc4
reg_set 0x0e 0x00 0x07
reg_set 0x0e 0x01 0x01 0x2c 0xff 0x38 0x00 0x64   # X=300 Y=-200 Z=100
modprobe mag3110 || fail "modprobe mag3110"
dev_bind mag3110 0x0e
iio_wait mag3110
hrtimer_trigger compassd0 50
for c in x y z; do echo 1 > "$IIO/scan_elements/in_magn_${c}_en"; done
note "scan: x $(cat $IIO/scan_elements/in_magn_x_type), timestamp $(cat $IIO/scan_elements/in_timestamp_en 2>/dev/null)"
echo 0 > "$IIO/scan_elements/in_timestamp_en" 2>/dev/null
echo compassd0 > "$IIO/trigger/current_trigger" || fail "current_trigger"
echo 16 > "$IIO/buffer/length"
echo 1 > "$IIO/buffer/enable" || fail "buffer enable"
dev=/dev/${IIO##*/}
# 6-byte scans (3 × be16). Read 10 scans, then move the device.
dd if="$dev" of=/tmp/scan1 bs=6 count=10 2>/dev/null
reg_set 0x0e 0x01 0xfe 0x0c 0x00 0x10 0x02 0x00   # X=-500 Y=16 Z=512
sleep 0.3
dd if="$dev" of=/tmp/flush bs=96 count=1 2>/dev/null   # drop scans queued before the move
dd if="$dev" of=/tmp/scan2 bs=6 count=10 2>/dev/null
echo 0 > "$IIO/buffer/enable"
first=$(hexdump -v -e '6/1 "%02x" "\n"' /tmp/scan1 | head -n 1)
last=$(hexdump -v -e '6/1 "%02x" "\n"' /tmp/scan2 | tail -n 1)
expect_eq "first scan (x y z, be16)" "012cff380064" "$first"
expect_eq "scan after the move" "fe0c00100200" "$last"
expect_eq "scans captured" 60 "$(( $(wc -c < /tmp/scan1) ))"
