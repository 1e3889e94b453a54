#!/bin/bash
# compassd-vmtest-motion.service: plays the motion's "move" phase forever.
bus=$(cat /run/compassd-vmtest/bus)
while :; do
  /usr/local/bin/vm_i2c_player --bus "$bus" --mag 0x0e:0x01 --accel 0x15:0x03 --pause-ms 50 \
      --phase move /usr/lib/compassd-vmtest/motion.txt > /dev/null || sleep 1
done
