#!/bin/bash
# compassd-vmtest.service: this boot's stage of the systemd VM suite
# (../systemd_vm.py). Every scenario runs in a subshell; `fail` (vmlib.sh)
# ends it; the verdict line is
#   COMPASSD-SYSVM-RESULT: PASS|FAIL <name> <seconds> [why]
# The judges are the guest's own systemctl, journalctl and compassctl.
. /usr/lib/compassd-vmtest/vmlib.sh
export PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin
stage_file=/var/lib/compassd-vmtest/stage
run=/run/compassd-vmtest
state=/var/lib/private/compassd/calibration.state
stage=$(cat "$stage_file")
# Truth of the motion (motion.txt's hard-iron offset, µT) and the limit.
TRUTH="25 -40 15"
note "stage $stage, boot $(sed -n 's/.*compassd_vmtest.boot=\([0-9]*\).*/\1/p' /proc/cmdline)," \
     "uptime $(cut -d' ' -f1 /proc/uptime) s"
note "$(systemd-analyze time 2>&1 | head -n 1)"
systemd-analyze blame --no-pager 2>/dev/null | head -n 6 | sed 's/^/  blame| /'

scenario() {
  local name=$1 t0 rc
  t0=$(date +%s.%N)
  ( set -o pipefail; "scenario_$name" )
  rc=$?
  local secs
  secs=$(awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }')
  if [ "$rc" -eq 0 ]; then
    echo "COMPASSD-SYSVM-RESULT: PASS $name $secs"
  else
    echo "--- journal of compassd (last 25 lines) ---"
    journalctl -b -u compassd --no-pager -o cat | tail -n 25
    echo "COMPASSD-SYSVM-RESULT: FAIL $name $secs (see above)"
  fi
  return "$rc"
}

