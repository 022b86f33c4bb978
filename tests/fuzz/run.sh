#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# run.sh - every libFuzzer harness of tests/fuzz/ (built by the Makefile
# into BUILD_DIR/fuzz/): first the kept regression inputs
# (tests/fuzz/regress/NAME/, each once), then fuzzing for SECONDS from the
# seed corpus (tests/fuzz/corpus/NAME/) and the corpus earlier runs grew
# (BUILD_DIR/fuzz/corpus/NAME/).  One line per harness with its
# executions; a crash leaves BUILD_DIR/fuzz/crash-NAME-* and fails.
# Usage: tests/fuzz/run.sh BUILD_DIR SECONDS
B=${1:-build}
S=${2:-60}
fail=0
for src in tests/fuzz/fuzz_*.c; do
	name=$(basename "$src" .c)
	h=$B/fuzz/$name
	[ -x "$h" ] || { echo "FAIL fuzz/$name: $h was not built"; fail=1; continue; }
	mkdir -p "$B/fuzz/corpus/$name"
	log=$B/fuzz/$name.log
	regress=tests/fuzz/regress/$name
	if [ -d "$regress" ] && [ -n "$(ls "$regress")" ]; then
		if ! "$h" "$regress"/* >"$log" 2>&1; then
			echo "FAIL fuzz/$name: a kept regression input crashes again"
			tail -30 "$log" | sed 's/^/    /'
			fail=1
			continue
		fi
	fi
	"$h" -max_total_time="$S" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
		-artifact_prefix="$B/fuzz/crash-$name-" "$B/fuzz/corpus/$name" \
		"tests/fuzz/corpus/$name" >"$log" 2>&1
	rc=$?
	execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log")
	rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log")
	cov=$(grep -Eo 'cov: [0-9]+' "$log" | tail -1)
	units=$(ls "$B/fuzz/corpus/$name" | wc -l)
	if [ $rc -ne 0 ]; then
		echo "FAIL fuzz/$name: exit $rc after ${execs:-?} executions; input: $(ls "$B/fuzz/crash-$name-"* 2>/dev/null | head -1)"
		grep -E 'ERROR|SUMMARY|runtime error|abort' "$log" | head -5 | sed 's/^/    /'
		fail=1
	else
		echo "ok   fuzz/$name: ${execs:-?} executions in $S s (${rate:-?}/s), $cov, corpus $units"
	fi
done
exit $fail
