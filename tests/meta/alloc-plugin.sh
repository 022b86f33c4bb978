#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# A control plugin's step runs on the RT thread, under the same rule as
# the built-in laws: no heap call (tests/meta/alloc.sh's mechanism,
# build/tools/alloccount with the preloaded interposer counting the RT
# thread's calls, here over one experiment with the plugin).  Both
# example plugins pass; tests/plugins/misbehave.c with mode alloc (a
# malloc and a free in every step from 0.5 s) is caught, counted and
# failed.
. tests/lib.sh

P=$1/preload/libinterpose.so
[ -e "$P" ] || fail "no $P (make check builds it)"
[ -x "$1/tools/alloccount" ] || fail "no $1/tools/alloccount (make check builds it)"
plugin_cc "$T/bad.so" tests/plugins/misbehave.c
count() {
	LD_PRELOAD=$P ASAN_OPTIONS=${ASAN_OPTIONS:-}${ASAN_OPTIONS:+:}verify_asan_link_order=0 \
		"$1/tools/alloccount" "$T" "$2" "$3" >"$T/out" 2>&1
}
for so in lqr pd_strain; do
	count "$1" "$1/examples/controllers/$so.so" '{}' || { cat "$T/out"; fail "$so: alloccount exited $?"; }
	expect_out 'plugin, sim, virtual clock .* 1 experiments; malloc 0, calloc 0, realloc 0, free 0, aligned 0$'
done
count "$1" "$T/bad.so" '{mode: alloc, after_s: 0.5}'
[ $? -eq 1 ] || { cat "$T/out"; fail "the allocating plugin was not caught"; }
# 1 s at 10 ms, allocating from 0.5 s: 50 ticks of one malloc and one free
expect_out 'plugin, sim, virtual clock .* 1 experiments; malloc 50, calloc 0, realloc 0, free 50, aligned 0$'
expect_out '^alloccount: FAIL: the RT thread used the heap'
echo "alloc-plugin: 2 example plugins clean, the allocating one caught (50 mallocs)"
exit 0
