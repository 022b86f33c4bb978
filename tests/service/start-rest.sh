#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# An experiment starts only from rest (loop.rest_*: daemon/prepare.c),
# after the docs' stop in mid-move (docs/python.md: stopped while link 1
# bends), where the sim's hub 1 coasts on at ~0.8 rad/s for minutes: a
# start waits loop.rest_wait_s, then is refused with exit 1 and what still
# moves; after an ordinary move the next start waits for rest and runs.
# One started anyway (the limits raised) is judged on its own move: the
# coasting arm is "not settled", where 2 % of its far-off angle said settled.
. tests/lib.sh

S=$T/flexrigd.sock
start_daemon config/paper.yaml --set loop.priority=80 --set safety.max_consecutive_overruns=0 \
	--set loop.rest_rate_rad_per_s=0.2 --set loop.rest_deflection_m=5e-4 --set loop.rest_wait_s=1
status_has() { ./flexrig status --socket "$S" | grep -q "$1"; }

# a move that ends at rest, then straight away the next: it waits, then runs
expect_exit 0 ./flexrig start config/paper.yaml --socket "$S" --wait
expect_exit 0 ./flexrig start config/paper.yaml --socket "$S" --wait
expect_out 'paper: completed'

# stopped in mid-move: the arm coasts
expect_exit 0 ./flexrig start config/paper.yaml --socket "$S"
sleep 0.6
expect_exit 0 ./flexrig stop --socket "$S"
wait_until 5 status_has '^flexrigd: idle'
expect_exit 1 ./flexrig start config/paper.yaml --socket "$S" --wait
expect_out 'the arm is not at rest: hub 1 turns at -0\.[0-9]* rad/s .*faster than loop\.rest_rate_rad_per_s = 0\.2 rad/s; waited 1 s'
# the refusal left no run directory behind
n=$(ls "$T/runs" | wc -l)
[ "$n" -eq 3 ] || fail "$n run directories after the refusal, not 3: $(ls "$T/runs")"

# started anyway (a daemon whose rig allows it): its settled is judged on
# its own move, and it has not settled
expect_exit 0 ./flexrig shutdown --socket "$S"
wait $dpid
start_daemon config/paper.yaml --set loop.priority=80 --set safety.max_consecutive_overruns=0
expect_exit 0 ./flexrig start config/paper.yaml --socket "$S"
sleep 0.6
expect_exit 0 ./flexrig stop --socket "$S"
wait_until 5 status_has '^flexrigd: idle'
expect_exit 0 ./flexrig start config/paper.yaml --socket "$S" --wait
dir=$(sed -n 's/^ *files: \([^ ]*\)\/run\.csv.*/\1/p' "$T/out")
[ -f "$dir/summary.json" ] || fail "no summary.json in '$dir': $(cat "$T/out")"
python3 - "$dir/summary.json" <<'PY' || fail "summary.json of the coasting run says settled"
import json, sys
s = json.load(open(sys.argv[1]))
link1 = s["rig"]["links"][0]
print("hub 1 ends at", link1["steady_state_rad"], "settled", link1["settled"])
sys.exit(0 if link1["settled"] is False else 1)
PY
expect_exit 0 ./flexrig shutdown --socket "$S"
wait $dpid
dpid=
echo "start-rest: refused while coasting, runs from rest"
exit 0
