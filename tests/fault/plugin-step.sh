#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# A control plugin that misbehaves in the tick (tests/plugins/misbehave.c,
# holding 0 V until 0.2 s): a NaN output trips the rig after
# control.plugin.max_bad_outputs ticks in a row, with a reason of its
# own, and every command it wrote before is within the limits; outputs
# beyond the limits in short bursts are clamped and counted (summary.json)
# but do not trip, in longer ones they do; a step that sleeps longer
# than control.plugin.max_step_share of the period trips with its own
# reason; a plugin that crashes takes the process down with SIGSEGV
# (then the safe-on-crash path: systemd's ExecStopPost, docs/safety.md),
# and what was logged before stays readable.
. tests/lib.sh

plugin_cc "$T/bad.so" tests/plugins/misbehave.c
# run NAME PARAMS [ARG...]: flexrig run of config/paper-pid.yaml (2 ms) with the plugin, 1 s
run() {
	r_name=$1 r_params=$2
	shift 2
	./flexrig run config/paper-pid.yaml --set loop.duration_s=1 --set control.type=plugin \
		--set control.plugin.path="$T/bad.so" --set control.plugin.params="$r_params" \
		--out "$T/$r_name" "$@" >"$T/out" 2>&1
}
summary() { grep -o "\"$2\": *[^,}]*" "$T/$1/summary.json"; }

# NaN: 3 ticks in a row (the default), then the trip; 0 V from the first bad tick
run nan '{mode: nan}'
[ $? -eq 1 ] || fail "nan: exit $?: $(cat "$T/out")"
expect_out 'fault at tick 102: plugin: misbehave: 3 outputs in a row not finite or outside the limits \(last: nan V, 0 V'
summary nan end_reason | grep -q 'fault at tick 102: plugin: misbehave' || fail "nan: $(summary nan end_reason)"
grep -v '^#' "$T/nan/run.csv" | awk -F, 'NR > 1 && ($3 != $3 + 0 || $3 > 0.5 || $3 < -0.5) { exit 1 }' ||
	fail "nan: a command that is not a number within the limits reached run.csv"
# the count is the config's
run nan5 '{mode: nan}' --set control.plugin.max_bad_outputs=5
expect_out 'fault at tick 104: plugin: misbehave: 5 outputs in a row'

# out of range: bursts of 2 ticks at 50 V are clamped to 0.5 V and counted, no trip
run range2 '{mode: range, burst: 2}'
[ $? -eq 0 ] || fail "range2: exit $?: $(cat "$T/out")"
expect_out 'completed, 500 ticks'
n=$(summary range2 outputs_clamped | grep -o '[0-9]*$')
[ "$n" -eq 68 ] || fail "range2: $n outputs clamped, expected 68 (2 in every 12 of the last 400 ticks)"
grep -v '^#' "$T/range2/run.csv" | awk -F, 'NR > 1 && ($4 > 0.5 || $4 < -0.5) { exit 1 }' ||
	fail "range2: a command beyond 0.5 V reached run.csv"
grep -v '^#' "$T/range2/run.csv" | awk -F, '$4 == 0.5 { n++ } END { exit !(n == 68) }' ||
	fail "range2: the clamped outputs are not at the limit"
# bursts of 3: the third trips
run range3 '{mode: range, burst: 3}'
[ $? -eq 1 ] || fail "range3: exit $?: $(cat "$T/out")"
expect_out 'fault at tick 102: plugin: misbehave: 3 outputs in a row .*last: 0 V, 50 V; limits'

# a step that sleeps 8 ms of a 10 ms period (the default share is half of it)
run sleep '{mode: sleep, sleep_ms: 8}' --set loop.period_ms=10
[ $? -eq 1 ] || fail "sleep: exit $?: $(cat "$T/out")"
expect_out 'fault at tick 20: plugin: misbehave: a step took [0-9.]+ ms, beyond control.plugin.max_step_share \(5 ms of the period\)'
# under the share it runs on (a share of 0.95 of 100 ms: a 1 ms step has room for a loaded host)
run sleep2 '{mode: sleep, sleep_ms: 1}' --set loop.period_ms=100 --set control.plugin.max_step_share=0.95
[ $? -eq 0 ] || fail "sleep2: exit $?: $(cat "$T/out")"
summary sleep2 step_max_ns | grep -qE '[0-9]{7}$' || fail "sleep2: step_max_ns $(summary sleep2 step_max_ns)"

# a crash: the process dies by SIGSEGV (no handler hides it), and a run.csv is there to read
run crash '{mode: crash}' --set loop.clock=real
code=$?
if ldd ./flexrig | grep -q libasan; then
	# a sanitizer build: AddressSanitizer takes the SIGSEGV, reports it, exits non-zero
	[ $code -ne 0 ] && grep -q 'AddressSanitizer: SEGV' "$T/out" ||
		fail "crash: exit $code, no AddressSanitizer report: $(cat "$T/out")"
else
	[ $code -eq 139 ] || fail "crash: exit $code (expected 139, SIGSEGV): $(cat "$T/out")"
fi
[ -s "$T/crash/run.csv" ] || fail "crash: no run.csv"
expect_exit 0 ./flexrig report "$T/crash" --quiet
expect_out 'partial'
echo "plugin-step: NaN, out of range, slow and crashing plugins: each stopped as docs/controllers.md says"
exit 0
