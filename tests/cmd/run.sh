# SPDX-License-Identifier: GPL-3.0-or-later
# flexrig run / flexrigd --once: the paper preset end to end through the
# binaries; a bad config exits 78 and writes nothing; SIGINT stops a
# real-clock run cleanly with its rows readable.
. tests/lib.sh

expect_exit 0 ./flexrig run config/paper.yaml --out "$T/a" --quiet
[ -s "$T/a/run.csv" ] && [ -s "$T/a/summary.json" ] && [ -s "$T/a/config.yaml" ] ||
	fail "run directory incomplete: $(ls "$T/a")"
rows=$(grep -cv '^#' "$T/a/run.csv")
[ "$rows" -eq 501 ] || fail "run.csv has $rows lines after the comments, expected header + 500"
jq -e --arg v "$(cat VERSION)" '.ticks == 500 and .overruns == 0 and .dropped_records == 0
	and .end_reason == "completed" and .version == $v
	and (.rig.links[0].steady_state_rad | . < -0.45 and . > -0.55)' "$T/a/summary.json" \
	>/dev/null || fail "summary.json: $(cat "$T/a/summary.json")"
# the run's own config.yaml reproduces the run
expect_exit 0 ./flexrig check "$T/a/config.yaml"

expect_exit 0 ./flexrigd --once config/paper.yaml --out "$T/b"
expect_out 'paper: completed, 500 ticks'
expect_out 'steady state \(rad\)'
cmp -s "$T/a/summary.json" "$T/b/summary.json" && fail "two runs wrote identical summaries (wall time should differ)"
jq -e '.observer' "$T/b/summary.json" >/dev/null || fail "no observer section"

printf 'rig: 3\n' >"$T/bad.yaml"
expect_exit 78 ./flexrig run "$T/bad.yaml" --out "$T/c"
[ ! -e "$T/c" ] || fail "a bad config created its run directory"
expect_exit 64 ./flexrigd
expect_exit 64 ./flexrig run config/paper.yaml --clock sundial

# SIGINT halfway through a 3 s real-clock run
./flexrig run config/paper.yaml --out "$T/d" --clock real --set loop.duration_s=3 --quiet \
	--set loop.priority=80 --set safety.max_consecutive_overruns=0 \
	>"$T/out" 2>&1 &
pid=$!
sleep 1
kill -INT $pid
wait $pid
code=$?
[ "$code" -eq 0 ] || fail "SIGINT: exit $code: $(cat "$T/out")"
expect_out 'stopped at tick'
jq -e '.end_reason | startswith("stopped")' "$T/d/summary.json" >/dev/null ||
	fail "summary after SIGINT: $(cat "$T/d/summary.json")"
rows=$(grep -cv '^#' "$T/d/run.csv")
[ "$rows" -gt 50 ] && [ "$rows" -lt 300 ] || fail "run.csv after SIGINT has $rows lines"

# a bad CSV profile is a config error with its file and line, before any
# hardware is touched
printf 'time_s,volts\n0,0\n0.5,0.1\n0.4,0\n' >"$T/prof.csv"
cat >"$T/csvprof.yaml" <<Y
$(sed -n '/^profile:/q;p' config/paper.yaml)
profile:
  joints:
    - { type: csv, file: prof.csv }
    - { type: zero }
Y
expect_exit 78 ./flexrig run "$T/csvprof.yaml" --out "$T/e"
expect_out "prof.csv:4: "
expect_out "is not greater than the previous row"
[ ! -e "$T/e" ] || fail "a bad profile created its run directory"
printf 'time_s,volts\n0,0\n1,nan\n' >"$T/prof.csv"
expect_exit 78 ./flexrig run "$T/csvprof.yaml" --out "$T/e"
expect_out "prof.csv:3: "
rm "$T/prof.csv"
expect_exit 78 ./flexrig run "$T/csvprof.yaml" --out "$T/e"
expect_out "prof.csv"
