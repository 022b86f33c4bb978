# SPDX-License-Identifier: GPL-3.0-or-later
# flexrig watch under tmux in an 80x24 terminal: it shows the live state
# and values of a running experiment, and q quits with the terminal back.
. tests/lib.sh

S=$T/flexrigd.sock
SESSION=flexrig-watch-$$
trap 'tmux kill-session -t $SESSION 2>/dev/null; kill $dpid 2>/dev/null; rm -rf "$T"' EXIT
start_daemon config/paper.yaml --set loop.priority=80
expect_exit 0 ./flexrig start config/paper.yaml --socket "$S" --set loop.duration_s=30

tmux new-session -d -s "$SESSION" -x 80 -y 24 \
	"LANG=C.UTF-8 ./flexrig watch --socket $S; echo WATCH-EXIT=\$?; sleep 30"
# shows N REGEX: the terminal, captured into $T/screenN, shows REGEX
shows() {
	tmux capture-pane -p -t "$SESSION" >"$T/screen$1"
	grep -q -- "$2" "$T/screen$1"
}
wait_until 5 shows 1 '(tick [0-9]* of'
sleep 1
tmux capture-pane -p -t "$SESSION" >"$T/screen2"
grep -q 'flexrigd: running paper' "$T/screen1" || fail "no running state on screen: $(cat "$T/screen1")"
grep -q '^joint 1 ' "$T/screen1" || fail "no joint line: $(cat "$T/screen1")"
grep -q 'observer error' "$T/screen1" || fail "no observer error block"
grep -q '^angle 1 (mrad)' "$T/screen1" || fail "no error trace lines"
# live: the tick count moved between the two captures
t1=$(sed -n 's/.*(tick \([0-9]*\) of.*/\1/p' "$T/screen1")
t2=$(sed -n 's/.*(tick \([0-9]*\) of.*/\1/p' "$T/screen2")
[ -n "$t1" ] && [ -n "$t2" ] && [ "$t2" -gt "$t1" ] || fail "ticks did not advance: '$t1' -> '$t2'"
# nothing wider than the terminal
while IFS= read -r line; do
	w=$(printf %s "$line" | LC_ALL=C.UTF-8 wc -m)
	[ "$w" -le 80 ] || fail "a line is $w characters wide: $line"
done <"$T/screen1"

tmux send-keys -t "$SESSION" q
wait_until 5 shows 3 'WATCH-EXIT=' && grep -q 'WATCH-EXIT=0' "$T/screen3" ||
	fail "q did not quit cleanly: $(cat "$T/screen3")"
expect_exit 0 ./flexrig shutdown --socket "$S"
