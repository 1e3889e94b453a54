#!/bin/bash
# package_test.sh SOURCE_DIR BUILD_DIR [CMAKE_ARGS...]
#
# Builds the Debian packages the way a packager does (a Release build with
# CMAKE_INSTALL_PREFIX=/usr, then CPack's DEB generator: `cmake --build
# BUILD_DIR --target package`) and checks what came out:
#   * the five packages exist; each one's file list has what it must and
#     nothing it must not (the daemon package: no tools, no OpenCV, no Java);
#   * Depends from dpkg-shlibdeps (liblcm1, libc6 ...), none of OpenCV or
#     Java in compassd's; compassd-tools depends on OpenCV's libraries;
#   * /etc/compassd/compassd.toml is a conffile, selects source = "iio" and
#     passes the built daemon's --check-config;
#   * the maintainer scripts are sh-clean (sh -n) and do what Debian's
#     conventions say (sysusers, udev, enable/start, restart, stop, purge);
#   * the Python module imports with the system /usr/bin/python3 and round-
#     trips a message; the jar has the classes and names lcm.jar;
#   * lintian: 0 errors; its warnings and infos are printed.
# Prints each package's size and file list. Needs dpkg-dev, lintian.
set -euo pipefail
src=$1; build=$2; shift 2
jobs=${COMPASSD_TEST_JOBS:-$(nproc)}
. "$(dirname "$0")/package_lib.sh"

start=$SECONDS
build_packages "$src" "$build" Release "$@"

cd "$build"
version=$(sed -n 's/^CPACK_PACKAGE_VERSION:.*=//p' CMakeCache.txt)
declare -A deb
for p in compassd compassd-tools compassd-lcmtypes-dev python3-compassd libcompassd-lcmtypes-java; do
  f=$(ls ${p}_*.deb 2>/dev/null | head -1)
  [ -n "$f" ] || fail "no package $p in $build ($(ls *.deb 2>/dev/null | tr '\n' ' '))"
  deb[$p]=$f
done
ok "five packages: ${deb[*]}"

has() { files "${deb[$1]}" | grep -qx -- "$2" || fail "$1 lacks $2"; }
hasnt() { if files "${deb[$1]}" | grep -q -- "$2"; then fail "$1 has $2: $(files "${deb[$1]}" | grep -- "$2" | head -3 | tr '\n' ' ')"; fi; }

# ---- file lists
for f in /usr/sbin/compassd /usr/bin/compassctl /lib/systemd/system/compassd.service \
         /usr/lib/sysusers.d/compassd.conf /lib/udev/rules.d/60-compassd.rules \
         /etc/compassd/compassd.toml /usr/share/man/man8/compassd.8.gz \
         /usr/share/man/man1/compassctl.1.gz /usr/share/man/man5/compassd.toml.5.gz \
         /usr/share/doc/compassd/copyright /usr/share/doc/compassd/changelog.Debian.gz; do
  has compassd "$f"
done
hasnt compassd 'compass-\(bench\|sim\|replay\|spy\)'
hasnt compassd '\.jar$'
hasnt compassd '\.py$'
for f in /usr/bin/compass-replay /usr/bin/compass-sim /usr/bin/compass-bench /usr/bin/compass-spy \
         /usr/share/man/man1/compass-replay.1.gz /usr/share/man/man1/compass-sim.1.gz \
         /usr/share/man/man1/compass-bench.1.gz /usr/share/man/man1/compass-spy.1.gz \
         /usr/share/doc/compassd-tools/copyright; do
  has compassd-tools "$f"
done
hasnt compassd-tools 'sbin/compassd$'
for t in heading_t calibration_t status_t raw_t command_t; do
  has compassd-lcmtypes-dev "/usr/include/compassd/lcmtypes/compassd/$t.hpp"
  has compassd-lcmtypes-dev "/usr/share/compassd/lcmtypes/$t.lcm"
  has python3-compassd "/usr/lib/python3/dist-packages/compassd/$t.py"
done
has python3-compassd /usr/lib/python3/dist-packages/compassd/__init__.py
has libcompassd-lcmtypes-java /usr/share/java/compassd-lcmtypes.jar
ok "file lists"

# ---- Depends
daemon_depends=$(field compassd Depends)
echo "    compassd Depends: $daemon_depends"
for lib in liblcm1 libc6 libstdc++6 systemd; do
  echo "$daemon_depends" | grep -q "$lib" || fail "compassd Depends lacks $lib (dpkg-shlibdeps?)"
done
if echo "$daemon_depends" | grep -qi 'opencv\|java\|jre\|jdk\|python'; then
  fail "compassd depends on OpenCV, Java or Python: $daemon_depends"
