# SPDX-License-Identifier: GPL-3.0-or-later
# Run-time faults through the sim backend's switches (backend.sim.fault,
# switched on by the backend itself at fault_after_s), each on flexrigd in
# service mode on the real clock: the experiment ends in the state
# docs/faults.md gives for it - tripped to 0 V, or counted and carried on -
# and the daemon's log, the status and summary.json say why.  Then a log
# disk that fills up (a 48 KiB tmpfs; without mount rights, a file size
# limit).
. tests/lib.sh

S=$T/flexrigd.sock
trap '[ -n "$dpid" ] && kill $dpid 2>/dev/null; umount "$T/full" 2>/dev/null; rm -rf "$T"' EXIT

# daemon FAULT [--set ...]: a flexrigd whose sim switches FAULT on 1 s after it opened
daemon() {
	f=$1
	shift
	start_daemon --runs "$T/runs-$f" --log "$T/daemon-$f.log" config/paper.yaml \
		--set loop.priority=80 --set backend.sim.fault="$f" --set backend.sim.fault_after_s=1 "$@"
}
# tripped FAULT WHERE-AND-REASON: it trips to 0 V and says why, everywhere
tripped() {
	f=$1
	why=$2
	daemon "$f"
	expect_exit 1 ./flexrig start config/paper.yaml --socket "$S" --wait \
		--set loop.duration_s=3 --set backend.sim.fault="$f" --set backend.sim.fault_after_s=1
	expect_out "fault at tick [0-9]+: $why"
	expect_exit 0 ./flexrig status --socket "$S"
	expect_out "^flexrigd: tripped: $why"
	expect_out '^joint 1 .* 0\.000$'
	expect_out '^joint 2 .* 0\.000$'
	sum=$(ls -d "$T/runs-$f"/*/summary.json)
	jq -e --arg w "$why" '.end_reason | test("^fault at tick [0-9]+: " + $w)' "$sum" >/dev/null ||
		fail "$f: summary.json says: $(jq -r .end_reason "$sum")"
	stop_daemon
	grep -Eq "tripped: $why.*outputs at 0 V" "$T/daemon-$f.log" ||
		fail "$f: the daemon's log does not say why: $(cat "$T/daemon-$f.log")"
	runcsv=$(dirname "$sum")/run.csv
	./flexrig report "$(dirname "$sum")" --quiet >/dev/null 2>&1 ||
		fail "$f: the tripped run's run.csv does not read back"
	echo "$f: $(jq -r .end_reason "$sum")"
}

tripped encoder-glitch 'supervisor: encoder 1 jumped [0-9.e+-]+ rad in one tick .*implausible'
tripped frozen-bridge 'supervisor: bridge [12] has not changed for [0-9.]+ s: frozen'
tripped adc-saturation 'read: bridge ADC saturated'
tripped dac-error 'write: DAC write failed'
tripped read-timeout 'read: read timed out'

# one tick of 1.5 periods: counted, and the run carries on to its end
daemon overrun
expect_exit 0 ./flexrig start config/paper.yaml --socket "$S" --wait \
	--set loop.duration_s=3 --set backend.sim.fault=overrun --set backend.sim.fault_after_s=1
expect_out 'paper: completed, 300 ticks'
sum=$(ls -d "$T/runs-overrun"/*/summary.json)
jq -e '.overruns >= 1 and .end_reason == "completed" and .ticks == 300' "$sum" >/dev/null ||
	fail "overrun: $(jq -c '[.overruns, .end_reason, .ticks]' "$sum")"
stop_daemon
echo "overrun: $(jq -r '"\(.end_reason), \(.overruns) overrun(s)"' "$sum")"

# the log disk fills up: the run goes on to its end (the loop never waits
# for the disk), run.csv keeps whole rows only, the lost rows are counted
# and the reason is logged
mkdir -p "$T/full"
if mount -t tmpfs -o size=48k tmpfs "$T/full" 2>/dev/null; then
	how="a 48 KiB tmpfs"
	limit=
else
	how="a 48 KiB file size limit"
	limit=48
fi
start_daemon --runs "$T/full/runs" --log "$T/daemon-full.log" config/paper.yaml --set loop.priority=80
if [ -n "$limit" ]; then
	# the limit applies to the daemon's files from here on: restart it under one
	stop_daemon
	(trap '' XFSZ; ulimit -f $((limit * 2)); exec ./flexrigd -c config/paper.yaml --socket "$S" \
		--set output.dir="$T/full/runs" --set loop.priority=80) >"$T/daemon-full.log" 2>&1 &
	dpid=$!
	wait_socket "$T/daemon-full.log"
fi
# the run completed but its log lost rows: --wait says so and exits 74 (an output error)
expect_exit 74 ./flexrig start config/paper.yaml --socket "$S" --wait --set loop.duration_s=3
expect_out 'completed; run log: .*(No space left on device|File too large)'
expect_exit 0 ./flexrig status --socket "$S"
expect_out '^flexrigd: idle'
expect_out '^last experiment: paper: completed; run log: .*run.csv: (No space left on device|File too large) \([0-9]+ rows written, [0-9]+ lost\)'
stop_daemon
grep -Eq 'experiment paper: completed; run log: .*(No space left|File too large)' "$T/daemon-full.log" ||
	fail "disk full: not in the daemon's log: $(cat "$T/daemon-full.log")"
csv=$(ls -d "$T/full/runs"/*/run.csv)
# every line after the header is a whole row of 39 fields, ticks 0, 1, 2, ... in order
awk -F, '/^#/ { next } !h { h = 1; next } NF != 39 || $1 != n++ { bad = 1 } END { exit bad || n < 10 }' \
	"$csv" || fail "disk full: run.csv has a torn or missing row"
echo "disk full ($how): $(grep -o 'completed; run log: .*' "$T/daemon-full.log" | head -1)"
