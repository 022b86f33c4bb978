# SPDX-License-Identifier: GPL-3.0-or-later
# flexrig report: metrics.json has the documented keys and agrees with
# summary.json (the same metric code); report.html is one self-contained
# page with its five figures; the paper presets get the paper's tables,
# other runs do not; bad arguments and missing runs fail cleanly.
. tests/lib.sh

expect_exit 0 ./flexrig run config/paper.yaml --out "$T/p0" --quiet
expect_exit 0 ./flexrig report "$T/p0"
expect_out "$T/p0/report.html"
[ -s "$T/p0/report.html" ] && [ -s "$T/p0/metrics.json" ] || fail "no report.html or metrics.json"

m="$T/p0/metrics.json"
# the documented shape
for side in rig model; do
	jq -e --arg s "$side" '.[$s].links | length == 2' "$m" >/dev/null || fail "$side: not two links"
	for k in steady_state_rad settling_time_s overshoot_pct max_deflection_mm; do
		jq -e --arg s "$side" --arg k "$k" \
			'[.[$s].links[] | .[$k] | type == "number"] | all' "$m" >/dev/null ||
			fail "$side.links[].$k is not a number: $(jq -c --arg s "$side" '.[$s]' "$m")"
	done
	jq -e --arg s "$side" '[.[$s].links[] | .resonance_hz | length == 2] | all' "$m" >/dev/null ||
		fail "$side.links[].resonance_hz is not [f1, f2]"
	# the first resonance is found, between the model's lowest coupled mode's
	# neighbourhood (5 Hz) and Nyquist
	jq -e --arg s "$side" '[.[$s].links[] | .resonance_hz[0] | . > 5 and . < 50] | all' "$m" \
		>/dev/null || fail "$side: first resonance: $(jq -c --arg s "$side" '.[$s]' "$m")"
done
jq -e '.observer.rms_angle_error_rad | length == 2' "$m" >/dev/null || fail "observer rms"
jq -e '.observer.over_time.t_s | length == 10' "$m" >/dev/null || fail "observer over time: 10 windows of 0.5 s"
jq -e '.method.spectrum | .window == "rectangular" and .zero_padding == 8
	and .nfft == 4096 and (.resolution_hz > 0.2 and .resolution_hz < 0.3)' "$m" >/dev/null ||
	fail "spectrum method: $(jq -c .method.spectrum "$m")"

# the same numbers as summary.json, to the last digit
for side in rig model; do
	for j in 0 1; do
		for k in steady_state_rad settling_time_s overshoot_pct max_deflection_mm; do
			a=$(jq --arg s "$side" --argjson j "$j" --arg k "$k" '.[$s].links[$j][$k]' "$m")
			b=$(jq --arg s "$side" --argjson j "$j" --arg k "$k" '.[$s].links[$j][$k]' \
				"$T/p0/summary.json")
			[ "$a" = "$b" ] || fail "$side link $j $k: metrics.json $a, summary.json $b"
		done
	done
done
a=$(jq -c .observer.rms_angle_error_rad "$m")
b=$(jq -c .observer.rms_angle_error_rad "$T/p0/summary.json")
[ "$a" = "$b" ] || fail "observer rms: metrics.json $a, summary.json $b"

# kinematics: the observer replayed as it ran (with foreshortening, the default) and
# without, against a plant that foreshortens: the replay is the run's observer, the two
# differ by more than an encoder count (3.1 mrad) during the move, and the matched
# observer's hub-2 error is well under the first-order one's (7.6 against 18.8 mrad)
jq -e '.kinematics | .observer_foreshortening and .plant_foreshortening
	and .replay_matches_observer and .move_end_s == 0.84
	and (.difference.max_angle_rad_move | .[0] > 0.0031 and .[1] > 0.0031)
	and (.difference.max_deflection_mm_move[0] > 0.1)
	and .foreshortening.rms_angle_error_rad[1] < 0.6 * .first_order.rms_angle_error_rad[1]' \
	"$m" >/dev/null || fail "kinematics: $(jq -c .kinematics "$m")"
jq -e '[.observer.rms_angle_error_rad, .kinematics.foreshortening.rms_angle_error_rad]
	| [.[0][0] - .[1][0], .[0][1] - .[1][1]] | map(fabs < 1e-9) | all' "$m" >/dev/null ||
	fail "kinematics as run is not the observer section: $(jq -c '[.observer.rms_angle_error_rad, .kinematics]' "$m")"

