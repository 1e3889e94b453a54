# vmlib.sh — shell helpers for compassd VM scenarios (busybox sh, sourced by
# /init before the scenario). Every assertion names what it expected and
# what it saw; `fail` ends the scenario with a non-zero status.

# Debian's busybox-static runs its own applets in-process before any PATH
# look-up (standalone shell), so the real tools the harness packs are
# reached through functions: i2c-tools, and mawk (busybox awk has no math).
awk() { /usr/bin/awk "$@"; }
i2cset() { /usr/sbin/i2cset "$@"; }
i2cget() { /usr/sbin/i2cget "$@"; }
i2cdetect() { /usr/sbin/i2cdetect "$@"; }
i2cdump() { /usr/sbin/i2cdump "$@"; }
i2ctransfer() { /usr/sbin/i2ctransfer "$@"; }

note() { echo "scenario: $*"; }
fail() {
  if [ -s /tmp/compassd.log ]; then
    echo "scenario: compassd log (last 30 lines):"; tail -n 30 /tmp/compassd.log | sed 's/^/  compassd| /'
  fi
  echo "scenario: FAIL: $*"; exit 1
}

# uptime in milliseconds (for timing notes)
now_ms() { awk '{ printf "%d\n", $1 * 1000 }' /proc/uptime; }

# wait_until SECONDS CMD... — retries CMD every 0.1 s until it succeeds.
wait_until() {
  _limit=$(( $1 * 10 )); shift
  _i=0
  while ! "$@" >/dev/null 2>&1; do
    _i=$((_i + 1))
    [ "$_i" -ge "$_limit" ] && return 1
    sleep 0.1
  done
  return 0
}

