# SPDX-License-Identifier: GPL-3.0-or-later
# A run directory whose config.yaml is of another run (N4: it used to be
# replaced by a refused second start): `report` and `export` warn, naming
# both config hashes, and report.html and metrics.json say the record is
# not whole; a run directory whose files agree gets no such warning.
. tests/lib.sh

./flexrig run config/paper.yaml --set loop.duration_s=0.3 --out "$T/a" --quiet >"$T/out" 2>&1 ||
	fail "run a: $(cat "$T/out")"
./flexrig run config/paper.yaml --set loop.duration_s=0.4 --out "$T/b" --quiet >"$T/out" 2>&1 ||
	fail "run b: $(cat "$T/out")"
expect_exit 0 ./flexrig report "$T/a"
grep -q 'config hash' "$T/out" && fail "report of a whole run warns: $(cat "$T/out")"
want=$(jq -r .config_hash "$T/a/summary.json")
cp "$T/b/config.yaml" "$T/a/config.yaml"
other=$(jq -r .config_hash "$T/b/summary.json")
./flexrig report "$T/a" >"$T/out" 2>&1
expect_out "config.yaml is of another run \(its config hash $other, run.csv's and summary.json's $want\)"
jq -e '.record.partial and (.record.why | test("config.yaml is of another run"))' \
	"$T/a/metrics.json" >/dev/null || fail "metrics.json: $(jq .record "$T/a/metrics.json")"
grep -q 'config.yaml is of another run' "$T/a/report.html" || fail "report.html does not say so"
./flexrig export "$T/a" --quiet >"$T/out" 2>&1
expect_out "warning: .*config.yaml is of another run \(its config hash $other, run.csv's $want\)"
./flexrig fit "$T/a" --params rig.drive.0.gain_Nm_per_V --out "$T/fit" >"$T/out" 2>&1
expect_out "config.yaml is of another run \(its config hash $other"
exit 0
