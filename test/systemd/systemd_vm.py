#!/usr/bin/env python3
"""compassd systemd VM suite: Debian 12 with systemd as PID 1 on a persistent
ext4 disk, the compassd package installed with apt as a user installs it,
real kernel drivers (i2c-stub + mag3110 + mxc4005) with vm_i2c_player moving
the device, and the guest's own systemctl / journalctl / compassctl judging.

One run (`systemd_vm.py --deb compassd.deb ...`):
  1. Makes the guest's disk: the root file system that .ci/systemd-vm-deps
     built with mmdebstrap (cached), plus the kernel modules the suite needs
     (closure of modules.dep, depmod'ed), the guest-side scripts and units of
     this directory, vm_i2c_player, a generated motion (../kernel/
     gen_motion.py) and the package files, as a 1 GiB sparse ext4 image
     (mkfs.ext4 -d). Hard links into the cache, not copies, so it takes
     seconds.
  2. Boots Debian's kernel (the kernel suite's cache and its unpacked
     vmlinux, PVH entry) with a tiny initramfs (busybox: virtio + ext4
     modules, mount /dev/vda read-only, switch_root to /lib/systemd/systemd)
     under QEMU TCG, -no-reboot: a guest `systemctl reboot` ends QEMU and
     the runner boots the same disk again; the guest's next stage is a file
     on that disk (/var/lib/compassd-vmtest/stage).
  3. Boot 1 (stage install): install, reload, watchdog scenarios, then
     `systemctl reboot`. Boot 2 (stage reboot): the reboot scenario, then
     the power-cut set-up (saves every second) printing each save's
     sequence number; the runner kills QEMU (SIGKILL, no shutdown) a few
     seconds into it. Boot 3 (stage powercut): the power-cut check (the
     restored save is the last one the runner saw or the one before, or a
     torn file set aside as *.bad), then upgrade and purge, then poweroff.
  4. Each scenario prints `COMPASSD-SYSVM-RESULT: PASS|FAIL <name> <seconds>
     [why]` on the serial console; the run passes when every expected
     scenario passed.

Exit codes: 0 pass, 1 fail, 77 skipped (qemu, kernel or root file system
missing: run .ci/kernel-deps and .ci/systemd-vm-deps), 2 misuse.
"""

import argparse
import os
import random
import re
import shlex
import shutil
import signal
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "kernel"))
import vm_harness  # noqa: E402  (Kernel, Initramfs, uncompressed_kernel, skip)

SKIP = 77
RESULT_RE = re.compile(r"COMPASSD-SYSVM-RESULT: (PASS|FAIL) (\S+) (\S+)(.*)")
SAVE_RE = re.compile(r"COMPASSD-SYSVM-SAVE (\d+)")
ARMED = "COMPASSD-SYSVM-POWERCUT-ARMED"
LOGWRITES_RE = re.compile(r"COMPASSD-SYSVM-LOGWRITES saves=(\d+) last=(\d+)")
LOGWRITES_DATA_MB = 64   # /dev/vdb: the state directory's file system
LOGWRITES_LOG_MB = 512   # /dev/vdc: dm-log-writes' log (sparse)


def recording_cap_s(saves):
    """How long the guest waits for SAVES saves (guest.sh,
    scenario_logwrites_record: 4 s a save + 120 s; measured 2.4 s a save
    with 1 s save intervals on a loaded 2-core host). The reboot stage's
    boot timeout adds this to --boot-timeout, so a full count of 500 saves
    is limited by the guest's own cap, never by the host's."""
    return saves * 4 + 120
OOPS_RE = re.compile(r"\] (Oops: .*|BUG: .*|Kernel panic - .*)")

