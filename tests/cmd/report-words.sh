#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# The report's words agree with its numbers: the observer-error figure is
# rig - model, as its tables and run.csv's err_ columns are (it said
# "model - rig" over the same curves, negated); the paper tables' note
# says what a large difference from the paper measures.
. tests/lib.sh

expect_exit 0 ./flexrig run config/paper.yaml --out "$T/r"
expect_exit 0 ./flexrig report "$T/r" --figures
svg=$T/r/figure-error.svg
[ -s "$svg" ] || fail "no $svg"
grep -q 'rig - model (mrad)' "$svg" || fail "the error figure's axis does not say rig - model"
if grep -q 'model - rig' "$svg" "$T/r/report.html"; then fail "the report still says model - rig"; fi
grep -q 'rig - model' "$T/r/report.html" || fail "report.html names no rig - model"

# the figure's data: hub 1's error at its largest is err_theta1_rad's, sign and all
python3 - "$T/r/run.csv" <<'PY' || fail "run.csv's err_theta1_rad is not theta1 - model_theta1"
import csv, sys
rows = list(csv.DictReader(l for l in open(sys.argv[1]) if not l.startswith("#")))
worst = max(rows, key=lambda r: abs(float(r["err_theta1_rad"])))
d = float(worst["theta1_rad"]) - float(worst["model_theta1_rad"])
sys.exit(0 if abs(d - float(worst["err_theta1_rad"])) < 1e-9 else 1)
PY

expect_exit 0 ./flexrig sweep config/paper.yaml --payload 0 --out "$T/s" --quiet
grep -q 'A large Δ measures the paper against itself' "$T/s/tables.md" ||
	fail "tables.md does not say what a large Δ measures"
echo "report-words: rig - model throughout, the paper tables framed"
exit 0
