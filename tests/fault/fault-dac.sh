# SPDX-License-Identifier: GPL-3.0-or-later
# Init faults in-process (build/tools/faultinit): `flexrig run`'s sequence
# with the Nth allocation, open or file read failing, for every N; the
# sim's DACs hold 0 V whenever the HAL is open outside the run, the loop
# leaves them at 0 V, and no unwind leaves the HAL open.  Under SANITIZE=1
# LeakSanitizer then reports any block an unwind leaked, at exit.
. tests/lib.sh

P=$1/preload/libinterpose.so
[ -e "$P" ] || fail "no $P (make check builds it)"
LD_PRELOAD=$P ASAN_OPTIONS=verify_asan_link_order=0:detect_leaks=1:exitcode=99 \
	LSAN_OPTIONS=exitcode=98 "$1/tools/faultinit" "$T" >"$T/out" 2>"$T/err"
code=$?
cat "$T/out"
[ $code -eq 0 ] || fail "faultinit exited $code: $(grep -Em5 'Sanitizer|SUMMARY|leak|#[0-9]' "$T/err")"
grep -Eq 'runtime error|Sanitizer' "$T/err" && fail "$(grep -Em5 'runtime error|Sanitizer' "$T/err")"
[ "$(grep -c 'DACs off 0 V 0 times, HAL left open 0 times' "$T/out")" -eq 3 ] || fail "DAC or HAL check"