# The scenarios each boot must report, in order.
BOOTS = [
    ("install", ["install", "reload_good", "reload_bad", "lcm_command", "missing_key", "watchdog"]),
    ("reboot", ["reboot", "logwrites_record"]),
    ("powercut", ["powercut", "upgrade", "purge"]),
]
# Modules the guest loads (plus their modules.dep closure).
GUEST_MODULES = ["i2c-stub", "i2c-dev", "mag3110", "mxc4005", "dm-log-writes"]
INITRD_MODULES = ["virtio_pci", "virtio_blk", "crc32c_generic", "ext4"]
# The motion vm_i2c_player plays in a loop: three turns while tilting ±35°,
# hard-iron offset (25, −40, 15) µT (gen_motion.py's default), identity
# mount so the packaged config's frames apply.
MOTION = ["--mag", "mag3110", "--accel", "mxc4005", "--steps", "300", "--turns", "3",
          "--hard-iron-uT", "25,-40,15"]

INIT = r"""#!/bin/sh
# initramfs /init of the systemd VM: the root disk's drivers, then systemd.
export PATH=/bin:/sbin:/usr/bin:/usr/sbin
mount -t proc proc /proc
mount -t sysfs sysfs /sys
mount -t devtmpfs devtmpfs /dev
for m in virtio_pci virtio_blk crc32c_generic ext4; do modprobe "$m"; done
i=0
while [ ! -b /dev/vda ] && [ "$i" -lt 100 ]; do sleep 0.1; i=$((i + 1)); done
mkdir -p /newroot
if ! mount -t ext4 -o ro /dev/vda /newroot; then
  echo "COMPASSD-SYSVM-RESULT: FAIL initramfs 0 cannot mount /dev/vda"
  poweroff -f
fi
mount --move /dev /newroot/dev
umount /proc /sys
exec switch_root /newroot /lib/systemd/systemd
"""


def log(msg):
    print(f"systemd-vm: {msg}", flush=True)


def put(root, path, text, mode=0o644):
    """Writes a file into the staged tree (unlinking first: the tree hard-
    links the cached root file system, which must not change)."""
    dest = os.path.join(root, path.lstrip("/"))
    os.makedirs(os.path.dirname(dest), exist_ok=True)
    if os.path.lexists(dest):
        os.unlink(dest)
    with open(dest, "w") as f:
        f.write(text)
    os.chmod(dest, mode)


def put_file(root, path, src, mode=None):
    dest = os.path.join(root, path.lstrip("/"))
    os.makedirs(os.path.dirname(dest), exist_ok=True)
    if os.path.lexists(dest):
        os.unlink(dest)
    shutil.copyfile(src, dest)
    os.chmod(dest, mode if mode is not None else os.stat(src).st_mode & 0o777)


def link(root, target, path):
    dest = os.path.join(root, path.lstrip("/"))
    os.makedirs(os.path.dirname(dest), exist_ok=True)
    if os.path.lexists(dest):
        os.unlink(dest)
    os.symlink(target, dest)