fi
tools_depends=$(field compassd-tools Depends)
echo "    compassd-tools Depends: $tools_depends"
echo "$tools_depends" | grep -q 'libopencv-imgcodecs' || fail "compassd-tools Depends lacks OpenCV"
echo "$tools_depends" | grep -q 'liblcm-java' || fail "compassd-tools Depends lacks liblcm-java"
for p in compassd-lcmtypes-dev python3-compassd libcompassd-lcmtypes-java; do
  [ "$(field $p Architecture)" = all ] || fail "$p is not Architecture: all"
done
ok "Depends: no OpenCV, Java or Python in compassd's; architectures $(field compassd Architecture)/all"

# ---- conffile, config, scripts
ctl=$(mktemp -d); trap 'rm -rf "$ctl"' EXIT
dpkg-deb -e "${deb[compassd]}" "$ctl/DEBIAN"
dpkg-deb -x "${deb[compassd]}" "$ctl/root"
grep -qx /etc/compassd/compassd.toml "$ctl/DEBIAN/conffiles" || fail "compassd.toml is not a conffile"
grep -q '^source = "iio"' "$ctl/root/etc/compassd/compassd.toml" ||
  fail "the packaged config does not select source = \"iio\""
grep -q '^source = "sim"' "$src/config/compassd.toml" ||
  fail "the demo config/compassd.toml no longer selects the simulator"
"$ctl/root/usr/sbin/compassd" --check-config "$ctl/root/etc/compassd/compassd.toml" >/dev/null ||
  fail "the packaged compassd --check-config rejects the packaged config"
ok "conffile /etc/compassd/compassd.toml: source = \"iio\", accepted by --check-config"
for s in postinst prerm postrm; do
  [ -x "$ctl/DEBIAN/$s" ] || fail "$s missing or not executable"
  sh -n "$ctl/DEBIAN/$s" || fail "$s: sh -n"
done
grep -q 'systemd-sysusers.*compassd.conf' "$ctl/DEBIAN/postinst" || fail "postinst: no sysusers"
grep -q 'udevadm control --reload' "$ctl/DEBIAN/postinst" || fail "postinst: no udev reload"
grep -q "deb-systemd-helper enable 'compassd.service'" "$ctl/DEBIAN/postinst" || fail "postinst: no enable"
grep -q '_action=restart' "$ctl/DEBIAN/postinst" || fail "postinst: no restart on upgrade"
grep -q "deb-systemd-invoke stop 'compassd.service'" "$ctl/DEBIAN/prerm" || fail "prerm: no stop"
grep -q 'purge' "$ctl/DEBIAN/postrm" && grep -q '/var/lib/private/compassd' "$ctl/DEBIAN/postrm" ||
  fail "postrm: purge does not remove the state"
if grep -q 'groupdel\|delgroup' "$ctl/DEBIAN/postrm"; then fail "postrm removes groups"; fi
ok "maintainer scripts (sh -n; sysusers, udev, enable/start/restart, stop, purge)"

# ---- Python with the system interpreter, Java jar
py=$(mktemp -d); dpkg-deb -x "${deb[python3-compassd]}" "$py"
/usr/bin/python3 -I -c "
import sys; sys.path.insert(0, '$py/usr/lib/python3/dist-packages')
import compassd
h = compassd.heading_t(); h.utime = 123; h.magnetic_heading_deg = 42.5
d = compassd.heading_t.decode(h.encode())
assert d.utime == 123 and d.magnetic_heading_deg == 42.5, d
print('    /usr/bin/python3 %s: compassd.heading_t round trip' % sys.version.split()[0])
" || fail "python3-compassd does not import with /usr/bin/python3"
rm -rf "$py"
jar=$(mktemp -d); dpkg-deb -x "${deb[libcompassd-lcmtypes-java]}" "$jar"
/usr/bin/python3 -I -c "
import zipfile
z = zipfile.ZipFile('$jar/usr/share/java/compassd-lcmtypes.jar')
assert 'compassd/heading_t.class' in z.namelist(), 'no compassd/heading_t.class'
assert 'Class-Path: lcm.jar' in z.read('META-INF/MANIFEST.MF').decode(), 'no Class-Path: lcm.jar'
" || fail "compassd-lcmtypes.jar: classes or manifest"
rm -rf "$jar"
ok "python3-compassd imports with /usr/bin/python3; the jar has the classes and Class-Path lcm.jar"

# ---- sizes and file lists
for p in "${!deb[@]}"; do
  echo "== ${deb[$p]}: $(stat -c %s "${deb[$p]}") bytes, Installed-Size $(field $p Installed-Size) KiB"
  files "${deb[$p]}" | grep -v '/$' | sed 's/^/    /'
done

# ---- lintian
lint_packages native "${deb[@]}"
ok "total $((SECONDS - start)) s"
