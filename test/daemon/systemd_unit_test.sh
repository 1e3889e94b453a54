#!/bin/sh
# Checks systemd/compassd.service with the real systemd tools:
#   systemd-analyze verify              (syntax, directives, the binary exists)
#   systemd-analyze security --offline  (sandbox exposure, at most 2.5)
# usage: systemd_unit_test.sh CONFIGURED_UNIT COMPASSD_BINARY
# The unit as configured for installation names the installed binary; the
# test substitutes the build-tree binary so verify can check ExecStart.
# --threshold takes tenths of the printed exposure (25 = 2.5; systemd 252).
set -eu
unit_in=$1
binary=$2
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
echo "OK"
