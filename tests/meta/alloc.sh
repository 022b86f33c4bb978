# SPDX-License-Identifier: GPL-3.0-or-later
# The RT thread makes no heap call: build/tools/alloccount runs loop_run
# on its main thread, as flexrigd does, through nine experiments (bang-bang,
# segments, the segments input-shaped, CSV profile, an LQR with the Kalman
# filter, a PID, a ramped stop, a trip; then a reset) on the virtual
# and on the real clock and one on the replay backend, with the preloaded
# interposer counting that thread's malloc/calloc/realloc/free/aligned
# calls from before the first experiment is taken to after the last ends.
. tests/lib.sh

P=$1/preload/libinterpose.so
[ -e "$P" ] || fail "no $P (make check builds it)"
# under ASan the interposer stands in front of ASan's allocator
LD_PRELOAD=$P ASAN_OPTIONS=${ASAN_OPTIONS:-}${ASAN_OPTIONS:+:}verify_asan_link_order=0 \
	"$1/tools/alloccount" "$T" >"$T/out" 2>&1
code=$?
cat "$T/out"
[ $code -eq 0 ] || fail "alloccount exited $code"
expect_out '^alloccount: ok: no heap calls on the RT thread'
n=$(grep -c 'malloc 0, calloc 0, realloc 0, free 0, aligned 0$' "$T/out")
[ "$n" -eq 3 ] || fail "$n of 3 loops made no heap call"
