# SPDX-License-Identifier: GPL-3.0-or-later
# flexrigd in service mode on the sim backend, real clock: every command
# round trip; start + subscribe gives one record per tick with no gaps;
# stop returns the DACs to 0 V; 10,000 malformed lines, a client that never
# reads and 16 subscribers leave the loop ticking with no gap and no
# overrun; shutdown exits cleanly and removes the socket.
. tests/lib.sh

S=$T/flexrigd.sock
start_daemon config/paper.yaml --set loop.priority=80
[ "$(stat -c %a "$S")" = 660 ] || fail "socket mode $(stat -c %a "$S"), expected 660"

expect_exit 0 ./flexrig status --socket "$S"
expect_out '^flexrigd: idle'
expect_out '^loop: sim backend, 10.0 ms period'
expect_exit 1 ./flexrig reset --socket "$S"
expect_out 'not tripped'
expect_exit 0 ./flexrig stop --socket "$S"
expect_exit 1 ./flexrig status --socket "$T/nothing.sock"
expect_out 'flexrigd is not running at [^ ]* \(no socket there\): start one on it'

# experiment errors come back with the file's own position, exit 78
printf 'rig: 3\n' >"$T/bad.yaml"
expect_exit 78 ./flexrig start "$T/bad.yaml" --socket "$S"
expect_out 'bad.yaml:1:6: rig'
expect_exit 78 ./flexrig start config/paper-payload-0.1.yaml --socket "$S"
expect_out 'rig.payload.mass_kg: 0.1 here, 0 in the running rig.s \(.*paper.yaml, with flexrigd.s own --set overrides if it was given any\)'

# start + subscribe: one record per tick, no gaps.  The tail's first
# record is in the file once it has subscribed (the idle loop's ticks are
# records too), the experiment's last once a row of another state follows.
caught_up() {
	awk -F, '$4 == "running" { r = 1; next } r && NR > 1 { f = 1; exit } END { exit !f }' "$T/tail.csv"
}
./flexrig tail --socket "$S" >"$T/tail.csv" 2>&1 &
tpid=$!
wait_until 5 test -s "$T/tail.csv" || fail "flexrig tail did not subscribe in 5 s"
expect_exit 0 ./flexrig start config/paper.yaml --socket "$S" --set loop.duration_s=1 --wait
expect_out 'paper: completed, 100 ticks'
wait_until 5 caught_up
kill $tpid
wait $tpid 2>/dev/null
head -1 "$T/tail.csv" | grep -q '^loop_tick,tick,t_s,state,' || fail "tail header: $(head -1 "$T/tail.csv")"
awk -F, 'NR > 1 && $4 == "running" { if (n && $2 != last + 1) gap++; last = $2; n++ }
	NR > 2 && $1 != plt + 1 { lgap++ } NR > 1 { plt = $1 }
	END { if (n != 100 || gap || lgap) { printf "running rows %d, tick gaps %d, loop_tick gaps %d\n", n, gap, lgap; exit 1 } }' \
	"$T/tail.csv" || fail "subscribe stream"

# stop: outputs back to 0 V, the run ends "stopped" and its log is readable
expect_exit 0 ./flexrig start config/paper.yaml --socket "$S" --set loop.duration_s=10
sleep 0.2
expect_exit 0 ./flexrig status --socket "$S"
expect_out '^flexrigd: running paper'
expect_exit 0 ./flexrig stop --socket "$S"
expect_exit 0 ./flexrig status --socket "$S"
expect_out '^flexrigd: idle'
expect_out '^joint 1 .* 0\.000$'
expect_out '^joint 2 .* 0\.000$'
expect_out 'last experiment: paper: stopped at tick'
dir=$(sed -n 's/^last experiment: .*(\(.*\))$/\1/p' "$T/out")
jq -e '.end_reason | startswith("stopped")' "$dir/summary.json" >/dev/null || fail "summary of the stopped run"

# the bad day: malformed lines, a deaf client, 16 subscribers, during a run.
# The RT thread runs at SCHED_FIFO 80, so the load cannot delay it; a
# shared machine's own hiccups can, so an overrun during the load gets one
# more try before it counts as caused by it.  Gaps never do.
overruns() {
	./flexrig status --socket "$S" | sed -n 's/.*overruns \([0-9]*\)$/\1/p'
}
expect_exit 0 ./flexrig start config/paper.yaml --socket "$S" --set loop.duration_s=60
for try in 1 2; do
	before=$(overruns)
	"$1"/tools/ctlload "$S" --subscribers 16 --malformed 10000 --seconds 2 >"$T/out" 2>&1 ||
		fail "ctlload: $(cat "$T/out")"
	after=$(overruns)
	[ "$after" -eq "$before" ] && break
	[ $try -eq 2 ] && fail "overruns went from $before to $after under the load, twice"
done
expect_exit 0 ./flexrig status --socket "$S"
expect_out '^flexrigd: running paper'
expect_exit 0 ./flexrig stop --socket "$S"
expect_out 'stopped; the rig is idle'

# flexrig safe asks the live daemon: outputs cut, the run ends "safe"
expect_exit 0 ./flexrig start config/paper.yaml --socket "$S" --set loop.duration_s=30
sleep 0.2
expect_exit 0 ./flexrig safe --socket "$S"
expect_out 'flexrigd on .* cut the outputs to 0 V'
wait_until 5 daemon_idle
expect_exit 0 ./flexrig status --socket "$S"
expect_out '^flexrigd: idle'
expect_out '^joint 1 .* 0\.000$'
expect_out 'last experiment: paper: safe at tick'

expect_exit 0 ./flexrig shutdown --socket "$S"
wait_until 3 gone $dpid || fail "flexrigd still running 3 s after shutdown"
wait $dpid
code=$?
[ "$code" -eq 0 ] || fail "flexrigd exited $code: $(cat "$T/daemon.log")"
[ ! -e "$S" ] || fail "socket left behind"
grep -q 'shut down on request, outputs at 0 V' "$T/daemon.log" || fail "daemon log: $(cat "$T/daemon.log")"
