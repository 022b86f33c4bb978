# SPDX-License-Identifier: GPL-3.0-or-later
# Files a user names, as a careless or hostile user names them: a FIFO (or
# a directory) given as a CSV profile, a replay recording or a run
# directory's run.csv / summary.json (report, fit) or config.yaml /
# summary.json / metrics.json (export) is refused at once with a message
# that says what it is, never waited on; `flexrig check` reads a CSV
# profile as `run` does (NaN, too many rows, a line too long: 78); a CSV
# that is one huge line costs no more memory than a small one.
# Every command runs under a time-out: a hang fails here, it does not wedge.
. tests/lib.sh

mkfifo "$T/fifo" "$T/fifo.csv"
expect_exit 0 ./flexrig run config/paper.yaml --out "$T/run" --quiet

# within10 CODE REGEX CMD...: exits CODE within 10 s, saying REGEX
within10() {
	code=$1
	re=$2
	shift 2
	expect_exit "$code" timeout 10 "$@"
	expect_out "$re"
}

# a CSV profile that is a FIFO: check, run
csv="--set profile.joints.0.type=csv --set profile.joints.0.file=$T/fifo.csv"
# shellcheck disable=SC2086
within10 78 'fifo.csv.* not a regular file' ./flexrig check config/paper.yaml $csv
# shellcheck disable=SC2086
within10 78 'fifo.csv.* not a regular file' ./flexrig run config/paper.yaml --out "$T/r-csv" $csv

# a replay recording that is a FIFO, or a directory
within10 78 'fifo: not a regular file \(a FIFO\)' ./flexrig run config/paper.yaml --out "$T/r-rep" \
	--set backend.type=replay --set backend.replay.file="$T/fifo"
within10 78 'run: not a regular file \(a directory\)' ./flexrig run config/paper.yaml \
	--out "$T/r-rep2" --set backend.type=replay --set backend.replay.file="$T/run"

# a run directory whose run.csv is a FIFO: report (1) and fit (65: not a usable record)
mkdir "$T/bad"
cp "$T/run/config.yaml" "$T/run/summary.json" "$T/bad/"
mkfifo "$T/bad/run.csv"
within10 1 'bad/run.csv: not a regular file \(a FIFO\)' ./flexrig report "$T/bad"
within10 65 'bad/run.csv: not a regular file \(a FIFO\)' ./flexrig fit "$T/bad" \
	--params rig.drive.0.gain_Nm_per_V
# ... whose summary.json is a FIFO: the report is made, and says the record cannot be checked
mkdir "$T/bad2"
cp "$T/run/config.yaml" "$T/run/run.csv" "$T/bad2/"
mkfifo "$T/bad2/summary.json"
within10 0 'partial record: .*summary.json: not a regular file \(a FIFO\)' ./flexrig report "$T/bad2"
jq -e '.record.partial == true' "$T/bad2/metrics.json" >/dev/null ||
	fail "summary.json a FIFO: metrics.json's record: $(jq -c .record "$T/bad2/metrics.json")"
# ... whose summary.json, config.yaml or metrics.json is a FIFO: export refuses it (65), no file
for f in summary.json config.yaml metrics.json; do
	d=$T/ex-${f%.*}
	mkdir "$d"
	cp "$T/run/run.csv" "$T/run/config.yaml" "$T/run/summary.json" "$d/"
	rm -f "$d/$f"
	mkfifo "$d/$f"
	within10 65 "ex-${f%.*}/$f: not a regular file \\(a FIFO\\)" ./flexrig export "$d"
	for h5 in "$d"/run.h5*; do
		[ ! -e "$h5" ] || fail "export with $f a FIFO left $h5"
	done
done

# check applies run's CSV checks: the same message, the same exit code
printf 'time_s,volts\n0,0\n0.5,nan\n1,0\n' >"$T/nan.csv"
nan="--set profile.joints.0.type=csv --set profile.joints.0.file=$T/nan.csv"
# shellcheck disable=SC2086
expect_exit 78 ./flexrig run config/paper.yaml --out "$T/r-nan" $nan
run_msg=$(sed 's/^flexrig run: //' "$T/out")
# shellcheck disable=SC2086
within10 78 'profile.joints\[0\].file: .*nan.csv:3: volts is not finite' ./flexrig check \
	config/paper.yaml $nan
grep -qF "$run_msg" "$T/out" || fail "check says '$(cat "$T/out")', run says '$run_msg'"
awk 'BEGIN { print "time_s,volts"; for (i = 0; i <= 1000000; i++) printf "%d,0\n", i }' >"$T/rows.csv"
within10 78 'rows.csv:1000002: more than 1000000 data rows' ./flexrig check config/paper.yaml \
	--set profile.joints.0.type=csv --set profile.joints.0.file="$T/rows.csv"
rm -f "$T/rows.csv"

# a CSV that is one 50 MB line: refused at its first 4 KiB, by check and by run,
# at the memory of a run without it (before: run took 104 MB for 100 MB)
{
	printf 'time_s,volts\n0,'
	head -c 50000000 /dev/zero | tr '\0' 1
	printf '\n1,0\n'
} >"$T/long.csv"
long="--set profile.joints.0.type=csv --set profile.joints.0.file=$T/long.csv"
# shellcheck disable=SC2086
within10 78 'long.csv:2: line longer than 4096 bytes' ./flexrig check config/paper.yaml $long
/usr/bin/time -f '%M' -o "$T/rss0" ./flexrig run config/paper.yaml --out "$T/r-base" --quiet ||
	fail "the plain run failed"
# shellcheck disable=SC2086
/usr/bin/time -f '%M' -o "$T/rss1" ./flexrig run config/paper.yaml --out "$T/r-long" --quiet \
	$long >"$T/out" 2>&1
expect_out 'long.csv:2: line longer than 4096 bytes'
rss0=$(tail -1 "$T/rss0")
rss1=$(tail -1 "$T/rss1")
[ "$rss1" -le $((rss0 + 8192)) ] ||
	fail "a 50 MB line took $rss1 KB to refuse; a whole run takes $rss0 KB"
echo "userfiles: 50 MB line refused in $rss1 KB (a whole run: $rss0 KB)"
exit 0
