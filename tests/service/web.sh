# SPDX-License-Identifier: GPL-3.0-or-later
# flexrig web against flexrigd on the sim backend, real clock:
#  - the page in headless Chromium (tests/web/page.js, playwright-core):
#    traces grow, rig and model drawn, status bar, pause, CSV and PNG,
#    the disconnected state, the reconnection, Start and Stop;
#  - who may command the arm over HTTP (read-only by default; with
#    --allow-control only local users flexrigd would take commands from,
#    only JSON, only from a page on a local name);
#  - eight browser streams that never read (tests/web/backpressure.js):
#    flexrig web drops and counts for them, a reading stream still gets
#    every tick, flexrigd's own subscribers see no gap and no overrun;
#  - SIGTERM ends flexrig web cleanly.
# Screenshots, exports and figures are kept in BUILD/test-artifacts/web*.
. tests/lib.sh

B=$1
./flexrig web --help >/dev/null 2>&1 ||
	fail "flexrig web is not in this build (libmicrohttpd-dev and npm: tools/apt-packages.txt)"
[ -x /usr/bin/chromium ] || fail "chromium is not installed (tools/apt-packages.txt)"
NODE_PATH=$(pwd)/$B/npm/node_modules
export NODE_PATH
[ -d "$NODE_PATH/playwright-core" ] || fail "no playwright-core in $NODE_PATH (make runs npm ci)"
art=$B/test-artifacts
mkdir -p "$art"

