# SPDX-License-Identifier: GPL-3.0-or-later
# Init faults, SQLite's way: `flexrig run` (sim backend, 5 ticks) with the
# Nth allocation, then the Nth open (files, sockets), then the Nth read of
# a file made to fail (tests/preload/libinterpose.so), for N = 1, 2, ...
# until no call is left to break.  Every N: no crash, and either a clean
# run to the end or exit 1 / 78 with one clear line saying what failed.
# Leaks: under SANITIZE=1 (make check runs it in CI) LeakSanitizer checks
# every N, and ASan and UBSan every unwind's memory use; the plain build
# checks messages and exit codes.  build/tools/faultinit checks the DACs
# for every N (tests/fault/fault-dac.sh).
. tests/lib.sh

fault_setup "$1"

# one N: flexrig run's output in $T/log
run_one() {
	rm -rf "$T/r"
	faulty ./flexrig run config/paper.yaml --out "$T/r" --quiet --set loop.duration_s=0.05 \
		>"$T/log" 2>&1
}
check_one() {
	n=$fault_n code=$fault_code
	grep -Eq 'runtime error|AddressSanitizer|LeakSanitizer' \
		"$T/log" && fail "$cls:$n: $(grep -Em3 'runtime error|Sanitizer' "$T/log")"
	case $code in
	0)
		# a failure that is worked around: the run must be whole
		jq -e '.end_reason == "completed" and .ticks == 5' "$T/r/summary.json" >/dev/null 2>&1 ||
			fail "$cls:$n: exit 0 but the run is not whole: $(cat "$T/log")"
		[ "$(grep -cv '^#' "$T/r/run.csv")" -eq 6 ] || fail "$cls:$n: exit 0, run.csv incomplete"
		clean=$((clean + 1))
		;;
	1 | 78)
		last=$(tail -1 "$T/log")
		echo "$last" | grep -Eq "^flexrig run: .*($why)" ||
			fail "$cls:$n: exit $code, unclear message: $(cat "$T/log")"
		[ "$(wc -l <"$T/log")" -le 2 ] || fail "$cls:$n: more than one line: $(cat "$T/log")"
		echo "$last" | grep -q '(null)' && fail "$cls:$n: $last"
		failed=$((failed + 1))
		;;
	*) fail "$cls:$n: exit $code: $(tail -5 "$T/log")" ;;
	esac
}

fault_log=$T/log
for cls in alloc open read; do
	case $cls in
	alloc) why='out of memory|Cannot allocate memory|Resource temporarily unavailable' ;;
	open) why='Too many open files' ;;
	read) why='cannot read: Input/output error|read error' ;;
	esac
	clean=0 failed=0
	fault_loop $cls 1 1 run_one check_one
	n=$fault_n
	leak="LeakSanitizer on every N"
	[ -z "$san" ] && leak="no leak check in this build (SANITIZE=1 has one)"
	echo "fault-init $cls: $((n - 1)) calls broken one at a time: $failed clean failures, $clean worked around; $leak"
	[ $((n - 1)) -gt 0 ] || fail "$cls: not one call to break"
done
