# SPDX-License-Identifier: GPL-3.0-or-later
# flexrig modes: the JSON shape of the issue, frequencies ascending,
# four coupled modes with two assumed modes per link, payload lowers them.
. tests/lib.sh

expect_exit 0 ./flexrig modes config/paper.yaml --json
jq -e '(.coupled_hz | length == 4) and (.links | length == 2)
	and (.links[0].beta_per_m | length == 2) and (.links[1].clamped_hz | length == 2)
	and (.coupled_hz == (.coupled_hz | sort)) and (.coupled_hz[0] > 5)' "$T/out" >/dev/null ||
	fail "modes --json shape: $(cat "$T/out")"
f0=$(jq '.coupled_hz[0]' "$T/out")
expect_exit 0 ./flexrig modes config/paper-payload-0.1.yaml --json
f1=$(jq '.coupled_hz[0]' "$T/out")
awk -v a="$f0" -v b="$f1" 'BEGIN { exit !(b < a) }' || fail "payload did not lower mode 1: $f0 -> $f1"

expect_exit 0 ./flexrig modes config/paper.yaml
expect_out 'coupled modes, hubs free \(Hz\):'
expect_out 'link 2 clamped at its hub'