def build_disk(args, kernel, work):
    rootfs = os.path.realpath(args.rootfs)
    if not os.path.exists(os.path.join(rootfs, ".complete")):
        vm_harness.skip(f"no root file system at {args.rootfs} (run .ci/systemd-vm-deps as root)")
    t0 = time.time()
    stage = os.path.join(work, "stage")
    if os.path.exists(stage):
        shutil.rmtree(stage)
    subprocess.run(["cp", "-al", rootfs, stage], check=True)
    os.unlink(os.path.join(stage, ".complete"))
    # Kernel modules: the suite's drivers and their dependencies.
    modroot = f"lib/modules/{kernel.release}"
    for rel in kernel.closure(GUEST_MODULES):
        put_file(stage, f"{modroot}/{rel}", os.path.join(kernel.moddir, rel), 0o644)
    for f in ("modules.order", "modules.builtin", "modules.builtin.modinfo"):
        src = os.path.join(kernel.moddir, f)
        if os.path.exists(src):
            put_file(stage, f"{modroot}/{f}", src, 0o644)
    subprocess.run(["depmod", "-b", stage, kernel.release], check=True)
    # The machine.
    put(stage, "/etc/fstab", "/dev/vda / ext4 rw,errors=remount-ro 0 1\n")
    put(stage, "/etc/hostname", "compassd-vm\n")
    put(stage, "/etc/machine-id", "c0a55d0000000000000000000000c0a5\n", 0o444)
    # Units a CI guest without network, login or timers does not need (boot
    # time under TCG), and the serial getty (the console carries the verdicts).
    for unit in ("apt-daily.timer", "apt-daily-upgrade.timer", "e2scrub_all.timer",
                 "fstrim.timer", "dpkg-db-backup.timer", "serial-getty@ttyS0.service",
                 "getty@tty1.service", "systemd-timesyncd.service"):
        link(stage, "/dev/null", f"/etc/systemd/system/{unit}")
    # The guest side of the suite.
    lib = "/usr/lib/compassd-vmtest"
    for name in ("guest.sh", "sensor.sh", "motion.sh"):
        put_file(stage, f"{lib}/{name}", os.path.join(HERE, "guest", name), 0o755)
    put_file(stage, f"{lib}/vmlib.sh", os.path.join(HERE, "..", "kernel", "vmlib.sh"), 0o644)
    for unit in ("compassd-vmtest-sensor.service", "compassd-vmtest-motion.service",
                 "compassd-vmtest-recorder.service", "compassd-vmtest.service"):
        put_file(stage, f"/etc/systemd/system/{unit}", os.path.join(HERE, "guest", unit), 0o644)
        link(stage, f"../{unit}", f"/etc/systemd/system/multi-user.target.wants/{unit}")
    put_file(stage, "/usr/local/bin/vm_i2c_player", args.player, 0o755)
    motion = subprocess.run([sys.executable, os.path.join(HERE, "..", "kernel", "gen_motion.py")]
                            + MOTION, capture_output=True, text=True, check=True).stdout
    put(stage, f"{lib}/motion.txt", motion)
    os.makedirs(os.path.join(stage, "root/packages"), exist_ok=True)
    for deb in args.deb:
        put_file(stage, f"/root/packages/{os.path.basename(deb)}", deb, 0o644)
    if args.debug_script:
        put_file(stage, f"{lib}/debug.sh", args.debug_script, 0o755)
    put(stage, "/var/lib/compassd-vmtest/stage", "debug\n" if args.debug_script else "install\n")
    disk = os.path.join(work, "disk.img")
    if os.path.exists(disk):
        os.unlink(disk)
    subprocess.run(["mkfs.ext4", "-q", "-F", "-L", "compassd-root", "-d", stage, disk,
                    f"{args.disk_mb}M"], check=True)
    shutil.rmtree(stage)
    log(f"disk {disk} ({args.disk_mb} MiB ext4) built in {time.time() - t0:.1f} s")
    return disk


def build_initrd(kernel, work):
    fs = vm_harness.Initramfs(os.path.join(work, "initrd-root"), vm_harness.Target("amd64"))
    fs.add_busybox()
    fs.add_modules(kernel, INITRD_MODULES)
    fs.add_text("/init", INIT, 0o755)
    path = os.path.join(work, "initrd.cpio")
    fs.write(path)
    shutil.rmtree(os.path.join(work, "initrd-root"))
    return path


