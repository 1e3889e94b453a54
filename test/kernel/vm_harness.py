#!/usr/bin/env python3
"""compassd QEMU VM harness: boots Debian's own kernel with a small initramfs
holding compassd, its tools and one scenario script, and returns the verdict.

What one run does (`vm_harness.py --scenario S.sh ...`):
  1. Reads the scenario's header directives (comment lines at its top):
       # kernel: linux-6.1            which $KERNEL_CACHE/<link> to boot
       # modules: i2c-stub i2c-dev hmc5843_i2c   modules to stage (+ deps)
       # needs: compassd compassctl gpio-sim      binaries / built modules
       # timeout: 90                  hard limit for the VM, seconds
       # prepare: gen_motion.py --mag hmc5883l ...  host-side generator run
       #                              before the boot ({shared} = the shared
       #                              data dir); its stdout becomes
       #                              /scenario/prepared.txt in the VM
  2. Builds an uncompressed initramfs (newc cpio) in the work dir:
     busybox-static (its applets as symlinks, except where a real tool —
     i2c-tools, libgpiod tools — is packed: busybox's i2cset would shadow
     it), the requested binaries with the shared libraries `ldd` lists, the
     kernel modules with their modules.dep closure (decompressed, depmod'ed
     for busybox modprobe), /init (init.sh), vmlib.sh and the scenario.
  3. Boots qemu-system-x86_64 (TCG: /dev/kvm does not work on this machine
     kind; two vCPUs on one TCG thread, see boot()) with `oops=panic
     panic=-1` and -no-reboot so an oops ends the VM, under a hard timeout,
     with the serial console captured to a log.
  4. The verdict is the line `COMPASSD-VM-RESULT: PASS <name>` (or FAIL)
     that /init prints; no such line (timeout, panic) is a failure, and a
     panic is named in it (the harness_kernel_panic scenario checks that).

Targets (--arch): amd64 (default; everything above) and arm64, which boots
Debian's arm64 kernel (kernel link <link>-arm64, e.g. linux-6.1-arm64,
unpacked by .ci/kernel-deps-arm64 together with the target's busybox,
i2c-tools, libgpiod tools and mawk) under qemu-system-aarch64 -M virt. For
arm64 every ELF comes from the target's Debian packages or the cross build:
busybox and the real tools from the kernel's extracted tree, compassd's
shared libraries (readelf's DT_NEEDED, not ldd, which cannot load a foreign
binary) from that tree and the cross sysroot (--sysroot).

Exit codes: 0 pass, 1 fail, 77 skipped (qemu or the kernel missing: run
.ci/kernel-deps), 2 harness misuse.
"""

import argparse
import fcntl
import lzma
import os
import re
import shlex
import shutil
import stat
import subprocess
import sys
import tarfile
import time

SKIP = 77
HERE = os.path.dirname(os.path.abspath(__file__))
RESULT_RE = re.compile(r"COMPASSD-VM-RESULT: (PASS|FAIL) (\S+)(.*)")
# The first line of a guest kernel oops or panic, named in the verdict when
# the VM dies without one.
OOPS_RE = re.compile(r"\] (Oops: .*|BUG: .*|Kernel panic - .*)")
KERNEL_DIED = "the guest kernel died"
# Real tools packed instead of busybox's applets of the same name (busybox's
# i2cset would shadow i2c-tools'); name -> host path, packed beside it.
REAL_TOOLS = {
    "i2cset": "/usr/sbin/i2cset", "i2cget": "/usr/sbin/i2cget",
    "i2cdetect": "/usr/sbin/i2cdetect", "i2cdump": "/usr/sbin/i2cdump",
    "i2ctransfer": "/usr/sbin/i2ctransfer",
    "gpiomon": "/usr/bin/gpiomon", "gpioset": "/usr/bin/gpioset",
    "gpioget": "/usr/bin/gpioget", "gpioinfo": "/usr/bin/gpioinfo",
    "gpiodetect": "/usr/bin/gpiodetect", "gpiofind": "/usr/bin/gpiofind",
    # busybox-static's awk has no math (sqrt, atan2): Debian's mawk instead
    "awk": "/usr/bin/mawk",
}


