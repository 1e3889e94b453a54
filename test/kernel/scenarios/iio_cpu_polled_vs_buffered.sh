# Benchmark, not a correctness gate (label kernel-bench, not run by
# `ctest -L kernel`): compassd's CPU time at [loop] rate_hz = 100 on the
# mag3110 IIO driver (+ mxc4005 polled), ~15 s in polled mode, then ~15 s in
# buffered mode (hrtimer trigger at 100 Hz that compassd creates). The
# registers hold one static reading (stuck detection off), so both modes do
# the same work per sample. CPU = Δ(utime + stime) of /proc/<pid>/stat over
# the window, in % of one vCPU. Under TCG every instruction is emulated, so
# the absolute numbers are inflated many times over real hardware; only the
# polled/buffered ratio means anything. Pass = both modes published "good"
# headings; the CPU numbers are reported (COMPASSD-CPU: line), not asserted.
# kernel: linux-6.12
# modules: i2c-stub i2c-dev mag3110 mxc4005 iio-trig-hrtimer
# needs: compassd compassctl
# prepare: gen_motion.py --mag mag3110 --accel mxc4005 --steps 1 --turns 0
# timeout: 200
WINDOW_S=15
mag3110_mxc4005_setup iio-trig-hrtimer
CLK_TCK=$(getconf CLK_TCK 2>/dev/null) || CLK_TCK=100
[ -n "$CLK_TCK" ] || CLK_TCK=100

# write_config MODE EXTRA_IIO_LINES
write_config() {
  cat > /etc/compassd/compassd.toml <<TOML
[sensor]
source = "iio"
[sensor.iio]
magnetometer = "mag3110"
accelerometer = "mxc4005"
mode = "$1"
$2
[sensor.faults]
stuck_after_s = 0.0
[loop]
rate_hz = 100.0
[lcm]
url = "udpm://239.255.76.67:7667?ttl=0"
calibration_rate_hz = 5.0
status_rate_hz = 2.0
[persistence]
state_directory = "/var/lib/compassd"
TOML
}
# cpu_ticks PID — utime + stime (fields 14, 15; comm has no spaces here).
cpu_ticks() { awk '{ print $14 + $15 }' "/proc/$1/stat"; }
# measure MODE — runs one window on the started daemon; sets CPU_PCT.
measure() {
  sleep 2                                   # settle past start-up
  _t0=$(now_ms); _c0=$(cpu_ticks "$COMPASSD_PID")
  _h0=$(grep -c '"type":"heading"' /tmp/watch.jsonl)
  sleep "$WINDOW_S"
  _t1=$(now_ms); _c1=$(cpu_ticks "$COMPASSD_PID")
  _h1=$(grep -c '"type":"heading"' /tmp/watch.jsonl)
  compassd_alive
  CPU_PCT=$(awk -v c=$((_c1 - _c0)) -v hz="$CLK_TCK" -v ms=$((_t1 - _t0)) \
      'BEGIN { printf "%.1f\n", 100.0 * c / hz / (ms / 1000.0) }')
  _rate=$(last_msg status | json_get loop_rate_hz)
  _m=$(last_msg heading)
  _q=$(echo "$_m" | json_get quality)
  note "$1: $((_c1 - _c0)) ticks (CLK_TCK $CLK_TCK) in $((_t1 - _t0)) ms = $CPU_PCT % of one vCPU; $((_h1 - _h0)) headings heard; loop rate $_rate Hz"
  [ $((_h1 - _h0)) -gt 0 ] || fail "$1: no heading published during the window"
  [ "$_q" = "good" ] || fail "$1: newest heading quality '$_q', expected good: $_m"
}

write_config polled ""
compassd_start /etc/compassd/compassd.toml
measure polled
POLLED=$CPU_PCT
compassd_stop

write_config buffered 'trigger = "hrtimer:compassd"
sampling_frequency_hz = 100.0
buffer_length = 64
watermark = 1'
compassd_start /etc/compassd/compassd.toml
expect_eq "mag3110 current_trigger" compassd "$(cat $MAG/trigger/current_trigger)"
measure buffered
BUFFERED=$CPU_PCT
compassd_stop

echo "COMPASSD-CPU: polled $POLLED % buffered $BUFFERED % (of one vCPU, TCG: emulation inflates the absolute numbers)"
