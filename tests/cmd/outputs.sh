# SPDX-License-Identifier: GPL-3.0-or-later
# Output files and run directories: parallel runs into one output.dir each
# get a directory of their own; an empty --out is a usage error (64); a
# disk that refuses a file (here a file-size limit) leaves no cut
# config.yaml, metrics.json or report.html, and an output error exits 74,
# not 1 (the code of a fault), as does a config.yaml that cannot be put in
# place; small ones: fit --params '' is 64, the report names a missing
# config.yaml once.
. tests/lib.sh

# six runs at once, one output.dir: six directories, six whole runs
for i in 1 2 3 4 5 6; do
	./flexrig run config/paper.yaml --set output.dir="$T/par" --quiet >"$T/par-$i.out" 2>&1 &
done
bad=0
for i in 1 2 3 4 5 6; do wait %$i || bad=$((bad + 1)); done
[ "$bad" -eq 0 ] || fail "$bad of 6 parallel runs failed: $(cat "$T"/par-*.out)"
[ "$(ls -d "$T"/par/paper-* | wc -l)" -eq 6 ] || fail "not six run directories: $(ls "$T/par")"
for d in "$T"/par/paper-*; do
	jq -e '.ticks == 500 and .rows_written == 500' "$d/summary.json" >/dev/null ||
		fail "$d: not a whole run"
done

# an empty --out: usage, nothing written
expect_exit 64 ./flexrig run config/paper.yaml --out ''
expect_out "--out needs a directory"
expect_exit 64 ./flexrigd --once config/paper.yaml --out ''

# config.yaml under a 4 KiB file-size limit (it is 9.7 KB): none at all, exit 74
mkdir "$T/lim"
(
	trap '' XFSZ
	ulimit -f 8
	exec ./flexrig run config/paper.yaml --out "$T/lim/r1" --quiet
) >"$T/out" 2>&1
code=$?
[ "$code" -eq 74 ] || fail "config.yaml under the limit: exit $code, expected 74: $(cat "$T/out")"
expect_out 'config.yaml: File too large'
[ -e "$T/lim/r1/config.yaml" ] && fail "a cut config.yaml of $(stat -c %s "$T/lim/r1/config.yaml") bytes was left"
[ "$(ls -A "$T/lim/r1" 2>/dev/null)" = "" ] || fail "left in the run directory: $(ls -A "$T/lim/r1")"

# a directory in config.yaml's way: refused before the run starts, left
# as it is, no run.csv left behind: 74
mkdir -p "$T/cfgdir/r/config.yaml/x"
expect_exit 74 ./flexrig run config/paper.yaml --out "$T/cfgdir/r" --quiet
expect_out "$T/cfgdir/r/config.yaml: not a regular file \(a directory\): not replacing it"
[ -d "$T/cfgdir/r/config.yaml/x" ] && [ ! -e "$T/cfgdir/r/run.csv" ] ||
	fail "the refused run left: $(ls -A "$T/cfgdir/r")"
[ "$(ls -A "$T/cfgdir/r" | grep -c tmp)" -eq 0 ] || fail "a temporary file was left: $(ls -A "$T/cfgdir/r")"

# run.csv under a 32 KiB limit: the run completes, its log is cut: exit 74 (not 1: no fault)
(
	trap '' XFSZ
	ulimit -f 64
	exec ./flexrig run config/paper.yaml --out "$T/lim/r2" --quiet
) >"$T/out" 2>&1
code=$?
[ "$code" -eq 74 ] || fail "run.csv under the limit: exit $code, expected 74: $(cat "$T/out")"
expect_out 'run log: .*run.csv: File too large \([0-9]+ rows written, [0-9]+ lost\)'

# report.html (hundreds of KB) under the limit: no page rather than a cut one, exit 74
expect_exit 0 ./flexrig run config/paper.yaml --out "$T/p0" --quiet
(
	trap '' XFSZ
	ulimit -f 64
	exec ./flexrig report "$T/p0" --quiet
) >"$T/out" 2>&1
code=$?
[ "$code" -eq 74 ] || fail "report under the limit: exit $code, expected 74: $(cat "$T/out")"
[ -e "$T/p0/report.html" ] && fail "a cut report.html was left"
ls "$T/p0" | grep -q '\.tmp$' && fail "a temporary file was left: $(ls "$T/p0")"

# fit --params with no key: usage
expect_exit 64 ./flexrig fit "$T/p0" --params ''
expect_out "params needs KEY"

# the report's message for a missing config.yaml names it once
rm "$T/p0/config.yaml"
expect_exit 0 ./flexrig report "$T/p0" --quiet
[ "$(grep -o "$T/p0/config.yaml" "$T/out" | wc -l)" -eq 1 ] ||
	fail "the path is not named once: $(cat "$T/out")"
expect_out "^flexrig: $T/p0/config.yaml: cannot open: No such file or directory; the report has no config facts"
exit 0