class Target:
    """What differs between the VM architectures: the QEMU system emulator
    and machine, the serial console, where the initramfs's busybox, real
    tools and shared libraries come from."""

    def __init__(self, arch, kernel_root=None, sysroot=None):
        self.arch = arch
        self.native = arch == "amd64"
        if self.native:
            self.qemu = "qemu-system-x86_64"
            self.package = "qemu-system-x86"
            self.console = "ttyS0"
            self.machine = []
            self.triplet = "x86_64-linux-gnu"
            self.timeout_factor = 1
        elif arch == "arm64":
            self.qemu = "qemu-system-aarch64"
            self.package = "qemu-system-arm"
            self.console = "ttyAMA0"
            # -cpu max with QEMU's cheap implementation-defined pointer
            # authentication (the architected QARMA one is slow under TCG).
            # -cpu cortex-a72 (a Pi 4's core) hung QEMU 7.2 at the guest's
            # timer set-up ("NR_IRQS: 64" the last line, 90 s).
            self.machine = ["-M", "virt", "-cpu", "max,pauth-impdef=on"]
            self.triplet = "aarch64-linux-gnu"
            # An emulated arm64 guest boots slower than an emulated x86-64
            # one (no PVH shortcut, a gzip'd Image; boot_smoke: /init at 33 s
            # guest uptime on a loaded host): the scenarios' own timeouts,
            # set for amd64, are doubled.
            self.timeout_factor = 2
        else:
            raise SystemExit(f"vm-harness: unknown --arch {arch} (amd64 or arm64)")
        # Roots searched for the target's busybox, tools and libraries, in
        # order ("/" for the host's own on amd64).
        self.roots = ["/"] if self.native else [r for r in (kernel_root, sysroot) if r]

    def kernel_link(self, link):
        return link if self.native else f"{link}-{self.arch}"

    def find(self, path):
        """A target file by its absolute path, in the first root having it."""
        for root in self.roots:
            cand = os.path.join(root, path.lstrip("/"))
            if os.path.lexists(cand):
                return cand
        return None

    def libraries(self, elf):
        """(target path, host file) of every shared library ELF needs,
        transitively, and of its dynamic loader."""
        if self.native:
            out = subprocess.run(["ldd", elf], capture_output=True, text=True)
            libs = []
            for line in out.stdout.splitlines():
                m = re.search(r"(/\S+)\s+\(0x", line)
                if m and os.path.exists(m.group(1)):
                    libs.append((m.group(1), os.path.realpath(m.group(1))))
            return libs
        found, todo = {}, [elf]
        libdirs = [f"/lib/{self.triplet}", f"/usr/lib/{self.triplet}", "/lib", "/usr/lib"]
        while todo:
            cur = todo.pop()
            text = subprocess.run(["readelf", "-dlW", cur], capture_output=True,
                                  text=True, check=True).stdout
            interp = re.search(r"Requesting program interpreter: (\S+)\]", text)
            wanted = []
            if interp:
                wanted.append(interp.group(1))
            for name in re.findall(r"\(NEEDED\)\s+Shared library: \[(\S+)\]", text):
                wanted += [os.path.join(d, name) for d in libdirs]
            seen_names = set()
            for path in wanted:
                name = os.path.basename(path)
                if name in seen_names or path in found:
                    continue
                host = self.find(path)
                if host and os.path.exists(host):
                    seen_names.add(name)
                    found[path] = os.path.realpath(host)
                    todo.append(found[path])
            for name in re.findall(r"\(NEEDED\)\s+Shared library: \[(\S+)\]", text):
                if name not in seen_names and not any(
                        os.path.basename(p) == name for p in found):
                    raise SystemExit(f"vm-harness: {cur} needs {name}, not in "
                                     f"{self.roots} (run .ci/cross-sysroot {self.arch})")
        return sorted(found.items())

    def strip_tool(self):
        return shutil.which("strip" if self.native else f"{self.triplet}-strip")


def log(msg):
    print(f"vm-harness: {msg}", flush=True)


def skip(msg):
    log(f"SKIP: {msg}")
    sys.exit(SKIP)


def parse_directives(path):
    d = {"kernel": "linux-6.1", "modules": [], "needs": [], "timeout": 120,
         "prepare": None}
    with open(path) as f:
        for line in f:
            if not line.startswith("#"):
                if line.strip():
                    break
                continue
            m = re.match(r"#\s*(kernel|modules|needs|timeout|prepare):\s*(.*)",
                         line)
            if not m:
                continue
            key, val = m.group(1), m.group(2).strip()
            if key in ("modules", "needs"):
                d[key] += val.split()
            elif key == "timeout":
                d[key] = int(val)
            else:
                d[key] = val
    return d


