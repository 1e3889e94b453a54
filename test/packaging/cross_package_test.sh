#!/bin/bash
# cross_package_test.sh SOURCE_DIR BUILD_DIR ARCH [CMAKE_ARGS...]
#
# The ARM half of the Debian packages (src/packaging, the same CPack rules
# as package_test.sh): a cross build for ARCH (arm64, armhf) in BUILD_DIR
# with CMAKE_INSTALL_PREFIX=/usr, then `cmake --build BUILD_DIR --target
# package`, which runs dpkg-shlibdeps against the target sysroot's shlibs
# and symbols files (src/packaging/dpkg-query-sysroot). Only the
# architecture-dependent packages are built for the target, compassd and
# compassd-tools; the Architecture: all ones (the LCM types for C++, Python,
# Java) are the native build's (package_test.sh). Checks:
#   * dpkg-deb --info and --contents of both (printed);
#   * Architecture: ARCH; the executables are ELF for the target's machine;
#   * the daemon package's file list (the daemon, compassctl, the unit,
#     sysusers.d, udev, the conffile, the man pages, copyright/changelog);
#   * Depends from dpkg-shlibdeps with the target's library packages
#     (liblcm1, libc6, libstdc++6, libsodium23, as the sysroot's symbols
#     files version them), none of OpenCV or Java in the daemon's, OpenCV in
#     the tools';
#   * the packaged daemon (run under QEMU user-mode emulation through
#     binfmt_misc, .ci/cross-binfmt, QEMU_LD_PREFIX=<sysroot>) accepts the
#     packaged config with --check-config;
#   * lintian: 0 errors (its warnings and infos are printed).
# Needs dpkg-dev, lintian, the cross toolchain and the sysroot
# (.ci/cross-test sets them up). Label "package" of the cross build tree.
set -euo pipefail
src=$1; build=$2; arch=$3; shift 3
jobs=${COMPASSD_TEST_JOBS:-$(nproc)}
. "$(dirname "$0")/package_lib.sh"
case "$arch" in
  arm64) machine=AArch64 ;;
  armhf) machine=ARM ;;
  *) fail "unknown architecture $arch (arm64 or armhf)" ;;
esac

start=$SECONDS
# Debian's own optimisation level (dpkg-buildflags: -O2) without -g (cpack
# strips the binaries anyway).
build_packages "$src" "$build" "$arch cross" \
               -DCMAKE_TOOLCHAIN_FILE="$src/.ci/toolchains/$arch.cmake" \
               "-DCMAKE_CXX_FLAGS_RELEASE=-O2 -DNDEBUG" "-DCMAKE_C_FLAGS_RELEASE=-O2 -DNDEBUG" "$@"
sysroot=$(sed -n 's/^COMPASSD_SYSROOT:PATH=//p' "$build/CMakeCache.txt")
[ -d "$sysroot" ] || fail "no COMPASSD_SYSROOT in $build/CMakeCache.txt"

cd "$build"
declare -A deb
for p in compassd compassd-tools; do
  f=$(ls ${p}_*_"$arch".deb 2>/dev/null | head -1)
  [ -n "$f" ] || fail "no package ${p}_*_$arch.deb in $build ($(ls *.deb 2>/dev/null | tr '\n' ' '))"
  deb[$p]=$f
done
ok "packages: ${deb[*]}"

for p in compassd compassd-tools; do
  echo "== dpkg-deb --info ${deb[$p]}"
  dpkg-deb --info "${deb[$p]}" | sed 's/^/    /'
  echo "== dpkg-deb --contents ${deb[$p]}"
  dpkg-deb --contents "${deb[$p]}" | sed 's/^/    /'
  [ "$(field $p Architecture)" = "$arch" ] || fail "$p: Architecture $(field $p Architecture), not $arch"
done

for f in /usr/sbin/compassd /usr/bin/compassctl /lib/systemd/system/compassd.service \
         /usr/lib/sysusers.d/compassd.conf /lib/udev/rules.d/60-compassd.rules \
         /etc/compassd/compassd.toml /usr/share/man/man8/compassd.8.gz \
         /usr/share/man/man1/compassctl.1.gz /usr/share/doc/compassd/copyright \
         /usr/share/doc/compassd/changelog.Debian.gz; do
  files "${deb[compassd]}" | grep -qx -- "$f" || fail "compassd lacks $f"
done
for f in /usr/bin/compass-replay /usr/bin/compass-sim /usr/bin/compass-bench; do
  files "${deb[compassd-tools]}" | grep -qx -- "$f" || fail "compassd-tools lacks $f"
done
ok "file lists"

root=$(mktemp -d); trap 'rm -rf "$root"' EXIT
dpkg-deb -x "${deb[compassd]}" "$root/d"
dpkg-deb -x "${deb[compassd-tools]}" "$root/t"
for exe in "$root/d/usr/sbin/compassd" "$root/d/usr/bin/compassctl" "$root/t/usr/bin/compass-sim"; do
  readelf -h "$exe" | grep -q "Machine: *.*$machine" ||
    fail "${exe#"$root"/?} is not an $machine executable: $(readelf -h "$exe" | grep Machine)"
done
ok "executables are ELF $machine"

daemon_depends=$(field compassd Depends)
echo "    compassd Depends: $daemon_depends"
for lib in liblcm1 libc6 libstdc++6 libsodium23 systemd; do
  echo "$daemon_depends" | grep -q "$lib" || fail "compassd Depends lacks $lib (dpkg-shlibdeps?)"
done
if echo "$daemon_depends" | grep -qi 'opencv\|java\|jre\|jdk\|python'; then
  fail "compassd depends on OpenCV, Java or Python: $daemon_depends"
fi
tools_depends=$(field compassd-tools Depends)
echo "    compassd-tools Depends: $tools_depends"
echo "$tools_depends" | grep -q 'libopencv-imgcodecs' || fail "compassd-tools Depends lacks OpenCV"
ok "Depends from dpkg-shlibdeps against the $arch sysroot"

# The packaged daemon on the target's loader and libraries (user-mode QEMU).
QEMU_LD_PREFIX=$sysroot "$root/d/usr/sbin/compassd" --check-config "$root/d/etc/compassd/compassd.toml" \
  >/dev/null || fail "the packaged $arch compassd --check-config rejects the packaged config"
ok "the packaged $arch compassd accepts /etc/compassd/compassd.toml (--check-config, under QEMU)"

lint_packages "$arch" "${deb[@]}"
ok "$arch packages: total $((SECONDS - start)) s"
