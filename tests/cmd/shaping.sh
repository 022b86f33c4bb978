# SPDX-License-Identifier: GPL-3.0-or-later
# Input shaping on the sim rig with the paper preset (virtual clock): each
# of ZV, ZVD and EI on mode 1 cuts the residual gauge deflection RMS after
# the move in that mode's band by at least 5x on both gauges against the
# unshaped run (flexrig report --baseline); the shaped move ends later by
# the shaper's duration; check prints the shaper; bad shapers are config
# errors at file:line:col.
. tests/lib.sh

expect_exit 0 ./flexrig run config/paper.yaml --out "$T/plain" --quiet
expect_exit 0 ./flexrig report "$T/plain" --quiet
for s in zv zvd ei; do
	expect_exit 0 ./flexrig run config/paper-shaped.yaml --set profile.shaper.type=$s \
		--out "$T/$s" --quiet
	expect_exit 0 ./flexrig report "$T/$s" --baseline "$T/plain"
	expect_out "gauge 1: .*target mode 1"
	m="$T/$s/metrics.json"
	jq -e --arg s "$s" '.residual.shaper.type == $s and .residual.target_mode == 1' "$m" \
		>/dev/null || fail "$s: shaper not recorded: $(jq -c .residual.shaper "$m")"
	for g in 0 1; do
		r=$(jq --argjson g $g '.residual.reduction[$g].target_mode_rms' "$m")
		awk -v r="$r" 'BEGIN { exit !(r >= 5) }' ||
			fail "$s: gauge $((g + 1)): mode 1 cut only ${r}x: $(jq -c .residual "$m")"
	done
	# the shaper's impulses in summary.json, and the move's end
	jq -e '.shaper.impulses | length >= 3 and (map(.[1]) | add | . > 0.999999 and . < 1.000001)' \
		"$T/$s/summary.json" >/dev/null || fail "$s: summary.json shaper: $(jq -c .shaper "$T/$s/summary.json")"
	end=$(jq '.shaper.duration_s + 0.84' "$T/$s/summary.json")
	t0=$(jq '.residual.run.t0_s' "$m")
	awk -v a="$t0" -v b="$end" 'BEGIN { exit !(a - b < 0.011 && b - a < 0.011) }' ||
		fail "$s: move ends at $t0 s, expected $end s (stop + shaper duration)"
	grep -q "input shaper" "$T/$s/report.html" || fail "$s: report.html has no shaper"
	grep -q "Residual vibration after the move" "$T/$s/report.html" ||
		fail "$s: report.html has no residual table"
done
# the paper's tables are for the paper's unshaped command only
jq -e '.paper == null' "$T/zvd/metrics.json" >/dev/null || fail "a shaped run got the paper's tables"
jq -e '.paper != null and .residual.run.gauges[0].rms_m > 0' "$T/plain/metrics.json" >/dev/null ||
	fail "the plain run: $(jq -c .residual "$T/plain/metrics.json")"

expect_exit 0 ./flexrig check config/paper-shaped.yaml
expect_out "^# shaper: zvd on mode 1: 11\.[0-9]+ Hz, damping ratio 0\.0200"
expect_out "on the 10 ms period:"

# bad shapers: file:line:col, the key, exit 78
sed 's/type: zvd  /type: zvx  /' config/paper-shaped.yaml >"$T/bad-type.yaml"
expect_exit 78 ./flexrig check "$T/bad-type.yaml"
expect_out "bad-type.yaml:[0-9]+:[0-9]+: profile.shaper.type: .*zvd"
sed 's/mode: 1  /mode: 5  /' config/paper-shaped.yaml >"$T/bad-mode.yaml"
expect_exit 78 ./flexrig check "$T/bad-mode.yaml"
expect_out "bad-mode.yaml:[0-9]+:[0-9]+: profile.shaper.mode: the model has 4 coupled flexible modes"
expect_exit 78 ./flexrig check config/paper-shaped.yaml --set profile.shaper.mode=9
expect_out "profile.shaper.mode"
# ZV on 11 Hz at 70 ms: a rounded impulse would be negative
sed 's/period_ms: 10  /period_ms: 70  /; s/type: zvd  /type: zv   /' config/paper-shaped.yaml \
	>"$T/bad-neg.yaml"
expect_exit 78 ./flexrig check "$T/bad-neg.yaml"
expect_out "bad-neg.yaml:[0-9]+:[0-9]+: profile.shaper.type: .*negative impulse"
expect_exit 78 ./flexrig run "$T/bad-neg.yaml" --out "$T/neg"
expect_out "negative impulse"
[ ! -e "$T/neg" ] || fail "a bad shaper made a run directory"
# ZVD on 11 Hz at 50 ms: too few samples
expect_exit 78 ./flexrig check config/paper-shaped.yaml --set loop.period_ms=50
expect_out "profile.shaper.type: .*too few samples"
expect_exit 78 ./flexrig check config/paper-shaped.yaml --set profile.shaper.damping_ratio=-0.5
expect_out "damping_ratio=-0.5: must be in \[0, 1\), or -1"
expect_exit 78 ./flexrig check config/paper-shaped.yaml --set profile.shaper.frequency_hz=60
expect_out "frequency_hz=60: must be below the loop's Nyquist frequency"
expect_exit 78 ./flexrig check config/paper-shaped.yaml --set profile.shaper.vtol=0
expect_out "vtol=0: must be in"
# a baseline that is not a run
expect_exit 1 ./flexrig report "$T/zv" --baseline "$T/nothing"
expect_out "baseline"
