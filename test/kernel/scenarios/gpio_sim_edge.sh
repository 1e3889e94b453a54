# gpio-sim (built out of tree from Debian's linux-source against the matching
# linux-headers) gives a real GPIO character device whose line level a test
# sets through sysfs: each pull-up is a real rising edge that libgpiod's
# gpiomon sees — the data-ready mechanism compassd's GPIO wake-up uses.
# kernel: linux-6.1
# modules: configfs
# needs: gpio-sim
# timeout: 90
gpiosim_setup 8 compassd-drdy
gpiosim_pull 3 down
expect_eq "line 3 level after pull-down" 0 "$(gpioget $GPIOSIM_CHIP 3)"
gpiomon --num-events=3 --rising-edge --format='%e %o' "$GPIOSIM_CHIP" 3 > /tmp/events &
mon=$!
sleep 0.5
t0=$(now_ms)
for i in 1 2 3; do
  gpiosim_pull 3 up
  sleep 0.1
  gpiosim_pull 3 down
  sleep 0.1
done
wait_until 5 sh -c "! kill -0 $mon" || { kill $mon; fail "gpiomon saw $(wc -l < /tmp/events) of 3 rising edges"; }
note "3 edges in $(( $(now_ms) - t0 )) ms"
expect_eq "rising edges seen by gpiomon" "1 3
1 3
1 3" "$(cat /tmp/events)"
expect_eq "line 3 level after pull-up" 1 "$(gpiosim_pull 3 up; gpioget $GPIOSIM_CHIP 3)"