class Kernel:
    """One unpacked Debian kernel: $cache/<release>/root/{boot,lib/modules}."""

    def __init__(self, cache, link):
        path = os.path.join(cache, link)
        if not os.path.isdir(path):
            skip(f"no kernel {path} (run .ci/kernel-deps as root)")
        self.release = os.path.basename(os.path.realpath(path))
        self.root = os.path.join(path, "root")
        self.vmlinuz = os.path.join(self.root, "boot", f"vmlinuz-{self.release}")
        self.moddir = os.path.join(self.root, "lib", "modules", self.release)
        depfile = os.path.join(self.moddir, "modules.dep")
        if not os.path.isfile(self.vmlinuz) or not os.path.isfile(depfile):
            skip(f"kernel {self.release} incomplete in {path} "
                 "(run .ci/kernel-deps as root)")
        self.deps = {}    # module name -> (relative path, [dep rel paths])
        self.by_path = {}
        with open(depfile) as f:
            for line in f:
                rel, _, rest = line.partition(":")
                name = self.module_name(rel)
                self.deps[name] = (rel, rest.split())
                self.by_path[rel] = name

    @staticmethod
    def module_name(rel):
        base = os.path.basename(rel)
        base = re.sub(r"\.ko(\.xz|\.zst|\.gz)?$", "", base)
        return base.replace("-", "_")

    def closure(self, names):
        """Relative paths of the modules and everything they depend on."""
        out, todo = [], [n.replace("-", "_") for n in names]
        seen = set()
        while todo:
            name = todo.pop()
            if name in seen:
                continue
            seen.add(name)
            if name not in self.deps:
                raise SystemExit(f"vm-harness: module '{name}' not in "
                                 f"{self.release}'s modules.dep")
            rel, deps = self.deps[name]
            out.append(rel)
            todo += [self.by_path[d] for d in deps]
        return out


class Initramfs:
    """A staging tree written out as a newc cpio archive."""

    def __init__(self, root, target):
        self.target = target
        shutil.rmtree(root, ignore_errors=True)
        os.makedirs(root)
        self.root = root
        for d in ("bin", "sbin", "usr/bin", "usr/sbin", "lib", "lib64",
                  "proc", "sys", "dev", "tmp", "run", "etc", "scenario",
                  "var/lib/compassd", "etc/compassd"):
            os.makedirs(os.path.join(root, d), exist_ok=True)

    def dest(self, path):
        d = os.path.join(self.root, path.lstrip("/"))
        os.makedirs(os.path.dirname(d), exist_ok=True)
        return d

    def add_file(self, src, dst, mode=None):
        d = self.dest(dst)
        shutil.copyfile(src, d)
        os.chmod(d, mode if mode is not None else os.stat(src).st_mode & 0o777)

    def add_text(self, dst, text, mode=0o644):
        d = self.dest(dst)
        with open(d, "w") as f:
            f.write(text)
        os.chmod(d, mode)

    def add_binary(self, src, dst, strip=False):
        """An ELF with the shared libraries ldd resolves, at their paths;
        strip drops debug info (a RelWithDebInfo compassd is ~35 MB)."""
        strip_tool = self.target.strip_tool()
        if strip and strip_tool:
            subprocess.run([strip_tool, "--strip-debug", "-o", self.dest(dst), src],
                           check=True)
            os.chmod(self.dest(dst), 0o755)
        else:
            self.add_file(src, dst, 0o755)
        for lib, host in self.target.libraries(src):
            if not os.path.exists(self.dest(lib)):
                self.add_file(host, lib, 0o755)

    def add_busybox(self):
        bb = self.target.find("/bin/busybox")
        if not bb or not os.path.exists(bb):
            skip(f"/bin/busybox missing in {self.target.roots} (apt-get install "
                 "busybox-static; arm64: .ci/kernel-deps-arm64)")
        self.add_file(bb, "/bin/busybox", 0o755)
        # The applet list comes from the host's busybox-static (the same
        # Debian package and configuration as the target's, which the host
        # cannot run).
        lister = bb if self.target.native else "/bin/busybox"
        if not os.path.exists(lister):
            skip("/bin/busybox missing (apt-get install busybox-static)")
        applets = subprocess.run([lister, "--list-full"], capture_output=True,
                                 text=True, check=True).stdout.split()
        for full in applets:
            name = os.path.basename(full)
            if name in REAL_TOOLS or name == "busybox":
                continue
            link = self.dest("/" + full)
            if not os.path.lexists(link):
                os.symlink("/bin/busybox", link)

    def add_modules(self, kernel, names):
        self.kernel_moddir = kernel.moddir
        if not names:
            return
        modroot = f"/lib/modules/{kernel.release}"
        for rel in kernel.closure(names):
            src = os.path.join(kernel.moddir, rel)
            plain = re.sub(r"\.(xz|zst|gz)$", "", rel)
            d = self.dest(f"{modroot}/{plain}")
            if rel.endswith(".xz"):
                with lzma.open(src) as fi, open(d, "wb") as fo:
                    shutil.copyfileobj(fi, fo)
            elif rel.endswith((".zst", ".gz")):
                raise SystemExit(f"vm-harness: unsupported compression {rel}")
            else:
                shutil.copyfile(src, d)
        self.depmod(kernel.release)

    def add_extra_module(self, kernel, ko):
        self.kernel_moddir = kernel.moddir
        self.add_file(ko, f"/lib/modules/{kernel.release}/extra/"
                      f"{os.path.basename(ko)}", 0o644)
        self.depmod(kernel.release)

    def depmod(self, release):
        # busybox modprobe reads modules.dep (names resolve through it);
        # modules.builtin lets it treat built-in drivers as present.
        moddir = self.dest(f"/lib/modules/{release}/x")[:-2]
        for f in ("modules.order", "modules.builtin", "modules.builtin.modinfo"):
            src = os.path.join(self.kernel_moddir, f)
            if os.path.exists(src) and not os.path.exists(os.path.join(moddir, f)):
                shutil.copyfile(src, os.path.join(moddir, f))
        subprocess.run(["depmod", "-b", self.root, release], check=True)

    def write(self, path):
        files = []
        for dirpath, dirnames, filenames in os.walk(self.root):
            for n in dirnames + filenames:
                files.append(os.path.relpath(os.path.join(dirpath, n), self.root))
        files.sort()
        with open(path, "wb") as out:
            subprocess.run(["cpio", "--quiet", "-o", "-H", "newc", "-R", "0:0"],
                           input="\n".join(files).encode(), stdout=out,
                           cwd=self.root, check=True)
        return os.path.getsize(path)


