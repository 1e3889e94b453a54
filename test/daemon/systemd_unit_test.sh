#!/bin/sh
# Checks systemd/compassd.service with the real systemd tools:
#   systemd-analyze verify              (syntax, directives, the binary exists)
#   systemd-analyze security --offline  (sandbox exposure, at most 2.5)
# and systemd/compassd.sysusers + 60-compassd.rules beside it:
#   every group in SupplementaryGroups=/Group= is created by the sysusers file
#   systemd-sysusers --root=TMP applies it without complaint, keeps a group
#     the system already has (its GID) and creates the missing ones
#   the udev rules name those groups; `udevadm verify` when udevadm has it
#     (systemd >= 254; Debian 12 has 252: skipped, the RUN shell snippet is
#     checked with sh -n instead)
# usage: systemd_unit_test.sh CONFIGURED_UNIT COMPASSD_BINARY [SYSTEMD_SOURCE_DIR]
# The unit as configured for installation names the installed binary; the
# test substitutes the build-tree binary so verify can check ExecStart.
# --threshold takes tenths of the printed exposure (25 = 2.5; systemd 252).
set -eu
unit_in=$1
binary=$2
systemd_dir=${3:-$(cd "$(dirname "$0")/../../systemd" && pwd)}
sysusers=$systemd_dir/compassd.sysusers
rules=$systemd_dir/60-compassd.rules
if ! command -v systemd-analyze >/dev/null 2>&1; then
  echo "systemd-analyze not found (Debian: apt-get install systemd)"
  exit 77
fi
dir=$(mktemp -d /tmp/compassd-unit-XXXXXX)
trap 'rm -rf "$dir"' EXIT
sed "s|^ExecStart=[^ ]*|ExecStart=$binary|" "$unit_in" > "$dir/compassd.service"
grep -q "^ExecStart=$binary " "$dir/compassd.service"
cd "$dir"
echo "== systemd-analyze verify"
systemd-analyze verify ./compassd.service
echo "== systemd-analyze security --offline=yes --threshold=25"
out=$(systemd-analyze security --offline=yes --threshold=25 ./compassd.service 2>&1) || {
  echo "$out"
  echo "FAIL: exposure above 2.5"
  exit 1
}
echo "$out" | grep "Overall exposure level"
# Required properties (the brief's list) are really there.
for directive in "Type=notify" "WatchdogSec=" "Restart=on-failure" "StateDirectory=compassd" \
    "ConfigurationDirectory=compassd" "DynamicUser=yes" "DevicePolicy=closed" \
    "DeviceAllow=char-i2c" "DeviceAllow=char-iio" "DeviceAllow=char-gpiochip" \
    "ProtectSystem=strict" "ProtectHome=yes" "NoNewPrivileges=yes" \
    "RestrictAddressFamilies=AF_UNIX AF_INET" "SystemCallFilter=@system-service"; do
  grep -q "^$directive" compassd.service || { echo "FAIL: missing $directive"; exit 1; }
done

echo "== groups of the unit are created by $sysusers"
groups=$(sed -n -e 's/^SupplementaryGroups=//p' -e 's/^Group=//p' compassd.service | tr ' ' '\n' |
         sed '/^$/d' | sort -u)
[ -n "$groups" ] || { echo "FAIL: the unit names no SupplementaryGroups="; exit 1; }
created=$(awk '$1 == "g" || $1 == "u" { print $2 }' "$sysusers" | sort -u)
for g in $groups; do
  echo "$created" | grep -qx "$g" || {
    echo "FAIL: the unit names group $g, which $sysusers does not create (systemd would"
    echo "      refuse to start the unit on a system without it)"
    exit 1
  }
done
echo "groups: $(echo $groups)"

if command -v systemd-sysusers >/dev/null 2>&1; then
  echo "== systemd-sysusers --root (an existing group is kept, missing ones created)"
  root=$dir/root
  mkdir -p "$root/etc"
  first=$(echo "$groups" | head -n 1)
  printf 'root:x:0:root\n' > "$root/etc/passwd"
  printf 'root:x:0:\n%s:x:4242:\n' "$first" > "$root/etc/group"
  cp "$sysusers" "$dir/compassd.conf"
  err=$(systemd-sysusers --root="$root" "$dir/compassd.conf" 2>&1) || {
    echo "$err"; echo "FAIL: systemd-sysusers rejects $sysusers"; exit 1; }
  if echo "$err" | grep -q "compassd.conf"; then
    echo "$err"; echo "FAIL: systemd-sysusers complains about $sysusers"; exit 1
  fi
  grep -qx "$first:x:4242:" "$root/etc/group" || {
    cat "$root/etc/group"; echo "FAIL: existing group $first was changed"; exit 1; }
  for g in $groups; do
    grep -q "^$g:x:[0-9]*:" "$root/etc/group" || {
      cat "$root/etc/group"; echo "FAIL: group $g not created"; exit 1; }
  done
  cat "$root/etc/group"
else
  echo "systemd-sysusers not found: sysusers check skipped"
fi

echo "== udev rules $rules"
for g in $groups; do
  grep -q "GROUP=\"$g\"" "$rules" || { echo "FAIL: $rules gives nothing to group $g"; exit 1; }
done
for node in 'KERNEL=="i2c-' 'KERNEL=="gpiochip' 'KERNEL=="iio:device'; do
  grep -qF "$node" "$rules" || { echo "FAIL: $rules has no rule for $node*"; exit 1; }
done
if udevadm verify --help >/dev/null 2>&1; then
  udevadm verify "$rules"
else
  echo "udevadm verify not available (systemd $(udevadm --version)); checking the RUN snippet with sh -n"
  # Join continued lines, take each RUN+="/bin/sh -c '...'" body, undo udev's
  # $$ escaping and %S%p substitution.
  sed -e ':a' -e '/\\$/N; s/\\\n//; ta' "$rules" |
    sed -n "s/.*RUN+=\"\/bin\/sh -c '\(.*\)'\".*/\1/p" > "$dir/run.sh"
  [ -s "$dir/run.sh" ] || { echo "FAIL: no RUN snippet found in $rules"; exit 1; }
  sed -i -e 's/\$\$/$/g' -e 's|%S%p|/sys/devices/x|g' "$dir/run.sh"
  sh -n "$dir/run.sh" || { echo "FAIL: RUN snippet is not valid sh"; exit 1; }
fi
echo "OK"
