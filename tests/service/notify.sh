# SPDX-License-Identifier: GPL-3.0-or-later
# flexrigd under a stand-in service manager (build/tools/notifylisten on
# its own NOTIFY_SOCKET, WATCHDOG_USEC = 1 s): READY=1 with an idle
# STATUS, a running STATUS with the experiment's name, tick and error RMS,
# WATCHDOG=1 every quarter second while the loop ticks, STOPPING=1 at
# shutdown; then a loop stalled on purpose (backend.sim.fault_stall_after_s)
# gets no more pings and a "stalled" STATUS.
. tests/lib.sh

L=$1/tools/notifylisten
N=$T/notify.sock
S=$T/flexrigd.sock
# start flexrigd with WATCHDOG_PID = its own pid, as systemd sets it; a
# loaded test machine may overrun, which is not what this test is about
daemon() {
	NOTIFY_SOCKET=$N WATCHDOG_USEC=1000000 sh -c 'WATCHDOG_PID=$$ exec "$@"' sh \
		./flexrigd -c config/paper.yaml --socket "$S" --set output.dir="$T/runs" \
		--set safety.max_consecutive_overruns=0 "$@" \
		>"$T/daemon.log" 2>&1 &
	dpid=$!
}
listen() {
	"$L" "$N" --seconds 30 >"$T/notify.log" 2>&1 &
	lpid=$!
	wait_until 5 test -S "$N" || fail "notifylisten did not bind $N"
}
trap 'kill $dpid $lpid 2>/dev/null; kill -9 $dpid 2>/dev/null; rm -rf "$T"' EXIT
# seconds of the first line matching $1, or nothing
first() { awk -v re="$1" '$0 ~ re { print $1; exit }' "$T/notify.log"; }
# idle_after_run: an idle STATUS follows the first running one
idle_after_run() {
	r=$(first 'STATUS=running')
	[ -n "$r" ] && awk -v r="$r" '$1 > r && /STATUS=idle/ { f = 1; exit } END { exit !f }' "$T/notify.log"
}
# logged REGEX: the stand-in manager has a line matching it
logged() { grep -q -- "$1" "$T/notify.log"; }

listen
daemon
wait_until 5 logged READY=1
grep -q '^[0-9.]* READY=1|STATUS=idle, outputs at 0 V: loop tick' "$T/notify.log" ||
	fail "no READY=1 with an idle STATUS: $(cat "$T/notify.log" "$T/daemon.log")"
[ -S "$S" ] || fail "READY=1 before the control socket was there"
expect_exit 0 ./flexrig start config/paper.yaml --socket "$S" --set loop.duration_s=2 --wait
expect_out 'paper: completed, 200 ticks'
wait_until 5 idle_after_run
grep -Eq 'STATUS=running paper: tick [0-9]+/200, error RMS [0-9.e-]+/[0-9.e-]+ mrad, [0-9.e-]+/[0-9.e-]+ mm, [0-9]+ overruns' \
	"$T/notify.log" || fail "no running STATUS: $(grep STATUS "$T/notify.log")"
idle_after_run || fail "no idle STATUS after the run: $(grep STATUS "$T/notify.log")"
expect_exit 0 ./flexrig shutdown --socket "$S"
wait $dpid || fail "flexrigd exited $?: $(cat "$T/daemon.log")"
wait_until 2 logged STOPPING=1 || fail "no STOPPING=1"
# pings: at least 3 a second for the whole life (a look every 250 ms), none after STOPPING
awk '/READY=1/ { r = $1 } /WATCHDOG=1/ { n++; last = $1 } /STOPPING=1/ { s = $1 }
	END { span = s - r
	      if (n < 3 * (span - 0.5) || last > s) {
		      printf "%d pings in %.1f s, last at %.3f, STOPPING at %.3f\n", n, span, last, s; exit 1 } }' \
	"$T/notify.log" || fail "watchdog pings"
kill $lpid 2>/dev/null
wait $lpid 2>/dev/null

# a stalled loop: the reads block 1 s after start; pings stop within a
# watchdog look of it, the STATUS says so, and the process lives on (the
# manager, not the daemon, ends it)
listen
daemon --set backend.sim.fault_stall_after_s=1
sleep 3.5
kill -0 $dpid 2>/dev/null || fail "flexrigd died of its stall: $(cat "$T/daemon.log")"
kill -9 $dpid
wait $dpid 2>/dev/null
grep -q READY=1 "$T/notify.log" || fail "no READY=1 before the stall"
last=$(awk '/WATCHDOG=1/ { t = $1 } END { print t }' "$T/notify.log")
st=$(first 'STATUS=stalled: no tick for')
[ -n "$st" ] || fail "no stalled STATUS: $(grep STATUS "$T/notify.log")"
awk -v l="$last" 'BEGIN { exit !(l != "" && l > 0.8 && l < 1.6) }' ||
	fail "last ping at ${last:-never} s; the loop stalled at about 1 s"
n=$(awk -v l="$last" '$1 > l && /WATCHDOG=1/' "$T/notify.log" | wc -l)
[ "$n" -eq 0 ] || fail "$n pings after the stall"
grep -q 'watchdog pings withheld' "$T/notify.log" || fail "stalled STATUS wording"
