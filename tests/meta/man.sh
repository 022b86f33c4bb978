#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# The man pages read the same from the tree (man -l docs/man/flexrig.1) as
# installed: each .TH line names VERSION's version, no @PLACEHOLDER@ is
# left in any page, and man renders each without a warning.
. tests/lib.sh

v=$(cat VERSION)
n=0
for m in docs/man/*.[158]; do
	n=$((n + 1))
	sed -n 2p "$m" | grep -q "^\.TH [^ ]* [158] [0-9]* \"flexrig $v\" " ||
		fail "$m: its .TH line names no 'flexrig $v': $(sed -n 2p "$m")"
	if grep -n '@[A-Z_]*@' "$m"; then fail "$m: a placeholder is left in it"; fi
	MANWIDTH=80 LC_ALL=C.UTF-8 man --warnings -l "$m" >"$T/out" 2>"$T/err" </dev/null ||
		fail "man -l $m failed: $(cat "$T/err")"
	if [ -s "$T/err" ]; then fail "man -l $m warns: $(cat "$T/err")"; fi
	grep -q "flexrig $v" "$T/out" || fail "man -l $m does not show 'flexrig $v'"
done
echo "man: $n pages at flexrig $v"
exit 0
