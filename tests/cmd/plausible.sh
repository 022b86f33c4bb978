#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# Plausibility: a 50 kg payload (50 g meant) on the paper's 0.285 kg arm
# is refused with the arm's mass and the unit, where the key's range let
# it through; 0.05 kg and 2 kg still load.  A run whose record ends before
# a link settles says so in the CLI's summary ("not settled", its time
# marked ">"), as the report and sweep pages do.
. tests/lib.sh

expect_exit 78 ./flexrig check config/paper.yaml --set rig.payload.mass_kg=50
expect_out "rig\.payload\.mass_kg=50: 50 kg is more than 10 times the arm's own mass \(0\.285 kg: both links and hub 2\): implausible; the unit is kg \(50 g is 0\.05 kg\)"
expect_exit 78 ./flexrig run config/paper.yaml --set rig.payload.mass_kg=50 --out "$T/heavy"
[ ! -e "$T/heavy" ] || fail "a run directory for the refused payload"
expect_exit 0 ./flexrig check config/paper.yaml --set rig.payload.mass_kg=0.05
expect_exit 0 ./flexrig check config/paper.yaml --set rig.payload.mass_kg=2

# 1.2 s: the move has ended, the arm has not settled
expect_exit 0 ./flexrig run config/paper.yaml --set loop.duration_s=1.2 --out "$T/short"
expect_out '^  settling time \(s\) +>1\.190 +>1\.190 +>1\.190 +>1\.190$'
expect_out 'not settled within the record'
jq -e '.rig.links[0].settled == false' "$T/short/summary.json" >/dev/null ||
	fail "summary.json says link 1 settled"
# 5 s: settled, no mark
expect_exit 0 ./flexrig run config/paper.yaml --out "$T/full"
if grep -q 'not settled\|>[0-9]' "$T/out"; then fail "the full run is marked not settled: $(cat "$T/out")"; fi
echo "plausible: 50 kg refused, an unsettled link marked"
exit 0