# the paper's tables, with differences
jq -e '.paper.payload_kg == 0 and (.paper.model_vs_simulation[0].settling_time_s.paper == 0.85)
	and (.paper.rig_vs_experiment[1].resonance_hz[0].paper == 15.6)
	and (.paper.rig_vs_experiment[0].max_deflection_mm.diff_pct | type == "number")' "$m" \
	>/dev/null || fail "paper section: $(jq -c .paper "$m")"
h="$T/p0/report.html"
for s in 'Table 2: settling time' 'Table 3: resonance' 'Table 4: maximum' 'paper sim' \
	"the paper's Fig. 7" 'Observer error over time' 'true resolution' \
	'Kinematics: axial foreshortening' 'foreshortening (as run)'; do
	grep -q "$s" "$h" || fail "report.html lacks '$s'"
done
n=$(grep -o '<img [^>]*src="data:image/svg+xml;base64,' "$h" | wc -l)
[ "$n" -eq 5 ] || fail "report.html has $n embedded figures, expected 5"
# self-contained: nothing fetched
grep -Eq '(src|href)="(https?:)?//' "$h" && fail "report.html refers to the network"
# the figures are gnuplot's SVG, with labelled axes
grep -o 'base64,[^"]*' "$h" | sed -n 2p | cut -c8- | base64 -d >"$T/angles.svg" ||
	fail "figure 2 is not base64"
grep -q 'gnuplot' "$T/angles.svg" || fail "figure 2 was not drawn by gnuplot"
grep -q 'hub angle (rad)' "$T/angles.svg" || fail "figure 2 has no y label with its unit"

# a first-order observer: the other replay is the one with foreshortening
expect_exit 0 ./flexrig run config/paper.yaml --out "$T/p1" --quiet --set model.foreshortening=false
expect_exit 0 ./flexrig report "$T/p1" --quiet
m1="$T/p1/metrics.json"
jq -e '(.kinematics.observer_foreshortening | not) and .kinematics.replay_matches_observer
	and ([.observer.rms_angle_error_rad, .kinematics.first_order.rms_angle_error_rad]
		| [.[0][0] - .[1][0], .[0][1] - .[1][1]] | map(fabs < 1e-9) | all)
	and ([.kinematics.foreshortening.rms_angle_error_rad[], .kinematics.first_order.rms_angle_error_rad[]]
		| .[1] < .[3])' "$m1" >/dev/null || fail "first-order observer: $(jq -c .kinematics "$m1")"
grep -q 'first order (as run)' "$T/p1/report.html" || fail "report.html: first order not as run"

# a run that is not the paper's experiment: no paper section
expect_exit 0 ./flexrig run config/paper.yaml --out "$T/p3" --quiet --set rig.payload.mass_kg=0.03
expect_exit 0 ./flexrig report "$T/p3" --quiet
[ ! -s "$T/out" ] || fail "--quiet printed: $(cat "$T/out")"
jq -e 'has("paper") | not' "$T/p3/metrics.json" >/dev/null || fail "payload 0.03 has a paper section"
grep -q 'Table 2: settling' "$T/p3/report.html" && fail "payload 0.03 shows the paper's Table 2"

# the 0.1 kg preset is matched to the paper's 0.1 kg row
expect_exit 0 ./flexrig run config/paper-payload-0.1.yaml --out "$T/p10" --quiet
expect_exit 0 ./flexrig report "$T/p10" --quiet
jq -e '.paper.payload_kg == 0.1 and .paper.rig_vs_experiment[0].resonance_hz[0].paper == 7.8' \
	"$T/p10/metrics.json" >/dev/null || fail "0.1 kg: $(jq -c .paper "$T/p10/metrics.json")"

# without config.yaml the report still comes out, and says why
rm "$T/p3/config.yaml" "$T/p3/report.html"
expect_exit 0 ./flexrig report "$T/p3"
expect_out 'config.yaml'
[ -s "$T/p3/report.html" ] || fail "no report without config.yaml"

expect_exit 66 ./flexrig report "$T/nothere"
expect_out 'run.csv'
expect_exit 64 ./flexrig report
expect_exit 64 ./flexrig report "$T/p0" extra
