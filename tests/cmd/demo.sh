#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# make demo's script (tools/demo.sh) ends with the report of its run: the
# last lines name one path to open, an absolute report.html that exists and
# is the report of that run, then the commands of the live page.
. tests/lib.sh

expect_exit 0 env DEMO_OUT="$T/demo" sh tools/demo.sh
path=$(grep -A1 '^Open the report of this run:$' "$T/out" | sed -n '2s/^ *//p')
[ "$path" = "$T/demo/report.html" ] || fail "the path to open is '$path', not $T/demo/report.html"
[ -s "$path" ] || fail "$path is not there"
grep -q '<html' "$path" || fail "$path is not a page"
[ -s "$T/demo/metrics.json" ] || fail "no metrics.json beside the report"
expect_out '^    \./flexrig web --socket '
expect_out 'http://127\.0\.0\.1:8080/'
echo "demo: report at $path"
exit 0