# stub_load ADDR[,ADDR...] — loads i2c-stub with chips at those 7-bit
# addresses (full SMBus functionality) and i2c-dev; sets STUB_BUS to the
# adapter's number and STUB_SYSFS to its sysfs directory.
stub_load() {
  modprobe i2c-stub chip_addr="$1" functionality=0xffffffff ||
    fail "modprobe i2c-stub chip_addr=$1 failed"
  modprobe i2c-dev || fail "modprobe i2c-dev failed"
  STUB_BUS=
  for a in /sys/bus/i2c/devices/i2c-*; do
    if grep -q "SMBus stub driver" "$a/name" 2>/dev/null; then
      STUB_BUS=${a##*/i2c-}
      STUB_SYSFS=$a
    fi
  done
  [ -n "$STUB_BUS" ] || fail "no i2c-stub adapter in /sys/bus/i2c/devices"
  wait_until 5 test -c "/dev/i2c-$STUB_BUS" || fail "/dev/i2c-$STUB_BUS missing"
  note "i2c-stub on bus $STUB_BUS (/dev/i2c-$STUB_BUS), chips $1"
}

# reg_set ADDR REG VALUE [VALUE...] — one byte, or an I2C block write.
reg_set() {
  _a=$1 _r=$2; shift 2
  if [ "$#" -eq 1 ]; then
    i2cset -f -y "$STUB_BUS" "$_a" "$_r" "$1" b || fail "i2cset $_a $_r $1"
  else
    i2cset -f -y "$STUB_BUS" "$_a" "$_r" "$@" i || fail "i2cset block $_a $_r $*"
  fi
}
reg_get() { i2cget -f -y "$STUB_BUS" "$1" "$2" b; }

# dev_bind DRIVER-NAME ADDR / dev_unbind ADDR — instantiate / delete a client.
dev_bind() {
  echo "$1 $2" > "$STUB_SYSFS/new_device" || fail "new_device $1 $2"
}
dev_unbind() {
  echo "$1" > "$STUB_SYSFS/delete_device" || fail "delete_device $1"
}

# iio_find NAME — prints the sysfs dir of the IIO device called NAME.
iio_find() {
  for d in /sys/bus/iio/devices/iio:device*; do
    [ "$(cat "$d/name" 2>/dev/null)" = "$1" ] && { echo "$d"; return 0; }
  done
  return 1
}
# iio_wait NAME — waits up to 5 s for it and sets IIO to its directory.
iio_wait() {
  wait_until 5 iio_find "$1" || fail "no IIO device named '$1' after binding (dmesg: $(dmesg | tail -n 3))"
  IIO=$(iio_find "$1")
}

# The mag3110 (0x0e) + mxc4005 (0x15) pair most IIO scenarios use: both on
# i2c-stub with the magnetometer's ID and data-ready registers set and the
# first step of /scenario/prepared.txt preloaded, the drivers loaded (plus
# any extra modules given as arguments, e.g. iio-trig-hrtimer) and bound.
# Sets MAG to the magnetometer's IIO directory; IIO ends as the
# accelerometer's.
mag3110_mxc4005_setup() {
  stub_load 0x0e,0x15
  reg_set 0x0e 0x07 0xc4          # WHO_AM_I
  reg_set 0x0e 0x00 0x07          # DR_STATUS: X, Y, Z data ready
  preload_first_step /scenario/prepared.txt 0x0e 0x01 0x15 0x03
  modprobe mag3110 || fail "modprobe mag3110"
  modprobe mxc4005 || fail "modprobe mxc4005"
  for module in "$@"; do
    modprobe "$module" || fail "modprobe $module"
  done
  dev_bind mag3110 0x0e
  iio_wait mag3110
  MAG=$IIO
  dev_bind mxc4005 0x15
  iio_wait mxc4005
}

# expect_eq WHAT EXPECTED ACTUAL
expect_eq() {
  [ "$2" = "$3" ] || fail "$1: expected '$2', got '$3'"
  note "ok: $1 = $3"
}

# gpiosim_setup LINES [LABEL] — creates and enables one gpio-sim chip (one
# bank of LINES lines) through configfs; sets GPIOSIM_CHIP (gpiochipN, the
# /dev name libgpiod opens) and GPIOSIM_SYSFS (the dir holding sim_gpioK/pull).
gpiosim_setup() {
  modprobe gpio-sim || fail "modprobe gpio-sim (out-of-tree build)"
  _cfg=/sys/kernel/config/gpio-sim/compassd
  mkdir "$_cfg" && mkdir "$_cfg/bank0" || fail "mkdir $_cfg/bank0 (configfs mounted?)"
  echo "$1" > "$_cfg/bank0/num_lines"
  [ -n "$2" ] && echo "$2" > "$_cfg/bank0/label"
  echo 1 > "$_cfg/live" || fail "gpio-sim: enabling $_cfg failed"
  GPIOSIM_CHIP=$(cat "$_cfg/bank0/chip_name")
  GPIOSIM_SYSFS=/sys/devices/platform/$(cat "$_cfg/dev_name")/$GPIOSIM_CHIP
  wait_until 5 test -c "/dev/$GPIOSIM_CHIP" || fail "/dev/$GPIOSIM_CHIP missing"
  note "gpio-sim: $GPIOSIM_CHIP with $1 lines ($GPIOSIM_SYSFS)"
}
# gpiosim_pull LINE up|down — drives the simulated line's input level.
gpiosim_pull() {
  echo "pull-$2" > "$GPIOSIM_SYSFS/sim_gpio$1/pull" || fail "gpio-sim pull $1 $2"
}

# ---- compassd ---------------------------------------------------------------
# json_get KEY — the value of "KEY" in the JSON object on stdin (numbers,
# booleans, strings without quotes; arrays as "a,b,c").
json_get() {
  sed -n "s/.*\"$1\":\(\[[^]]*\]\|\"[^\"]*\"\|[^,}]*\).*/\1/p" | tr -d '[]"'
}
# angle_diff A B — |A − B| wrapped to [0, 180].
angle_diff() { awk -v a="$1" -v b="$2" 'BEGIN { d = a - b; while (d > 180) d -= 360; while (d < -180) d += 360; if (d < 0) d = -d; printf "%.2f\n", d }'; }
# num_le A B — true when A <= B (floats).
num_le() { awk -v a="$1" -v b="$2" 'BEGIN { exit !(a <= b) }'; }

# compassd_start CONFIG — starts the daemon in the background (COMPASSD_PID),
# its log in /tmp/compassd.log, and a compassctl watch --json recorder
# (WATCH_PID) writing every message to /tmp/watch.jsonl.
compassd_start() {
  compassd --check-config "$1" || fail "compassd --check-config $1 rejected the scenario's config"
  compassd --config "$1" --foreground > /tmp/compassd.log 2>&1 &
  COMPASSD_PID=$!
  compassctl watch --json --rate 0 --timeout 30 > /tmp/watch.jsonl 2>/tmp/watch.err &
  WATCH_PID=$!
  wait_until 20 grep -q '"type":"heading"' /tmp/watch.jsonl ||
    { cat /tmp/compassd.log /tmp/watch.err; fail "no heading message from compassd within 20 s"; }
  note "compassd running (pid $COMPASSD_PID), publishing headings"
}
# compassd_stop — SIGTERM (saves the calibration), expects exit status 0.
compassd_stop() {
  kill "$WATCH_PID" 2>/dev/null
  kill -TERM "$COMPASSD_PID"
  wait "$COMPASSD_PID"
  _rc=$?
  note "compassd log:"; sed 's/^/  compassd| /' /tmp/compassd.log | tail -n 40
  [ "$_rc" -eq 0 ] || fail "compassd exited with status $_rc after SIGTERM"
}
compassd_alive() { kill -0 "$COMPASSD_PID" 2>/dev/null || { cat /tmp/compassd.log; fail "compassd died"; }; }
# last_msg TYPE — the newest recorded message of that type.
last_msg() { grep "\"type\":\"$1\"" /tmp/watch.jsonl | tail -n 1; }

# motion_play FILE MAG_ADDR MAG_REG ACC_ADDR ACC_REG [PAUSE_MS] [PULSE_PATH]
# Plays gen_motion.py's output with vm_i2c_player (one process per phase):
# each step's 6 magnetometer bytes go to MAG_REG.. of MAG_ADDR, its 6
# accelerometer bytes to ACC_REG.. of ACC_ADDR, PAUSE_MS (default 50)
# between steps; with PULSE_PATH (a gpio-sim line's pull attribute) one
# rising edge per step; MOTION_STEPS counts the steps played. After each "hold:NAME" phase the function
# `on_hold NAME TRUTH_HEADING` runs (check_hold unless the scenario
# redefines it).
MOTION_STEPS=0
motion_play() {
  note "motion: $(head -n 1 "$1")"
  for _ph in $(grep -v '^#' "$1" | cut -d' ' -f1 | uniq); do
    vm_i2c_player --bus "$STUB_BUS" --mag "$2:$3" --accel "$4:$5" --pause-ms "${6:-50}" \
        --phase "$_ph" ${7:+--pulse "$7"} "$1" > /tmp/play.out ||
      fail "vm_i2c_player failed in phase $_ph: $(cat /tmp/play.out)"
    note "motion $_ph: $(cat /tmp/play.out)"
    MOTION_STEPS=$((MOTION_STEPS + $(sed -n 's/^played \([0-9]*\) steps.*/\1/p' /tmp/play.out)))
    case "$_ph" in
      hold:*) on_hold "${_ph#hold:}" "$(sed -n 's/.*last truth //p' /tmp/play.out)" ;;
    esac
  done
}