main_pid() { systemctl show -p MainPID --value compassd; }
# journal lines of compassd since CURSOR_FILE's cursor (or this boot).
journal_since() {
  if [ -n "${1:-}" ]; then journalctl -u compassd --no-pager -o cat --after-cursor="$1"
  else journalctl -b -u compassd --no-pager -o cat; fi
}
cursor() { journalctl -u compassd -n 0 --show-cursor --no-pager | sed -n 's/^-- cursor: //p'; }
state_value() { sed -n "s/^$1 = //p" "${2:-$state}"; }
# calibrated — compassctl sees a calibrated offset within 2 µT of the truth.
calibrated_near_truth() {
  local c
  c=$(compassctl watch --json --rate 0 --count 40 --timeout 5 2>/dev/null |
      grep '"type":"calibration"' | tail -n 1)
  [ "$(echo "$c" | json_get state)" = calibrated ] || return 1
  echo "$c" | json_get offset_uT | tr ',' ' ' | awk -v t="$TRUTH" '{
    split(t, w, " "); for (i = 1; i <= 3; ++i) { d = $i - w[i]; if (d < 0) d = -d; if (d > 2.0) exit 1 } }'
}
edit_config() {  # edit_config SECTION KEY VALUE — sets (or adds) KEY in [SECTION]
  awk -v s="[$1]" -v k="$2" -v v="$3" '
    $0 == s { print; print k " = " v; insec = 1; done = 1; next }
    /^\[/ { insec = 0 }
    insec && $1 == k { next }
    { print }
    END { if (!done) { print ""; print s; print k " = " v } }' /etc/compassd/compassd.toml > /tmp/c.toml &&
    cat /tmp/c.toml > /etc/compassd/compassd.toml
}

# ---- boot 1 ---------------------------------------------------------------
scenario_install() {
  local deb pid uid groups exposure
  deb=$(ls /root/packages/*.deb | tr '\n' ' ')
  note "apt-get install $deb (offline: the image carries the dependencies)"
  # shellcheck disable=SC2086
  apt-get install -y -o Dpkg::Progress-Fancy=0 $deb > /tmp/apt.log 2>&1 ||
    { cat /tmp/apt.log; fail "apt-get install of the package failed"; }
  tail -n 5 /tmp/apt.log
  systemctl is-enabled compassd > /dev/null || fail "compassd.service not enabled by the package"
  # The board's hardware: select the IIO sensors (a user's edit of the
  # conffile; the upgrade scenario checks it survives).
  edit_config sensor source '"iio"'
  compassd --check-config /etc/compassd/compassd.toml || fail "edited config rejected"
  systemctl restart compassd || fail "systemctl restart compassd failed"
  wait_until 60 systemctl is-active --quiet compassd ||
    fail "compassd not active (Type=notify: READY=1) within 60 s: $(systemctl is-active compassd)"
  note "active: $(systemctl show -p ActiveState,SubState,Type,MainPID compassd | tr '\n' ' ')"
  pid=$(main_pid)
  uid=$(awk '/^Uid:/ { print $2 }' "/proc/$pid/status")
  groups=$(awk '/^Groups:/ { $1 = ""; print }' "/proc/$pid/status")
  note "compassd pid $pid runs as uid $uid ($(ps -o user= -p "$pid")), groups$groups"
  [ "$uid" -ge 61184 ] && [ "$uid" -le 65519 ] ||
    fail "uid $uid is not a DynamicUser= uid (61184-65519)"
  echo " $groups " | grep -q " $(getent group iio | cut -d: -f3) " ||
    fail "the daemon is not in group iio (SupplementaryGroups=)"
  # The shipped udev rule gave group iio the attribute compassd writes.
  local iio attr f
  iio=$(iio_find mag3110)
  for f in "$iio/sampling_frequency" "$iio/in_magn_sampling_frequency"; do
    [ -e "$f" ] && break
  done
  attr=$(stat -c '%G %A' "$f" 2>/dev/null)
  note "udev: $f is $attr; /dev/iio:* $(stat -c '%G %a' /dev/iio:device* | tr '\n' ' ')"
  case "$attr" in iio\ -rw-rw-*) ;; *) fail "$f not group-iio writable ($attr)";; esac
  wait_until 90 calibrated_near_truth ||
    fail "no calibrated offset within 2 µT of ($TRUTH) within 90 s: $(compassctl status 2>&1)"
  compassctl --timeout 20 status || fail "compassctl status: not healthy"
  # The first save follows the first accepted sample (then every
  # save_interval_s when the offset moved).
  wait_until 60 test -s "$state" || fail "no $state within 60 s"
  note "state: $(ls -l /var/lib/compassd/ "$state" | tr '\n' ' ')"
  [ "$(stat -c %u "$state")" = "$uid" ] || fail "state file not owned by the dynamic user"
  exposure=$(systemd-analyze security compassd.service --no-pager 2>&1 |
             sed -n 's/.*Overall exposure level for compassd.service: \([0-9.]*\).*/\1/p')
  note "systemd-analyze security compassd: $exposure"
  [ -n "$exposure" ] && num_le "$exposure" 2.0 || fail "exposure '$exposure' > 2.0"
}

scenario_reload_good() {
  local c
  c=$(cursor)
  edit_config log level '"debug"'
  systemctl reload compassd || fail "systemctl reload failed"
  wait_until 30 sh -c "journalctl -u compassd --no-pager -o cat --after-cursor='$c' | grep -q 'compassd.toml applied'" ||
    fail "no 'reload: ... applied' in the journal: $(journal_since "$c" | tail -n 5)"
  journal_since "$c" | grep reload: | sed 's/^/  journal| /'
  systemctl is-active --quiet compassd || fail "not active after reload"
  compassctl --timeout 20 status > /dev/null || fail "not healthy after reload"
}

scenario_reload_bad() {
  local c line pid
  pid=$(main_pid)
  cp /etc/compassd/compassd.toml /tmp/good.toml
  edit_config loop rate_hz '"fast"'
  line=$(grep -n '^rate_hz = "fast"' /etc/compassd/compassd.toml | cut -d: -f1)
  c=$(cursor)
  systemctl reload compassd
  wait_until 30 sh -c "journalctl -u compassd --no-pager -o cat --after-cursor='$c' | grep -q 'compassd.toml:$line'" ||
    fail "the journal does not name compassd.toml:$line: $(journal_since "$c" | tail -n 5)"
  journal_since "$c" | grep -m 3 "compassd.toml" | sed 's/^/  journal| /'
  sleep 2
  systemctl is-active --quiet compassd || fail "not active after a bad reload"
  [ "$(main_pid)" = "$pid" ] || fail "the daemon restarted (pid $pid -> $(main_pid))"
  compassctl --timeout 20 status > /dev/null || fail "not healthy with the old config"
  cat /tmp/good.toml > /etc/compassd/compassd.toml
  systemctl reload compassd
}

scenario_watchdog() {
  local pid seq c new
  seq=$(state_value save_sequence)
  pid=$(main_pid)
  c=$(cursor)
  note "SIGSTOP to compassd pid $pid (saved sequence $seq); WatchdogSec=$(systemctl show -p WatchdogUSec --value compassd)"
  kill -STOP "$pid"
  wait_until 60 sh -c "[ \"\$(systemctl show -p MainPID --value compassd)\" != $pid ] && systemctl is-active --quiet compassd" ||
    fail "not restarted within 60 s: $(systemctl status compassd --no-pager | head -n 5)"
  new=$(main_pid)
  journalctl --no-pager -o cat --after-cursor="$c" | grep -i watchdog | sed 's/^/  journal| /'
  journalctl --no-pager -o cat --after-cursor="$c" -u compassd | grep -qi "watchdog timeout" ||
    fail "the journal does not name the watchdog"
  # (A version-1 state file, from a compassd before save_sequence: any restore.)
  wait_until 30 sh -c "journalctl -u compassd --no-pager -o cat --after-cursor='$c' | grep -q 'restored calibration from .*${seq:+save $seq}'" ||
    fail "the restarted daemon (pid $new) did not restore save $seq (the file on disk at SIGSTOP): $(journal_since "$c" | grep -i calibration | tail -n 3)"
  note "restarted as pid $new, NRestarts=$(systemctl show -p NRestarts --value compassd), restored save $seq"
}

# compassctl's commands reach the daemon under its sandbox: `save` is
# acknowledged and writes a newer save.
scenario_lcm_command() {
  local seq c
  seq=$(state_value save_sequence)
  c=$(cursor)
  compassctl --timeout 30 save ||
    fail "compassctl save not acknowledged: $(journal_since "$c" | grep -i -m 3 'command\|LCM' ; journalctl -b -u compassd -o cat --no-pager | grep -m 3 -i 'self test\|command channel')"
  [ "$(state_value save_sequence)" -gt "$seq" ] || fail "compassctl save acknowledged, but no newer save than $seq"
}

# The command key: the package created it (0640 root:compass); without it
# the unit still starts (LoadCredential= falls back to SetCredential=) and the
# daemon says why signed commands are refused; local commands still work.
scenario_missing_key() {
  local key=/etc/compassd/command.key c
  [ -f "$key" ] || fail "the package did not create $key"
  [ "$(stat -c '%a %U %G' "$key")" = "640 root compass" ] ||
    fail "$key is $(stat -c '%a %U %G' "$key"), expected 640 root compass"
  mv "$key" /tmp/command.key
  c=$(cursor)
  systemctl restart compassd || fail "restart without $key failed: $(journal_since "$c" | tail -n 5)"
  wait_until 60 systemctl is-active --quiet compassd || fail "not active without $key"
  journal_since "$c" | grep -m 2 -i "key" | sed 's/^/  journal| /'
  compassctl --timeout 30 save || fail "a local command is refused without the key"
  mv /tmp/command.key "$key"
  systemctl restart compassd || fail "restart with the key back failed"
  wait_until 60 systemctl is-active --quiet compassd || fail "not active with the key back"
}

# ---- boot 2 ---------------------------------------------------------------
scenario_reboot() {
  local at_boot seq off first_h first_c line
  at_boot=$run/state-at-boot
  [ -s "$at_boot" ] || fail "no calibration state on disk at boot: $(cat $run/state-dir-at-boot)"
  seq=$(state_value save_sequence "$at_boot")
  off=$(state_value offset_uT "$at_boot")
  note "on disk at boot: save $seq, offset $off"
  systemctl is-enabled --quiet compassd || fail "not enabled"
  wait_until 60 systemctl is-active --quiet compassd || fail "compassd did not start by itself"
  line=$(journal_since | grep -m 1 "restored calibration") ||
    fail "no 'restored calibration' in this boot's journal: $(journal_since | tail -n 5)"
  note "journal: $line"
  if [ -n "$seq" ]; then
    echo "$line" | grep -q "save $seq\$" || fail "restored a different save than the one on disk ($seq)"
  fi
  # The restored offset equals the saved one (the log prints 3 decimals).
  echo "$line $off" | sed 's/.*offset (\([^)]*\)) uT.* \([-0-9.e+]* [-0-9.e+]* [-0-9.e+]*\)$/\1 \2/' |
    tr -d ',' | awk '{ for (i = 1; i <= 3; ++i) { d = $i - $(i + 3); if (d < 0) d = -d; if (d > 0.0005) exit 1 } }' ||
    fail "restored offset differs from the saved one ($off)"
  wait_until 30 grep -q '"type":"heading"' $run/watch.jsonl || fail "no heading recorded: $(cat $run/watch.err)"
  first_h=$(grep -m 1 '"type":"heading"' $run/watch.jsonl)
  first_c=$(grep -m 1 '"type":"calibration"' $run/watch.jsonl)
  note "first heading: $first_h"
  note "first calibration: $first_c"
  [ "$(echo "$first_h" | json_get calibration_state)" = calibrated ] ||
    fail "the first published heading does not use the restored calibration"
  echo "$(echo "$first_c" | json_get offset_uT | tr ',' ' ') $off" |
    awk '{ for (i = 1; i <= 3; ++i) { d = $i - $(i + 3); if (d < 0) d = -d; if (d > 0.5) exit 1 } }' ||
    fail "the first published offset is not the saved one ($off)"
}

# dm-log-writes: the state directory on its own ext4 file system, every
# block write of which /dev/vdc logs (the host replays it:
# logwrites_replay.py), during N saves (compassd_vmtest.saves=N).
scenario_logwrites_record() {
  local n data=/dev/vdb log=/dev/vdc dm=compassd-lw start last t0
  n=$(sed -n 's/.*compassd_vmtest.saves=\([0-9]*\).*/\1/p' /proc/cmdline)
  n=${n:-100}
  t0=$(date +%s)
  modprobe dm-log-writes || fail "modprobe dm-log-writes"
  dd if=/dev/zero of=$log bs=4096 count=1 conv=fsync status=none
  dmsetup create $dm --table "0 $(blockdev --getsz $data) log-writes $data $log" ||
    fail "dmsetup create log-writes"
  # No discard, no lazy initialisation: nothing but the saves writes later.
  mkfs.ext4 -q -E nodiscard,lazy_itable_init=0,lazy_journal_init=0 /dev/mapper/$dm ||
    fail "mkfs.ext4 on the log-writes device"
  dmsetup message $dm 0 mark mkfs
  systemctl stop compassd
  cp "$state" /tmp/seed.state || fail "no state file to seed the new file system with"
  mount /dev/mapper/$dm /var/lib/private/compassd || fail "mount the log-writes device"
  cp /tmp/seed.state "$state"
  sync
  dmsetup message $dm 0 mark ready
  cp /etc/compassd/compassd.toml /tmp/before-logwrites.toml
  edit_config persistence save_interval_s 1.0
  edit_config persistence min_offset_change_uT 0.0
  # The saver sees the calibration when the loop sends a snapshot
  # (calibration_rate_hz, 1 Hz by default): with 1 Hz snapshots and a 1 s
  # interval every other snapshot came a little early, so a save took 2 s
  # (500 saves: 999 s). 5 Hz snapshots save within 0.2 s of each interval.
  edit_config lcm calibration_rate_hz 5.0
  start=$(state_value save_sequence)
  systemctl start compassd || fail "start compassd on the log-writes file system"
  note "logwrites: recording $n saves from save $start"
  # The cap is systemd_vm.py's recording_cap_s (its boot timeout adds it).
  wait_until $((n * 4 + 120)) sh -c "[ \"\$(sed -n 's/^save_sequence = //p' $state)\" -ge $((start + n)) ]" ||
    fail "fewer than $n saves within $((n * 4 + 120)) s (at $(state_value save_sequence))"
  systemctl stop compassd
  last=$(state_value save_sequence)
  umount /var/lib/private/compassd || fail "umount the log-writes device"
  dmsetup message $dm 0 mark end
  dmsetup remove $dm
  echo "COMPASSD-SYSVM-LOGWRITES saves=$((last - start)) last=$last seconds=$(( $(date +%s) - t0 ))"
  cat /tmp/before-logwrites.toml > /etc/compassd/compassd.toml
  systemctl start compassd
}

# The power cut: saves every second (min_offset_change_uT = 0), the host
# kills QEMU a few saves in. Each save's sequence number goes to the console.
powercut_arm() {
  edit_config persistence save_interval_s 1.0
  edit_config persistence min_offset_change_uT 0.0
  echo powercut > "$stage_file"
  sync
  systemctl reload compassd
  echo "COMPASSD-SYSVM-POWERCUT-ARMED"
  local last="" s
  while :; do
    s=$(state_value save_sequence 2>/dev/null)
    if [ -n "$s" ] && [ "$s" != "$last" ]; then
      echo "COMPASSD-SYSVM-SAVE $s"
      last=$s
    fi
    sleep 0.1
  done
}

# ---- boot 3 ---------------------------------------------------------------
scenario_powercut() {
  local seen line seq bad
  seen=$(sed -n 's/.*compassd_vmtest.last_save=\([0-9]*\).*/\1/p' /proc/cmdline)
  [ -n "$seen" ] || fail "the host saw no save before the cut"
  note "last save the host saw before the cut: $seen; on disk: $(cat $run/state-dir-at-boot | tr '\n' ' ')"
  wait_until 60 systemctl is-active --quiet compassd || fail "compassd did not start after the power cut"
  line=$(journal_since | grep -m 1 -E "restored calibration|ignoring saved calibration|no saved calibration")
  note "journal: $line"
  case "$line" in
    *"restored calibration"*)
      seq=$(echo "$line" | sed -n 's/.*save \([0-9]*\)$/\1/p')
      # The file on disk may be one save newer than the last the host saw
      # (saved after the last print) or the one before it (the newest
      # rename not yet durable).
      [ "$seq" -ge $((seen - 1)) ] && [ "$seq" -le $((seen + 1)) ] ||
        fail "restored save $seq, not the last complete save ($seen) or the one before it"
      state_value crc32 "$run/state-at-boot" > /dev/null
      note "restored save $seq (host saw $seen)";;
    *"ignoring saved calibration"*)
      bad=$(ls /var/lib/private/compassd/*.bad 2>/dev/null)
      [ -n "$bad" ] || fail "a bad file was ignored but not set aside as *.bad"
      journalctl -b -u compassd -p warning --no-pager -o cat | grep -q "calibration.state" ||
        fail "no warning naming the file"
      note "torn file set aside: $bad";;
    *) fail "neither restored nor set aside: '$line'";;
  esac
  compassctl --timeout 20 status > /dev/null || fail "not healthy after the power cut"
}

scenario_upgrade() {
  local sum seq deb
  sum=$(md5sum < /etc/compassd/compassd.toml)
  seq=$(state_value save_sequence)
  deb=$(ls /root/packages/*.deb | tr '\n' ' ')
  local c
  c=$(cursor)
  # shellcheck disable=SC2086
  apt-get install -y --reinstall -o Dpkg::Progress-Fancy=0 $deb > /tmp/apt.log 2>&1 ||
    { cat /tmp/apt.log; fail "reinstalling the package failed"; }
  [ "$(md5sum < /etc/compassd/compassd.toml)" = "$sum" ] || fail "the edited config was replaced"
  grep -q '^source = "iio"' /etc/compassd/compassd.toml || fail "the edit is gone"
  wait_until 60 systemctl is-active --quiet compassd || fail "not active after the reinstall"
  wait_until 30 sh -c "journalctl -u compassd --no-pager -o cat --after-cursor='$c' | grep -q 'restored calibration'" ||
    note "no restart logged by the reinstall (the package may not restart on reinstall)"
  [ "$(state_value save_sequence)" -ge "$seq" ] || fail "the calibration state went back"
  compassctl --timeout 20 status > /dev/null || fail "not healthy after the reinstall"
  note "config kept (md5 $sum), calibration kept (save $(state_value save_sequence) >= $seq)"
}

scenario_purge() {
  local pkgs left
  pkgs=$(for d in /root/packages/*.deb; do dpkg-deb -f "$d" Package; done | tr '\n' ' ')
  # shellcheck disable=SC2086
  apt-get purge -y $pkgs > /tmp/apt.log 2>&1 || { cat /tmp/apt.log; fail "apt-get purge failed"; }
  systemctl daemon-reload
  left=""
  systemctl cat compassd.service > /dev/null 2>&1 && left="$left unit"
  [ -n "$(systemctl list-unit-files compassd.service --no-legend)" ] && left="$left unit-file"
  pgrep -x compassd > /dev/null && left="$left process"
  getent passwd compassd > /dev/null && left="$left user"
  for p in /var/lib/compassd /var/lib/private/compassd /etc/compassd /usr/sbin/compassd \
           /usr/bin/compassd; do
    [ -e "$p" ] || [ -L "$p" ] && left="$left $p"
  done
  [ -z "$left" ] || fail "left behind after purge:$left"
  note "groups kept (as Debian does): $(getent group i2c iio gpio | cut -d: -f1 | tr '\n' ' ')"
}

status=0
case "$stage" in
  install)
    for s in install reload_good reload_bad lcm_command missing_key watchdog; do scenario "$s" || status=1; done
    echo reboot > "$stage_file"; sync
    note "systemctl reboot"
    systemctl reboot ;;
  reboot)
    scenario reboot || status=1
    scenario logwrites_record || status=1
    powercut_arm ;;
  powercut)
    for s in powercut upgrade purge; do scenario "$s" || status=1; done
    echo done > "$stage_file"; sync
    systemctl poweroff ;;
  debug)  # systemd_vm.py --debug-script FILE: one boot running FILE
    bash /usr/lib/compassd-vmtest/debug.sh || status=1
    echo "COMPASSD-SYSVM-RESULT: $([ $status -eq 0 ] && echo PASS || echo FAIL) debug 0"
    systemctl poweroff ;;
  *) note "stage '$stage': nothing to do"; systemctl poweroff ;;
esac
exit $status
