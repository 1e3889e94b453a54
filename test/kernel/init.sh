#!/bin/sh
# /init of the compassd test VM (packed by vm_harness.py). Mounts the kernel
# file systems, brings loopback up with a multicast route (LCM publishes to
# 239.255.76.67 on lo), runs /scenario/scenario.sh with vmlib.sh sourced, and
# prints the one machine-readable verdict line the host side looks for:
#   COMPASSD-VM-RESULT: PASS <name>   or   COMPASSD-VM-RESULT: FAIL <name> ...
# then powers the VM off. A kernel oops panics (oops=panic panic=-1) and, with
# qemu's -no-reboot, ends the VM without a verdict: the host reports failure.
export PATH=/usr/bin:/usr/sbin:/bin:/sbin
mount -t proc proc /proc
mount -t sysfs sysfs /sys
mount -t devtmpfs devtmpfs /dev
mount -t tmpfs tmpfs /tmp
mount -t tmpfs tmpfs /run
mkdir -p /dev/pts /dev/shm
echo "COMPASSD-VM-INIT uptime=$(cut -d' ' -f1 /proc/uptime) kernel=$(uname -r)"
if modprobe configfs 2>/dev/null || grep -q configfs /proc/filesystems; then
  mount -t configfs configfs /sys/kernel/config
fi
ip link set lo up
ip link set lo multicast on
ip route add 224.0.0.0/4 dev lo
hostname compassd-vm
name=$(cat /scenario/name)
cd /tmp
sh -c '. /scenario/vmlib.sh && . /scenario/scenario.sh'
rc=$?
t=$(cut -d' ' -f1 /proc/uptime)
if [ "$rc" -eq 0 ]; then
  echo "COMPASSD-VM-RESULT: PASS $name uptime=$t"
else
  echo "--- dmesg (last 40 lines) ---"
  dmesg | tail -n 40
  echo "COMPASSD-VM-RESULT: FAIL $name exit=$rc uptime=$t"
fi
sync
poweroff -f