def uncompressed_kernel(kernel, work_root):
    """The vmlinux ELF inside Debian's bzImage, booted through its PVH entry
    point: under TCG, decompressing the bzImage in the guest costs 10-15 s
    per boot (xz on 6.1, zstd on 6.12); unpacking it once on the host saves
    that on every scenario. Cached per release in the work dir."""
    out_dir = os.path.join(work_root, "vmlinux", kernel.release)
    elf = os.path.join(out_dir, "vmlinux")
    os.makedirs(out_dir, exist_ok=True)
    with open(os.path.join(out_dir, ".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if os.path.exists(elf):
            return elf
        data = open(kernel.vmlinuz, "rb").read()
        for magic in (b"\xfd7zXZ\x00", b"\x28\xb5\x2f\xfd"):
            off = data.find(magic)
            while off >= 0:
                body = b""
                if magic.startswith(b"\xfd"):
                    try:
                        body = lzma.LZMADecompressor(lzma.FORMAT_XZ).decompress(data[off:])
                    except lzma.LZMAError:
                        body = b""
                elif shutil.which("zstd"):
                    # zstd exits 1 on the bzImage's trailing bytes after the
                    # frame; the decompressed frame is complete nonetheless.
                    body = subprocess.run(["zstd", "-dcq"], input=data[off:],
                                          capture_output=True).stdout
                if body[:4] == b"\x7fELF":
                    with open(elf + ".tmp", "wb") as f:
                        f.write(body)
                    os.rename(elf + ".tmp", elf)
                    return elf
                off = data.find(magic, off + 1)
        log(f"cannot unpack {kernel.vmlinuz} (zstd missing?); booting the bzImage")
        return kernel.vmlinuz


def build_gpio_sim(kernel, work_root, kernel_cache):
    """gpio-sim.ko built out of tree from linux-source-6.1 against the
    matching linux-headers (Debian ships no gpio-sim); cached per release."""
    out_dir = os.path.join(work_root, "gpio-sim", kernel.release)
    ko = os.path.join(out_dir, "gpio-sim.ko")
    os.makedirs(out_dir, exist_ok=True)
    with open(os.path.join(out_dir, ".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if os.path.exists(ko):
            return ko
        headers = f"/usr/src/linux-headers-{kernel.release}"
        major = ".".join(kernel.release.split(".")[:2])
        source = f"/usr/src/linux-source-{major}.tar.xz"
        if not os.path.isdir(headers) or not os.path.exists(source):
            skip(f"gpio-sim needs {headers} and {source} (run .ci/kernel-deps)")
        src_dir = os.path.join(out_dir, "src")
        shutil.rmtree(src_dir, ignore_errors=True)
        os.makedirs(src_dir)
        wanted = {"drivers/gpio/gpio-sim.c": "gpio-sim-main.c",
                  "kernel/irq/irq_sim.c": "irq_sim.c",
                  "drivers/gpio/gpiolib.h": "gpiolib.h"}
        t0 = time.time()
        unpacked = os.path.join(kernel_cache, f"linux-source-{major}")
        if os.path.exists(os.path.join(unpacked, ".complete")):
            for tail, name in wanted.items():
                shutil.copyfile(os.path.join(unpacked, tail), os.path.join(src_dir, name))
        else:
            with tarfile.open(source) as tar:
                for member in tar:
                    tail = member.name.split("/", 1)[-1]
                    if tail in wanted:
                        data = tar.extractfile(member).read()
                        with open(os.path.join(src_dir, wanted[tail]), "wb") as f:
                            f.write(data)
        missing = [k for k, v in wanted.items()
                   if not os.path.exists(os.path.join(src_dir, v))]
        if missing:
            raise SystemExit(f"vm-harness: {source} lacks {missing}")
        # Out of tree, irq_sim.c cannot reach irq_to_desc() (not exported):
        # generic_handle_irq_safe() runs the same handle_simple_irq flow
        # handler through an exported entry point.
        irq_sim = os.path.join(src_dir, "irq_sim.c")
        text = open(irq_sim).read()
        patched = text.replace("handle_simple_irq(irq_to_desc(irqnum));",
                               "generic_handle_irq_safe(irqnum);")
        if patched == text and "irq_to_desc(" in text:
            raise SystemExit(f"vm-harness: {source}: irq_sim.c changed, "
                             "adapt the irq_to_desc() substitution")
        open(irq_sim, "w").write(patched)
        # irq_sim.c is built into the module: Debian's kernel has no
        # CONFIG_IRQ_SIM, so irq_domain_create_sim() is not exported.
        with open(os.path.join(src_dir, "Kbuild"), "w") as f:
            f.write("obj-m := gpio-sim.o\n"
                    "gpio-sim-y := gpio-sim-main.o irq_sim.o\n"
                    "ccflags-y := -I$(src)\n")
        r = subprocess.run(["make", "-C", headers, f"M={src_dir}", "-j2",
                            "modules"], capture_output=True, text=True)
        if r.returncode != 0:
            sys.stdout.write(r.stdout[-4000:] + r.stderr[-4000:])
            raise SystemExit("vm-harness: building gpio-sim failed")
        shutil.copyfile(os.path.join(src_dir, "gpio-sim.ko"), ko + ".tmp")
        os.rename(ko + ".tmp", ko)
        log(f"built gpio-sim.ko for {kernel.release} in {time.time()-t0:.1f} s")
        return ko


def boot(kernel_image, initrd, timeout_s, log_path, tcg_thread="single",
         append_extra="", target=None):
    target = target or Target("amd64")
    qemu = shutil.which(target.qemu)
    if not qemu:
        skip(f"{target.qemu} missing (apt-get install {target.package})")
    # Two vCPUs on ONE host thread (thread=single), not multi-threaded TCG.
    # The guest kernel rewrites its own code at boot (static keys such as
    # __sched_clock_stable and timers_nohz_active, patched through int3 by
    # text_poke_bp). Under QEMU 7.2's multi-threaded TCG the other vCPU can
    # still run a translation taken while the int3 was there after the
    # patch is complete and the kernel has dropped its handler for it:
    # "Oops: int3" in sched_clock_cpu or enqueue_timer ~2 s into the boot
    # and a panic, no verdict. Measured on Debian 12's 6.12 kernel with
    # `--scenario scenarios/iio_buffered_probe.sh --boots 60
    # [--tcg-thread multi]`: thread=multi oopsed 2 boots in 120,
    # thread=single none in 180. With one thread a store to translated code
    # invalidates it before the other vCPU runs again, as on hardware. The
    # scenarios keep an SMP guest. The arm64 guest keeps the same one thread,
    # so the scenarios' timing sees the same kind of machine.
    # no_timer_check (x86): the kernel's IO-APIC timer check counts timer
    # interrupts during a short busy loop; an emulated guest on a loaded
    # host can miss them and panic ("IO-APIC + timer doesn't work!", met
    # by iio_buffered_probe and boot_smoke while other builds ran). The
    # check guards against broken chipsets, which QEMU's is not.
    timer = "no_timer_check " if target.console == "ttyS0" else ""
    cpu = ["-cpu", "max"] if target.native else []
    cmd = ["nice", "-n", "10", qemu] + target.machine + [
           "-accel", f"tcg,thread={tcg_thread}"] + cpu + [
           "-smp", "2", "-m", "512", "-nographic", "-no-reboot",
           "-nic", "none", "-kernel", kernel_image, "-initrd", initrd,
           "-append", f"console={target.console} oops=panic panic=-1 quiet loglevel=4 "
                      "rdinit=/init " + timer + append_extra]
    log("boot: " + " ".join(shlex.quote(c) for c in cmd))
    t0 = time.time()
    verdict, detail, init_at, oops = None, "", None, ""
    with open(log_path, "w") as logf:
        p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                             stdin=subprocess.DEVNULL)
        os.set_blocking(p.stdout.fileno(), False)
        buf = b""
        deadline = t0 + timeout_s
        while True:
            if time.time() > deadline:
                p.kill()
                detail = f"timed out after {timeout_s} s"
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
                    if "COMPASSD-VM-INIT" in line and init_at is None:
                        init_at = time.time() - t0
                    m = RESULT_RE.search(line)
                    if m:
                        verdict, detail = m.group(1), m.group(3).strip()
                    m = OOPS_RE.search(line)
                    if m and not oops:
                        oops = m.group(1).strip()
            elif p.poll() is not None:
                break
            else:
                time.sleep(0.05)
        p.wait()
    if verdict is None and oops:
        detail = f"{KERNEL_DIED}: {oops}"
    return verdict, detail, time.time() - t0, init_at


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", required=True)
    ap.add_argument("--kernel-cache",
                    default=os.environ.get("COMPASSD_KERNEL_CACHE", "/work/kernel-cache"))
    ap.add_argument("--work-dir", required=True,
                    help="scratch dir (build tree): initramfs, logs, gpio-sim cache")
    ap.add_argument("--binary", action="append", default=[],
                    help="NAME=PATH: an ELF packed as /usr/bin/NAME")
    ap.add_argument("--file", action="append", default=[],
                    help="DEST=SRC: a file copied into the initramfs at DEST")
    ap.add_argument("--kernel", help="override the scenario's kernel link")
    ap.add_argument("--arch", choices=["amd64", "arm64"], default="amd64",
                    help="the VM's architecture; arm64 boots <kernel link>-arm64 "
                         "(.ci/kernel-deps-arm64) under qemu-system-aarch64 -M virt")
    ap.add_argument("--sysroot",
                    help="arm64: the cross build's sysroot (.ci/cross-sysroot arm64), "
                         "where the packed binaries' shared libraries are found")
    ap.add_argument("--boots", type=int, default=1,
                    help="boot the same initramfs N times and count the outcomes "
                         "(a failed boot's console is kept as console.<i>.log)")
    ap.add_argument("--tcg-thread", choices=["single", "multi"], default="single",
                    help="QEMU's TCG threading; multi oopses the 6.12 guest now "
                         "and then (see boot()), kept to measure that")
    ap.add_argument("--shared-dir",
                    default=os.path.normpath(os.path.join(HERE, "..", "..", "..", "shared")),
                    help="the read-only shared data dir ({shared} in a prepare line)")
    args = ap.parse_args()
    if args.boots < 1:
        ap.error(f"--boots {args.boots}: boot at least once")

    scenario = os.path.abspath(args.scenario)
    name = os.path.basename(scenario).removesuffix(".sh")
    d = parse_directives(scenario)
    target = Target(args.arch)
    kernel = Kernel(args.kernel_cache, target.kernel_link(args.kernel or d["kernel"]))
    if not target.native:
        target = Target(args.arch, kernel.root, args.sysroot)
    binaries = dict(b.split("=", 1) for b in args.binary)
    work = os.path.join(os.path.abspath(args.work_dir), name)
    os.makedirs(work, exist_ok=True)

    t0 = time.time()
    fs = Initramfs(os.path.join(work, "root"), target)
    fs.add_busybox()
    for tool, path in REAL_TOOLS.items():
        host = target.find(path)
        if host and os.path.exists(host):
            fs.add_binary(host if target.native else os.path.realpath(host),
                          os.path.join(os.path.dirname(path), tool))
    for need in d["needs"]:
        if need == "gpio-sim":
            continue
        if need not in binaries or not os.path.exists(binaries[need]):
            raise SystemExit(f"vm-harness: scenario needs '{need}': pass "
                             f"--binary {need}=PATH (built by the main build)")
    for bname, path in binaries.items():
        fs.add_binary(path, f"/usr/bin/{bname}", strip=True)
    for spec in args.file:
        dst, src = spec.split("=", 1)
        fs.add_file(src, dst)
    fs.add_modules(kernel, d["modules"])
    if "gpio-sim" in d["needs"] and not target.native:
        raise SystemExit(f"vm-harness: gpio-sim is built for the amd64 kernels only "
                         f"(scenario {name}, --arch {args.arch})")
    if "gpio-sim" in d["needs"]:
        fs.add_extra_module(kernel, build_gpio_sim(kernel, os.path.abspath(args.work_dir),
                                                args.kernel_cache))
    if d["prepare"]:
        argv = [a.replace("{shared}", args.shared_dir) for a in shlex.split(d["prepare"])]
        if argv[0].endswith(".py"):
            argv = [sys.executable, os.path.join(HERE, argv[0])] + argv[1:]
        r = subprocess.run(argv, capture_output=True, text=True, cwd=HERE,
                           env=dict(os.environ, COMPASSD_VM_WORK=work))
        if r.returncode != 0:
            sys.stdout.write(r.stderr)
            raise SystemExit(f"vm-harness: prepare step failed: {d['prepare']}")
        fs.add_text("/scenario/prepared.txt", r.stdout)
    fs.add_file(os.path.join(HERE, "init.sh"), "/init", 0o755)
    fs.add_file(os.path.join(HERE, "vmlib.sh"), "/scenario/vmlib.sh", 0o644)
    fs.add_file(scenario, "/scenario/scenario.sh", 0o755)
    fs.add_text("/scenario/name", name + "\n")
    initrd = os.path.join(work, "initramfs.cpio")
    size = fs.write(initrd)
    t_build = time.time() - t0
    d["timeout"] *= target.timeout_factor
    log(f"initramfs {size/1e6:.1f} MB built in {t_build:.1f} s; kernel "
        f"{kernel.release}; timeout {d['timeout']} s")

    # arm64: Debian's vmlinuz is a gzip'd Image, which QEMU unpacks on the
    # host at load time (no in-guest decompression to save).
    image = (uncompressed_kernel(kernel, os.path.abspath(args.work_dir)) if target.native
             else kernel.vmlinuz)
    outcomes = {"PASS": 0, "FAIL": 0, "kernel died": 0, "no verdict": 0}
    for i in range(1, args.boots + 1):
        console = os.path.join(work, "console.log")
        verdict, detail, t_vm, t_init = boot(image, initrd, d["timeout"], console,
                                             args.tcg_thread, target=target)
        init_s = f"{t_init:.1f} s" if t_init is not None else "never"
        if verdict != "PASS" and args.boots > 1:
            kept = os.path.join(work, f"console.{i}.log")
            os.replace(console, kept)
            console = kept
        log(f"{name}: {verdict or 'NO VERDICT'} {detail} (VM {t_vm:.1f} s, /init "
            f"reached at {init_s}, initramfs {t_build:.1f} s; log {console})")
        outcome = verdict or ("kernel died" if detail.startswith(KERNEL_DIED)
                              else "no verdict")
        outcomes[outcome] += 1
    if args.boots > 1:
        log(f"{name}: {args.boots} boots, tcg thread={args.tcg_thread}: " +
            ", ".join(f"{v} {k}" for k, v in outcomes.items()))
    return 0 if outcomes["PASS"] == args.boots else 1


if __name__ == "__main__":
    sys.exit(main())
