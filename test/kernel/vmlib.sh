# vmlib.sh — shell helpers for compassd VM scenarios (busybox sh, sourced by
# /init before the scenario). Every assertion names what it expected and
# what it saw; `fail` ends the scenario with a non-zero status.

note() { echo "scenario: $*"; }
fail() { echo "scenario: FAIL: $*"; exit 1; }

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