def cpack_daemon_package(build_dir, work):
    """The daemon's .deb (the package a user installs: compassd, compassctl,
    the unit, sysusers and udev files): the package test's, else built by
    CPack from this build tree."""
    # The packagers' Release build that the package test (label package,
    # test/packaging) leaves in <build>/deb, when it ran first (as in .ci/test).
    made = os.path.join(build_dir, "deb")
    if os.path.isdir(made):
        for name in sorted(os.listdir(made)):
            if name.startswith("compassd_") and name.endswith(".deb"):
                log(f"package: {os.path.join(made, name)} (the package test's Release build)")
                return [os.path.join(made, name)]
    config = os.path.join(build_dir, "CPackConfig.cmake")
    if not os.path.exists(config):
        vm_harness.skip(f"{build_dir} has no CPackConfig.cmake: the tree builds no package yet")
    out = os.path.join(work, "packages")
    shutil.rmtree(out, ignore_errors=True)
    os.makedirs(out)
    t0 = time.time()
    r = subprocess.run(["cpack", "-G", "DEB", "--config", config, "-B", out],
                       capture_output=True, text=True, cwd=build_dir)
    if r.returncode != 0:
        sys.stdout.write(r.stdout[-3000:] + r.stderr[-3000:])
        raise SystemExit("systemd-vm: cpack -G DEB failed")
    debs = []
    for dirpath, _, names in os.walk(out):
        debs += [os.path.join(dirpath, n) for n in names if n.endswith(".deb")]
    daemon = [d for d in debs if subprocess.run(
        ["dpkg-deb", "-f", d, "Package"], capture_output=True, text=True).stdout.strip() == "compassd"]
    if not daemon:
        raise SystemExit(f"systemd-vm: cpack built {[os.path.basename(d) for d in debs]}, "
                         "none is the package 'compassd'")
    log(f"cpack: {', '.join(os.path.basename(d) for d in debs)} in {time.time() - t0:.1f} s; "
        f"installing {os.path.basename(daemon[0])}")
    return daemon[:1]


class Boot:
    """One QEMU run of the disk; collects the scenario verdicts."""

    def __init__(self, index, stage):
        self.index, self.stage = index, stage
        self.results = []      # (verdict, name, seconds, detail)
        self.saves = []        # save sequence numbers seen (power-cut stage)
        self.armed_at = None
        self.logwrites = None  # (saves, last save_sequence)
        self.oops = ""
        self.detail = ""
        self.seconds = 0.0


