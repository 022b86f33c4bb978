# SPDX-License-Identifier: GPL-3.0-or-later
# backend: replay: a recorded sim run replayed through the loop gives the
# live run's observer errors; another system's CSV replays through a
# column map and ends cleanly at its last row; bad maps and rates are
# config errors.
. tests/lib.sh

expect_exit 0 ./flexrig run config/paper.yaml --out "$T/live" --quiet
expect_exit 0 ./flexrig run "$T/live/config.yaml" --out "$T/replay" --quiet \
	--set backend.type=replay --set backend.replay.file="$T/live/run.csv"
jq -e --slurpfile a "$T/live/summary.json" '.ticks == $a[0].ticks and .end_reason == "completed"
	and ([.observer[][]] | length == 8)
	and ([.observer[][]] as $r | [$a[0].observer[][]] as $l
	     | [range(8)] | all(. as $i | (($r[$i] - $l[$i]) | fabs) <= 1e-9 * ($l[$i] | fabs) + 1e-15))' \
	"$T/replay/summary.json" >/dev/null ||
	fail "replay observer errors differ: $(jq -c .observer "$T/live/summary.json") vs $(jq -c .observer "$T/replay/summary.json")"

# a foreign recording: 2 s at 10 ms, angles in rad and deflections in m
awk 'BEGIN { print "time_s,a1,a2,d1,d2,u1,u2"
	for (i = 0; i < 200; i++) { t = i * 0.01
		printf "%.2f,%.6f,%.6f,%.6e,%.6e,%.3f,%.3f\n", t, -0.1 * t, 0.05 * t, 1e-4 * sin(70 * t), 0, 0, 0 } }' \
	>"$T/other.csv"
set_map="--set backend.type=replay --set backend.replay.file=$T/other.csv
	--set backend.replay.theta1_column=a1 --set backend.replay.theta2_column=a2
	--set backend.replay.deflection1_column=d1 --set backend.replay.deflection2_column=d2
	--set backend.replay.command1_column=u1 --set backend.replay.command2_column=u2"
# shellcheck disable=SC2086
expect_exit 0 ./flexrig run config/paper.yaml --out "$T/other" --quiet $set_map
jq -e '.ticks == 200 and .end_reason == "completed"' "$T/other/summary.json" >/dev/null ||
	fail "foreign replay: $(jq -c '[.ticks, .end_reason]' "$T/other/summary.json")"
rows=$(grep -cv '^#' "$T/other/run.csv")
[ "$rows" -eq 201 ] || fail "foreign replay wrote $rows lines"

# shellcheck disable=SC2086
expect_exit 78 ./flexrig run config/paper.yaml --out "$T/x1" $set_map --set backend.replay.theta1_column=nope
expect_out 'no hub angle column for joint 1: name it in backend.replay.theta1_column'
# shellcheck disable=SC2086
expect_exit 78 ./flexrig run config/paper.yaml --out "$T/x2" $set_map --set loop.period_ms=5
expect_out 'recorded every 10 ms, but the loop runs every 5 ms'
expect_exit 78 ./flexrig run config/paper.yaml --out "$T/x3" --set backend.type=replay
expect_out 'needs backend.replay.file'