S=$T/flexrigd.sock
# SCHED_FIFO; and a streak of overruns on a busy test machine (Chromium,
# the VM tests) must not trip the rig under the page: this test is not
# about the supervisor (tests/fault/trip.sh is)
DAEMON_SET="--set loop.priority=80 --set safety.max_consecutive_overruns=0"
# the page stops in mid-move and starts again at once (a start from rest: start-rest.sh)
DAEMON_SET="$DAEMON_SET --set loop.rest_rate_rad_per_s=1e4 --set loop.rest_deflection_m=10"
# start_web NAME ARGS...: flexrig web on a free port; its URL in $T/NAME.url
start_web() {
	name=$1
	shift
	./flexrig web --socket "$S" --listen 127.0.0.1:0 "$@" >"$T/$name.log" 2>&1 &
	echo $! >"$T/$name.pid"
	wait_until 5 grep -q '^flexrig web: http://' "$T/$name.log"
	sed -n 's|^flexrig web: \(http://[^/]*/\).*|\1|p' "$T/$name.log" >"$T/$name.url"
	[ -s "$T/$name.url" ] || fail "flexrig web ($name) did not start: $(cat "$T/$name.log")"
}
cleanup() {
	[ -z "$dpid" ] || kill $dpid 2>/dev/null
	for p in "$T"/*.pid; do
		[ -e "$p" ] && kill "$(cat "$p")" 2>/dev/null
	done
	rm -rf "$T"
}
trap cleanup EXIT
req() { node tests/web/http.js "$@" >"$T/out" 2>&1; }
json='Content-Type: application/json'

# usage errors come back as such, without serving anything
expect_exit 64 ./flexrig web --listen nowhere
expect_out 'HOST:PORT'
expect_exit 64 ./flexrig web --experiment config/paper.yaml
expect_out 'only means something with --allow-control'
expect_exit 78 ./flexrig web --allow-control --experiment "$T/none.yaml"
expect_exit 64 ./flexrig web --backlog 3

# flexrigd's pid from here on in daemon.pid, which page.js's RESTART (below) rewrites
start_daemon config/paper.yaml $DAEMON_SET
echo $dpid >"$T/daemon.pid"
dpid=
start_web ro --backlog 512
start_web ctl --allow-control --experiment config/paper.yaml
start_web bp --backlog 256
RO=$(cat "$T/ro.url")
CTL=$(cat "$T/ctl.url")
grep -q '(read-only)$' "$T/ro.log" || fail "read-only banner: $(cat "$T/ro.log")"
port=${RO##*:}
port=${port%/}
expect_exit 1 ./flexrig web --socket "$S" --listen "127.0.0.1:$port"
expect_out "cannot listen on 127.0.0.1:$port: Address already in use"

# the page and its bundle are built in; the API answers
req GET "$RO"
grep -q '^200 <!doctype html>' "$T/out" || fail "GET /: $(head -c 300 "$T/out")"
req GET "${RO}app.js"
grep -q '^200 ' "$T/out" || fail "GET /app.js: $(head -c 300 "$T/out")"
req GET "${RO}nothing"
expect_out '^404 '
req PUT "${RO}api/stop"
expect_out '^405 '
req GET "${RO}api/stats"
sed 's/^200 //' "$T/out" | jq -e '.daemon.connected and .control == false and .slots == 512' \
	>/dev/null || fail "stats: $(cat "$T/out")"

# the page in a browser, first, on a rig at rest; it stops and restarts flexrigd
# itself
WEB_URL=$RO CONTROL_URL=$CTL SOCK=$S ART=$art TMP=$T \
	RESTART="./flexrigd -c config/paper.yaml --socket $S --set output.dir=$T/runs \
$DAEMON_SET >>$T/daemon.log 2>&1 & echo \$! >$T/daemon.pid; \
for i in \$(seq 50); do [ -S $S ] && break; sleep 0.1; done" \
	timeout 180 node tests/web/page.js >"$T/page.out" 2>&1 || fail "$(cat "$T/page.out")"
grep '^page: ok' "$T/page.out"
[ -s "$art/web.png" ] || fail "no screenshot"
# a smaller copy, the one docs/web.md shows
convert "$art/web.png" -resize 1000x -colors 96 "PNG8:$art/web-small.png" ||
	fail "convert $art/web.png"

# commands: refused read-only; with --allow-control only for the right peer
req POST "${RO}api/stop" -H "$json" -d '{}'
expect_out '^403 .*read-only here'
req POST "${CTL}api/stop" -H 'Content-Type: text/plain' -d '{}'
expect_out '^403 .*Content-Type: application/json'
req POST "${CTL}api/stop" -H "$json" -H 'Origin: http://evil.example' -d '{}'
expect_out '^403 .*another page'
req POST "${CTL}api/stop" -H "$json" -H "Host: rebound.example:$port" -d '{}'
expect_out '^403 .*rebound.example'
# (the client script copied where nobody can read it, whatever the checkout's permissions)
cp tests/web/http.js "$T/http.js" && chmod 755 "$T" && chmod 644 "$T/http.js"
setpriv --reuid=65534 --regid=65534 --clear-groups node "$T/http.js" POST "${CTL}api/stop" \
	-H "$json" -d '{}' >"$T/out" 2>&1
expect_out '^403 .*permission denied: user nobody \(uid 65534'
grep -q 'refused stop from 127.0.0.1:[0-9]*: permission denied' "$T/ctl.log" ||
	fail "the refusal is not logged: $(cat "$T/ctl.log")"
req POST "${CTL}api/start" -H "$json" -d '{"experiment": "/etc/passwd"}'
expect_out '^400 .*one of those'
req POST "${CTL}api/start" -H "$json" -d '{"experiment": "paper"}'
expect_out '^200 \{"ok":true,"experiment":"paper"'
sleep 0.2
expect_exit 0 ./flexrig status --socket "$S"
expect_out '^flexrigd: running paper'
req POST "${CTL}api/stop" -H "$json" -d '{}'
expect_out '^200 \{"ok":true'
wait_until 3 daemon_idle
expect_exit 0 ./flexrig status --socket "$S"
expect_out '^flexrigd: idle'
grep -q '^flexrig web: stop for root (uid 0) at 127.0.0.1:[0-9]*: ok$' "$T/ctl.log" ||
	fail "the command is not logged: $(cat "$T/ctl.log")"

# streams that never read, during a run: nobody else notices (a sanitizer
# build's own reader may fall behind; the daemon-side checks still apply)
san=
min_rows=300
case "$(pwd)" in */build-san/*) san=--tolerate-reader-loss min_rows=100 ;; esac
overruns() {
	./flexrig status --socket "$S" | sed -n 's/.*overruns \([0-9]*\)$/\1/p'
}
expect_exit 0 ./flexrig start config/paper.yaml --socket "$S" --set loop.duration_s=120
for try in 1 2; do
	./flexrig tail --socket "$S" >"$T/tail.csv" 2>&1 &
	tpid=$!
	before=$(overruns)
	t0=$(date +%s.%N)
	node tests/web/backpressure.js "$(cat "$T/bp.url")" --stalled 8 --seconds 40 $san \
		>"$T/bp.out" 2>&1 ||
		fail "$(cat "$T/bp.out")"
	after=$(overruns)
	kill $tpid
	wait $tpid 2>/dev/null
	# the stall lasts until every stalled stream has lost records, a few
	# seconds (fewer, the larger a record): the tail must hold nine in ten
	# of the ticks of that time (10 ms each), and at least min_rows
	need=$(awk -v t0="$t0" -v t1="$(date +%s.%N)" -v min="$min_rows" -v san="$san" \
		'BEGIN { n = int((t1 - t0) * 100 * 0.9); print (san == "" && n > min) ? n : min }')
	awk -F, -v min="$need" 'NR > 2 && $1 != last + 1 { gap++ } NR > 1 { last = $1; n++ }
		END { if (n < min || gap) { printf "%d rows, %d gaps in loop_tick\n", n, gap; exit 1 } }' \
		"$T/tail.csv" >"$T/out" || fail "flexrigd's own subscriber during the stall: $(cat "$T/out")"
	[ "$after" -eq "$before" ] && break
	[ $try -eq 2 ] && fail "overruns went from $before to $after with stalled streams, twice"
done
cp "$T/bp.out" "$art/web-backpressure.json"
expect_exit 0 ./flexrig stop --socket "$S"
req GET "$RO" # still serving
grep -q '^200 ' "$T/out" || fail "after the stall: $(head -c 200 "$T/out")"

# SIGTERM: every stream ends, the process exits 0
for name in ro ctl bp; do
	pid=$(cat "$T/$name.pid")
	kill -TERM "$pid"
	wait_until 3 gone "$pid" || fail "flexrig web ($name) still running 3 s after SIGTERM"
	wait "$pid"
	code=$?
	[ "$code" -eq 0 ] || fail "flexrig web ($name) exited $code: $(cat "$T/$name.log")"
	rm -f "$T/$name.pid"
done
expect_exit 0 ./flexrig shutdown --socket "$S"
