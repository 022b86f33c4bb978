# SPDX-License-Identifier: GPL-3.0-or-later
# flexrig sweep: three payloads in parallel child runs, each with its
# metrics.json, one combined page with Tables 2-4 and five figures; what
# --payload sets; a --param sweep; config errors stop before anything runs.
. tests/lib.sh

expect_exit 0 ./flexrig sweep config/paper.yaml --payload 0,0.05,0.1 --out "$T/s"
expect_out 'report.html \(3 runs, 0 failed'
expect_out 'sweep: 3/3 done'
for f in report.html sweep.json tables.md; do
	[ -s "$T/s/$f" ] || fail "no $f"
done
jq -e '.runs | length == 3 and all(.exit == 0) and all(.metrics.rig.links | length == 2)' \
	"$T/s/sweep.json" >/dev/null || fail "sweep.json: $(jq -c '.runs[] | {label, exit}' "$T/s/sweep.json")"
jq -e '[.runs[].payload_kg] == [0, 0.05, 0.1]' "$T/s/sweep.json" >/dev/null || fail "payload values"
for d in 00-0 01-0.05 02-0.1; do
	[ -s "$T/s/$d/run.csv" ] && [ -s "$T/s/$d/metrics.json" ] && [ -s "$T/s/$d/summary.json" ] ||
		fail "$d incomplete: $(ls "$T/s/$d")"
done
# --payload M sets the rig's payload mass and 5e-3 M of inertia; sim backend, virtual clock
grep -Eq '^    mass_kg: 0\.1 ' "$T/s/02-0.1/config.yaml" || fail "02-0.1 payload mass"
grep -Eq '^    inertia_kgm2: 0\.0005 ' "$T/s/02-0.1/config.yaml" ||
	fail "02-0.1 payload inertia: $(grep -A2 payload: "$T/s/02-0.1/config.yaml")"
grep -Eq '^  clock: virtual' "$T/s/02-0.1/config.yaml" || fail "not on the virtual clock"
# the runs are the paper's, so the tables carry the paper's columns for every payload
grep -q '| 0.05 | link 1 | settling time (s) |' "$T/s/tables.md" || fail "tables.md: no 0.05 kg row"
grep -q 'paper exp' "$T/s/tables.md" || fail "tables.md: no paper columns"
for s in 'Table 2: settling' 'Table 3: resonance' 'Table 4: maximum'; do
	grep -q "$s" "$T/s/report.html" || fail "report.html lacks '$s'"
done
n=$(grep -o '<img [^>]*src="data:image/svg+xml;base64,' "$T/s/report.html" | wc -l)
[ "$n" -eq 5 ] || fail "report.html has $n figures, expected 5"
# the same metrics as a report of the run itself
a=$(jq -c '.runs[1].metrics.model.links[0].resonance_hz' "$T/s/sweep.json")
b=$(jq -c '.model.links[0].resonance_hz' "$T/s/01-0.05/metrics.json")
[ "$a" = "$b" ] || fail "sweep.json $a against the run's metrics.json $b"

# a generic parameter, and both axes at once
expect_exit 0 ./flexrig sweep config/paper.yaml --param model.damping_ratio=0.01,0.05 \
	--out "$T/d" --quiet --jobs 1
[ ! -s "$T/out" ] || fail "--quiet printed: $(cat "$T/out")"
jq -e '.runs | length == 2 and all(.exit == 0)' "$T/d/sweep.json" >/dev/null || fail "param sweep"
grep -Eq '^  damping_ratio: 0\.05 ' "$T/d/01-0.05/config.yaml" || fail "damping_ratio not set"
expect_exit 0 ./flexrig sweep config/paper.yaml --payload 0,0.1 --param model.stiffness=consistent,paper \
	--out "$T/b" --quiet
jq -e '(.runs | length == 4) and .runs[3].label == "0.1, paper"' "$T/b/sweep.json" >/dev/null ||
	fail "product sweep: $(jq -c '[.runs[].label]' "$T/b/sweep.json")"

# config errors: nothing runs
expect_exit 78 ./flexrig sweep config/paper.yaml --param rig.payload.mas_kg=1,2 --out "$T/e"
expect_out 'did you mean'
[ ! -e "$T/e" ] || fail "a bad key created the sweep directory"
expect_exit 78 ./flexrig sweep config/paper.yaml --param loop.period_ms=10,500 --out "$T/e"
[ ! -e "$T/e" ] || fail "an out-of-range value created the sweep directory"
expect_exit 64 ./flexrig sweep config/paper.yaml
expect_exit 64 ./flexrig sweep config/paper.yaml --payload 0,,0.1
expect_exit 64 ./flexrig sweep config/paper.yaml --payload -1
# up to 256 values an axis (make bench sweeps 100)
expect_exit 64 ./flexrig sweep config/paper.yaml --out "$T/e" \
	--payload "$(awk 'BEGIN { for (i = 0; i <= 256; i++) printf "%s%d", (i ? "," : ""), i }')"
expect_out 'at most 256 values'
expect_exit 64 ./flexrig sweep config/paper.yaml --param nokey
