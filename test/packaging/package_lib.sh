# package_lib.sh — sourced by package_test.sh and cross_package_test.sh:
# what both do the same way to a packager's build of compassd.
#
#   fail MESSAGE / ok MESSAGE      the verdict lines (fail exits 1)
#   build_packages SRC BUILD LABEL [CMAKE_ARGS...]
#       configures BUILD from SRC as a packager does (Release,
#       CMAKE_INSTALL_PREFIX=/usr, no tests, Debian's hardening link flags:
#       full RELRO and immediate binding, which also keep the dynamic
#       linker's lazy symbol resolution out of the realtime loop's first
#       cycles), runs `cmake --build BUILD --target package` (CPack's DEB
#       generator) with $jobs jobs, and fails on any compiler warning
#       (FILE:LINE:COL: warning:; the build has no -Werror). Logs:
#       BUILD/package-test.{configure,build}.log.
#   files DEB                      its file list, one absolute path a line
#   field PACKAGE FIELD            a control field of ${deb[PACKAGE]}
#   lint_packages LABEL DEB...     lintian over the packages (in the current
#       directory's lintian.log, printed indented): fails on any error.
# Callers set -euo pipefail, $jobs and the associative array deb.

fail() { echo "FAIL: $*"; exit 1; }
ok() { echo "ok: $*"; }

build_packages() {
  local src=$1 build=$2 label=$3
  shift 3
  local start=$SECONDS
  mkdir -p "$build"
  cmake -S "$src" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_INSTALL_PREFIX=/usr \
        -DCOMPASSD_BUILD_TESTS=OFF "-DCMAKE_EXE_LINKER_FLAGS=-Wl,-z,relro -Wl,-z,now" "$@" \
        >"$build/package-test.configure.log" 2>&1 ||
    { cat "$build/package-test.configure.log"; fail "configure"; }
  rm -f "$build"/*.deb
  cmake --build "$build" -j "$jobs" --target package >"$build/package-test.build.log" 2>&1 ||
    { tail -60 "$build/package-test.build.log"; fail "cmake --build $build --target package"; }
  ok "$label build + cpack in $((SECONDS - start)) s"
  if grep -qE '^[^ ]+:[0-9]+:[0-9]+: warning:' "$build/package-test.build.log"; then
    grep -E '^[^ ]+:[0-9]+:[0-9]+: warning:' "$build/package-test.build.log" | head -20
    fail "the $label build has compiler warnings"
  fi
  ok "the $label build compiles without a warning"
}

files() { dpkg-deb -c "$1" | awk '{print $6}' | sed 's|^\./|/|'; }
field() { dpkg-deb -f "${deb[$1]}" "$2"; }

lint_packages() {
  local label=$1
  shift
  command -v lintian >/dev/null 2>&1 || fail "lintian is not installed"
  local start=$SECONDS errors warnings
  lintian --tag-display-limit 0 --display-info "$@" >lintian.log 2>&1 || true
  sed 's/^/    /' lintian.log
  errors=$(grep -c '^E: ' lintian.log || true)
  warnings=$(grep -c '^W: ' lintian.log || true)
  echo "lintian: $errors errors, $warnings warnings ($((SECONDS - start)) s)"
  [ "$errors" -eq 0 ] || fail "$label packages: lintian reports $errors errors"
  ok "$label packages: lintian 0 errors"
}