# hrtimer_trigger NAME HZ — creates an IIO hrtimer trigger through configfs
# (iio-trig-hrtimer, 6.12 kernel) ticking at HZ; sets TRIGGER to its sysfs dir.
hrtimer_trigger() {
  modprobe iio-trig-hrtimer || fail "modprobe iio-trig-hrtimer (a 6.12 kernel has it, 6.1 does not)"
  mkdir "/sys/kernel/config/iio/triggers/hrtimer/$1" ||
    fail "mkdir /sys/kernel/config/iio/triggers/hrtimer/$1 (configfs mounted?)"
  TRIGGER=
  for t in /sys/bus/iio/devices/trigger*; do
    [ "$(cat "$t/name")" = "$1" ] && TRIGGER=$t
  done
  [ -n "$TRIGGER" ] || fail "hrtimer trigger $1 not listed in /sys/bus/iio/devices"
  echo "$2" > "$TRIGGER/sampling_frequency" || fail "setting $TRIGGER/sampling_frequency"
  note "hrtimer trigger $1 at $(cat "$TRIGGER/sampling_frequency") Hz ($TRIGGER)"
}

# check_hold NAME TRUTH_DEG [LIMIT_DEG] — the newest published heading must
# be valid ("good") and within LIMIT (default 3°) of the truth. The default
# on_hold of motion_play.
HOLD_LIMIT_DEG=3.0
# Judged on the newest heading published while the hold's last steps were
# being written (no pause first: the registers are static once the phase
# ends, and a static reading soon counts as a stuck sensor).
check_hold() {
  compassd_alive
  _m=$(last_msg heading)
  _got=$(echo "$_m" | json_get magnetic_heading_deg)
  _q=$(echo "$_m" | json_get quality)
  _st=$(echo "$_m" | json_get calibration_state)
  _err=$(angle_diff "$_got" "$2")
  note "hold $1: truth ${2}°, compassd ${_got}° (error ${_err}°, quality $_q, calibration $_st)"
  [ "$_q" = "good" ] || fail "hold $1: heading quality '$_q', expected good: $_m"
  num_le "$_err" "${3:-$HOLD_LIMIT_DEG}" ||
    fail "hold $1: heading ${_got}° is ${_err}° from the truth ${2}° (limit ${3:-$HOLD_LIMIT_DEG}°)"
}
on_hold() { check_hold "$@"; }

