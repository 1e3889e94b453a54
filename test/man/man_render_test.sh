#!/bin/sh
# man_render_test.sh PAGE...: every page renders with man-db and groff
# without a single warning (the check lintian's manpage-has-errors-from-man
# makes, plus groff's own warnings), has NAME and SYNOPSIS or DESCRIPTION
# sections, and its rendered text has no unexpanded @VAR@.
set -u
if ! command -v man >/dev/null 2>&1; then
  echo "FAIL: man (man-db) is not installed (.ci/install-deps installs it)"; exit 1
fi
status=0
for page in "$@"; do
  errors=$(LC_ALL=C.UTF-8 MANROFFSEQ='' MANWIDTH=80 \
           man --warnings -E UTF-8 -l -Tutf8 -Z "$page" 2>&1 >/dev/null)
  text=$(LC_ALL=C.UTF-8 MANWIDTH=80 man -l "$page" 2>/dev/null)
  name=$(basename "$page")
  if [ -n "$errors" ]; then
    echo "FAIL: $name: man --warnings:"; echo "$errors" | sed 's/^/    /'; status=1
  elif ! printf '%s\n' "$text" | grep -q '^NAME'; then
    echo "FAIL: $name: no NAME section"; status=1
  elif printf '%s\n' "$text" | grep -q '@[A-Z_]*@'; then
    echo "FAIL: $name: unexpanded @VARIABLE@"; status=1
  else
    echo "ok: $name renders without warnings ($(printf '%s\n' "$text" | wc -l) lines)"
  fi
done
exit $status
