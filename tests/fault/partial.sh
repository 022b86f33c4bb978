# SPDX-License-Identifier: GPL-3.0-or-later
# A record cut short is never passed off as a whole run: flexrig report and
# flexrig fit read run.csv against summary.json's row count (analysis/
# runrec.c); a torn or short run.csv, or one without summary.json, is
# reported as partial on stderr, on the page and in metrics.json / fit.json.
. tests/lib.sh

expect_exit 0 ./flexrig run config/paper.yaml --out "$T/whole" --quiet

# a whole run: no warning, "partial": false
expect_exit 0 ./flexrig report "$T/whole" --quiet
grep -q 'partial' "$T/out" && fail "a whole run reported partial: $(cat "$T/out")"
jq -e '.record == {"partial": false, "rows": 500, "ticks": 500, "rows_written": 500,
	"torn": false, "why": null}' "$T/whole/metrics.json" >/dev/null ||
	fail "whole: record $(jq -c .record "$T/whole/metrics.json")"
grep -q 'Partial record' "$T/whole/report.html" && fail "whole: the page says partial"

# run.csv cut in the middle of its 364th row, as a crash or a copy cut short leaves it
mkdir "$T/cut"
cp "$T/whole/config.yaml" "$T/whole/summary.json" "$T/cut/"
hdr=$(grep -c '^#' "$T/whole/run.csv")
head -n $((hdr + 1 + 363)) "$T/whole/run.csv" >"$T/cut/run.csv"
sed -n "$((hdr + 1 + 364))p" "$T/whole/run.csv" | head -c 40 >>"$T/cut/run.csv"
expect_exit 0 ./flexrig report "$T/cut" --quiet
expect_out "warning: $T/cut: partial record: run.csv holds 363 whole rows of the 500 summary.json counts, and its last line is torn"
jq -e '.record | .partial and .rows == 363 and .rows_written == 500 and .torn' \
	"$T/cut/metrics.json" >/dev/null || fail "cut: record $(jq -c .record "$T/cut/metrics.json")"
grep -q 'class="warn">Partial record: run.csv holds 363 whole rows' "$T/cut/report.html" ||
	fail "cut: the page does not say it is partial"
expect_exit 0 ./flexrig fit "$T/cut" --params rig.drive.1.gain_Nm_per_V --quiet
expect_out "warning: $T/cut: partial record: run.csv holds 363 whole rows"
jq -e '.record | .partial and .rows == 363' "$T/cut/fit.json" >/dev/null ||
	fail "cut: fit.json record $(jq -c .record "$T/cut/fit.json")"
grep -q 'class="warn">Partial record' "$T/cut/fit.html" || fail "cut: fit.html does not say it"

# a run that never ended (killed): run.csv without summary.json
mkdir "$T/killed"
cp "$T/whole/config.yaml" "$T/killed/"
head -n $((hdr + 1 + 200)) "$T/whole/run.csv" >"$T/killed/run.csv"
expect_exit 0 ./flexrig report "$T/killed" --quiet
expect_out "partial record: no summary.json: the run never ended"
jq -e '.record | .partial and .rows == 200 and .rows_written == null' \
	"$T/killed/metrics.json" >/dev/null ||
	fail "killed: record $(jq -c .record "$T/killed/metrics.json")"

# rows lost to a full disk (summary.json counts them): partial too
mkdir "$T/lost"
cp "$T/whole/config.yaml" "$T/whole/run.csv" "$T/lost/"
jq '.rows_lost = 20 | .ticks = 520 | .io_error = "No space left on device"' \
	"$T/whole/summary.json" >"$T/lost/summary.json"
expect_exit 0 ./flexrig report "$T/lost" --quiet
expect_out 'partial record: the run log lost 20 rows \(No space left on device\)'
exit 0