# check_calibration X Y Z LIMIT_UT — the newest calibration message must be
# "calibrated" with every offset axis within LIMIT µT of (X, Y, Z).
check_calibration() {
  _c=$(last_msg calibration)
  note "calibration: $_c"
  _state=$(echo "$_c" | json_get state)
  _off=$(echo "$_c" | json_get offset_uT | tr ',' ' ')
  [ "$_state" = "calibrated" ] || fail "calibration state '$_state', expected calibrated"
  echo "$_off $1 $2 $3 $4" | awk '{
      for (i = 1; i <= 3; ++i) { d = $i - $(i + 3); if (d < 0) d = -d;
        if (d > $7) { printf "offset axis %d = %s uT, truth %s uT (limit %s uT)\n", i, $i, $(i + 3), $7; exit 1 } } }' ||
    fail "calibration offset ($_off) µT is not within $4 µT of ($1, $2, $3)"
  note "offset ($_off) µT within $4 µT of the truth ($1, $2, $3)"
}

# check_saved — after compassd_stop: a calibration state file exists.
check_saved() {
  ls /var/lib/compassd | grep -q . || fail "no calibration saved in /var/lib/compassd after SIGTERM"
  note "saved: $(ls -l /var/lib/compassd | tail -n +2)"
}

# preload_first_step FILE MAG_ADDR MAG_REG ACC_ADDR ACC_REG — writes the
# motion's first step so the drivers probe and compassd starts on real data.
preload_first_step() {
  set -- "$@" $(grep -v '^#' "$1" | head -n 1)
  i2cset -f -y "$STUB_BUS" "$2" "$3" $8 $9 ${10} ${11} ${12} ${13} i || fail "preload mag"
  i2cset -f -y "$STUB_BUS" "$4" "$5" ${14} ${15} ${16} ${17} ${18} ${19} i || fail "preload accel"
}