def boot(args, image, initrd, disks, index, stage, cmdline_extra, kill_after_saves, console,
         timeout_s):
    b = Boot(index, stage)
    cmd = ["nice", "-n", "10", shutil.which("qemu-system-x86_64"),
           "-accel", "tcg,thread=single", "-cpu", "max", "-smp", "2", "-m", "1024",
           "-nographic", "-no-reboot", "-nic", "none",
           "-kernel", image, "-initrd", initrd,
           *[a for d in disks for a in ("-drive", f"file={d},if=virtio,format=raw,cache=writeback")],
           # no_timer_check: on a loaded host the emulated guest can miss
           # the timer interrupts of the kernel's IO-APIC check ("Kernel
           # panic - not syncing: IO-APIC + timer doesn't work!", met once).
           "-append", "console=ttyS0 oops=panic panic=-1 quiet loglevel=4 rdinit=/init "
                      "no_timer_check systemd.show_status=0 " + cmdline_extra]
    log(f"boot {index} ({stage}): " + " ".join(shlex.quote(c) for c in cmd))
    t0 = time.time()
    deadline = t0 + timeout_s
    kill_at = None
    with open(console, "w") as logf:
        p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                             stdin=subprocess.DEVNULL)
        os.set_blocking(p.stdout.fileno(), False)
        buf = b""
        while True:
            now = time.time()
            if now > deadline:
                p.kill()
                b.detail = f"timed out after {timeout_s} s"
                break
            if kill_at is not None and now >= kill_at:
                # The power cut: no shutdown, no flush, the process is gone.
                p.send_signal(signal.SIGKILL)
                b.detail = (f"power cut: QEMU killed {now - b.armed_at:.1f} s after the "
                            f"frequent saves started, last save seen {b.saves[-1] if b.saves else None}")
                log(b.detail)
                break
            try:
                chunk = p.stdout.read()
            except BlockingIOError:
                chunk = None
            if chunk:
                buf += chunk
                while b"\n" in buf:
                    raw, buf = buf.split(b"\n", 1)
                    line = raw.decode("utf-8", "replace").rstrip("\r")
                    logf.write(line + "\n")
                    print("  | " + line, flush=True)
                    m = RESULT_RE.search(line)
                    if m:
                        b.results.append((m.group(1), m.group(2), m.group(3), m.group(4).strip()))
                    m = SAVE_RE.search(line)
                    if m:
                        b.saves.append(int(m.group(1)))
                        if (kill_after_saves and kill_at is None
                                and len(b.saves) >= kill_after_saves):
                            # A random moment within the next save interval.
                            kill_at = time.time() + random.uniform(0.0, 1.0)
                    m = LOGWRITES_RE.search(line)
                    if m:
                        b.logwrites = (int(m.group(1)), int(m.group(2)))
                    if ARMED in line and b.armed_at is None:
                        b.armed_at = time.time()
                    m = OOPS_RE.search(line)
                    if m and not b.oops:
                        b.oops = m.group(1)
            elif p.poll() is not None:
                break
            else:
                time.sleep(0.02)
        p.wait()
    b.seconds = time.time() - t0
    if b.oops:
        b.detail = f"the guest kernel died: {b.oops}"
    return b


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--deb", action="append", default=[],
                    help="a package file installed in the guest with apt (the compassd package)")
    ap.add_argument("--cpack-build-dir",
                    help="instead of --deb: run `cpack -G DEB` in this build tree and install "
                         "its daemon package (compassd_*.deb); skipped when the tree has no "
                         "CPack configuration")
    ap.add_argument("--player", required=True, help="the vm_i2c_player binary")
    ap.add_argument("--kernel-cache",
                    default=os.environ.get("COMPASSD_KERNEL_CACHE", "/work/kernel-cache"))
    ap.add_argument("--kernel", default="linux-6.1")
    ap.add_argument("--rootfs", help="default: <kernel-cache>/rootfs-bookworm/rootfs")
    ap.add_argument("--work-dir", required=True)
    ap.add_argument("--disk-mb", type=int, default=1024)
    ap.add_argument("--boot-timeout", type=int, default=900,
                    help="seconds per boot; the reboot stage's boot (the dm-log-writes "
                         "recording) gets 4 s per --saves + 120 s more")
    ap.add_argument("--cut-after-saves", type=int, default=4,
                    help="power cut this many saves into the frequent-save phase (+ up to 1 s)")
    ap.add_argument("--seed", type=int, default=None, help="random seed of the cut moment")
    ap.add_argument("--saves", type=int, default=100,
                    help="saves recorded with dm-log-writes (the issue's full count: 500)")
    ap.add_argument("--between", type=int, default=1,
                    help="replayed states per interval between two flush/FUA marks")
    ap.add_argument("--state-check", required=True, help="the state_check binary")
    ap.add_argument("--known-failure", action="append", default=[],
                    help="a scenario that fails for a known, reported reason: its FAIL is "
                         "reported as KNOWN FAILURE, its PASS fails the run (remove it then)")
    ap.add_argument("--debug-script",
                    help="one boot that runs this bash script in the guest (guest.sh's helpers "
                         "sourced; the package files in /root/packages) instead of the suite")
    args = ap.parse_args()
    args.rootfs = args.rootfs or os.path.join(args.kernel_cache, "rootfs-bookworm", "rootfs")
    if args.cpack_build_dir:
        args.deb += cpack_daemon_package(args.cpack_build_dir, os.path.abspath(args.work_dir))
    if not args.deb:
        ap.error("give --deb FILE or --cpack-build-dir DIR")
    for deb in args.deb:
        if not os.path.exists(deb):
            ap.error(f"--deb {deb}: no such file")
    if not shutil.which("qemu-system-x86_64"):
        vm_harness.skip("qemu-system-x86_64 missing (run .ci/kernel-deps)")
    if not shutil.which("mkfs.ext4"):
        vm_harness.skip("mkfs.ext4 missing (run .ci/systemd-vm-deps)")
    random.seed(args.seed)

    work = os.path.abspath(args.work_dir)
    os.makedirs(work, exist_ok=True)
    kernel = vm_harness.Kernel(args.kernel_cache, args.kernel)
    t0 = time.time()
    disk = build_disk(args, kernel, work)
    initrd = build_initrd(kernel, work)
    # The dm-log-writes pair (/dev/vdb data, /dev/vdc log), sparse.
    lw_data, lw_log = os.path.join(work, "logwrites-data.img"), os.path.join(work, "logwrites-log.img")
    for path, mb in ((lw_data, LOGWRITES_DATA_MB), (lw_log, LOGWRITES_LOG_MB)):
        with open(path, "wb") as f:
            f.truncate(mb << 20)
    image = vm_harness.uncompressed_kernel(kernel, os.path.dirname(work))
    log(f"kernel {kernel.release}; prepared in {time.time() - t0:.1f} s")

    failures = []
    last_saves = []
    boots = [("debug", ["debug"])] if args.debug_script else BOOTS
    for i, (stage, expected) in enumerate(boots, start=1):
        extra = f"compassd_vmtest.boot={i} compassd_vmtest.saves={args.saves}"
        if last_saves:
            extra += f" compassd_vmtest.last_save={last_saves[-1]}"
        cut = args.cut_after_saves if stage == "reboot" else 0
        timeout_s = args.boot_timeout + (recording_cap_s(args.saves) if stage == "reboot" else 0)
        b = boot(args, image, initrd, [disk, lw_data, lw_log], i, stage, extra, cut,
                 os.path.join(work, f"console.{i}.log"), timeout_s)
        last_saves = b.saves
        got = {name: (verdict, secs, detail) for verdict, name, secs, detail in b.results}
        for name in expected:
            if name not in got:
                failures.append(name)
                log(f"{name}: NO VERDICT (boot {i}: {b.detail or 'ended without it'})")
            else:
                verdict, secs, detail = got[name]
                if name in args.known_failure:
                    if verdict == "PASS":
                        log(f"{name}: PASS in {secs} s, but listed as a known failure: "
                            "remove it from --known-failure")
                        failures.append(f"{name} (unexpected pass)")
                    else:
                        log(f"{name}: KNOWN FAILURE in {secs} s {detail}")
                    continue
                log(f"{name}: {verdict} in {secs} s {detail}")
                if verdict != "PASS":
                    failures.append(name)
        log(f"boot {i} ({stage}) took {b.seconds:.1f} s {b.detail}")
        if stage == "reboot" and not b.saves:
            failures.append("powercut (no save seen before the cut)")
        if stage == "reboot":
            if b.logwrites is None:
                failures.append("logwrites_replay (no recording)")
            else:
                saves, last = b.logwrites
                log(f"logwrites: the guest recorded {saves} saves (last save {last}); replaying")
                t_r = time.time()
                r = subprocess.run([sys.executable, os.path.join(HERE, "logwrites_replay.py"),
                                    "--log", lw_log, "--data-size", str(LOGWRITES_DATA_MB << 20),
                                    "--state-check", args.state_check,
                                    "--between", str(args.between), "--expect-last", str(last),
                                    "--work", os.path.join(work, "replay")])
                verdict = "PASS" if r.returncode == 0 and saves >= args.saves else "FAIL"
                log(f"logwrites_replay: {verdict} in {time.time() - t_r:.1f} s "
                    f"({saves} saves recorded, {args.saves} asked)")
                if verdict != "PASS":
                    failures.append("logwrites_replay")
        if b.oops or b.detail.startswith("timed out") or (stage == "reboot" and b.armed_at is None):
            log(f"boot {i} did not get far enough; stopping")
            break
    log(f"total {time.time() - t0:.1f} s; " +
        ("PASS" if not failures else "FAIL: " + ", ".join(failures)))
    return 0 if not failures else 1


if __name__ == "__main__":
    sys.exit(main())
