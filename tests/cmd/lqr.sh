# SPDX-License-Identifier: GPL-3.0-or-later
# State feedback at the rig's 10 ms (config/paper-lqr.yaml, virtual clock):
# the Kalman filter and the LQR on the sim rig's own 4-mode plant, steps
# with each payload's design against the targets (with margin, on the
# sim's true hub angles, which the encoders quantise), tip feedback,
# min-jerk; the estimate against the truth, known and unknown payload;
# the identify-then-control workflow with a payload the config does not
# know; a design refused (exit 78); a diverging estimate trips the rig.
# docs/closed-loop.md has the measured figures.
. tests/lib.sh
P=config/paper-lqr.yaml
MJ="--set profile.joints.0.type=min-jerk --set profile.joints.0.move_s=1.5
    --set profile.joints.1.type=min-jerk --set profile.joints.1.move_s=1.5"

# run NAME CONFIG [--set K=V ...]: a run and its report
run() {
	n=$1
	c=$2
	shift 2
	expect_exit 0 ./flexrig run "$c" --out "$T/$n" --set loop.duration_s=6 "$@"
	expect_exit 0 ./flexrig report "$T/$n"
}
# jt NAME FILTER: jq -e over the run's tracking joints ($j) and summary ($s)
jt() {
	jq -e --slurpfile s "$T/$1/summary.json" ".tracking.joints as \$j | \$s[0] as \$s | $2" \
		"$T/$1/metrics.json" >/dev/null ||
		fail "$1: $2: $(jq -c '[.tracking.joints[] | {overshoot_pct, true_overshoot_pct,
			settling_time_s, true_settling_time_s, true_final_error_rad, peak_cmd_V,
			residual_bend_rms_rad}]' "$T/$1/metrics.json") $(jq -c .estimator "$T/$1/summary.json")"
}
# the step targets (overshoot <= 5 %, 2 % settling <= 2.0 s, |V| <= 0.5 V,
# final error <= 1 mrad) on the true hub angle, where the integral action
# of the preset leaves little room (at most 4.8 %, 1.82 s, 0.28 V,
# 0.84 mrad measured); the bending left once settled, 0.7 mm: the
# integral's slow correction after the step leaves 0.28-0.61 mm, where
# 0.26-0.56 mm was measured without it (docs/closed-loop.md, "Offset-free")
STEP='($j | length) == 2 and all($j[]; .moved and .truth and .true_settled
	and .true_overshoot_pct <= 5 and .true_settling_time_s <= 2.0
	and .peak_cmd_V <= 0.5 and (.true_final_error_rad | fabs) <= 0.001
	and .residual_bend_rms_rad * 0.5 <= 0.0007)
	and $s.end_reason == "completed"'
# the estimate against the truth: <= 2 mrad RMS, held at 1.5
EST='all($s.estimator.tip_error_rms_rad[]; . <= 0.0015)'

# the design is printed, and its closed loop is stable on both models
expect_exit 0 ./flexrig check "$P"
expect_out '^# estimator: steady-state Kalman filter, 12 states, at 10 ms'
expect_out '^# lqr: designed for 0 kg of payload on the rigid motion and 2 coupled modes \(11.12, 12.49 Hz\); left out 34.25, 42.06 Hz'
expect_out 'joint 1 gains: on theta1, theta2'
expect_out 'closed-loop pole radii per tick, design model'
awk '/observer model with the estimator/ { getline; if ($2 + 0 >= 0.999 || $2 + 0 <= 0) bad = 1; seen = 1 }
	END { exit bad || !seen }' "$T/out" || fail "no stable observer-model radii in: $(cat "$T/out")"
# ... with its margins at each plant input (docs/closed-loop.md, "Margins")
expect_out '^#   margins at the plant inputs \(the whole LQG on the observer model, the loop broken at one DAC'
expect_out '^#     joint 1: gain down to (none|x0\.[0-9]+ \(-[0-9.]+ dB\)), up to x1\.[0-9]+ \(\+[0-9.]+ dB\); phase [0-9.]+ deg at [0-9.]+ Hz; delay [0-9.]+ ticks; disk 0\.[0-9]+'
expect_out '^#     joint 2: gain down to'
expect_out '^#     both inputs at once: disk 0\.[0-9]+ \(gain x0\.[0-9]+ to x[0-9.]+, phase \+/-[0-9.]+ deg\)'
# a design below a configured minimum margin is refused, naming it
for m in 'min_gain_margin_dB=40:gain margin of [+-][0-9.]+ dB \(x[0-9.]+\), below control.lqr.min_gain_margin_dB 40' \
	'min_phase_margin_deg=89:phase margin of [0-9.]+ deg at [0-9.]+ Hz, below control.lqr.min_phase_margin_deg 89' \
	'min_disk_margin=1.9:disk margin of [0-9.]+ \(gain .*\), below control.lqr.min_disk_margin 1.9'; do
	expect_exit 78 ./flexrig check "$P" --set "control.lqr.${m%%:*}"
	expect_out "control.lqr: the loop broken at joint [12].s input has a ${m#*:}"
done

# steps with each payload's own design, hub and tip feedback
for m in 0 0.05 0.1; do
	run "step$m" "$P" --set rig.payload.mass_kg=$m
	jt "step$m" "$STEP"
	jt "step$m" "$EST"
	run "tip$m" "$P" --set rig.payload.mass_kg=$m --set control.feedback=tip
	jt "tip$m" "$STEP"
	jt "tip$m" "$EST"
done
# summary.json and the report carry the margins the design had
jt step0 '($s.margins.inputs | length) == 2 and all($s.margins.inputs[]; .gain_up > 1 and .phase_deg > 0
	and .disk > 0 and .disk_gain[0] < 1 and .disk_gain[1] > 1) and $s.margins.both.disk > 0'
grep -q '<h2>Stability margins</h2>' "$T/step0/report.html" || fail "no margins section in report.html"
# the measured hub angles agree to the encoder's quantisation (a count is 3.1 mrad)
jt step0 'all($j[]; .overshoot_pct <= 4 and .settling_time_s <= 2.0 and (.final_error_rad | fabs) <= 0.005)'
grep -q 'Closed loop: setpoint tracking' "$T/step0/report.html" || fail "no tracking section"
grep -q 'Estimator' "$T/step0/report.html" || fail "no estimator section in report.html"
# the filter's innovation is reported, and its NIS below its expected value (the
# process noise carries the model's error with margin): a wrong noise model shows
jt step0 '$s.estimator.nis_expected == 4 and $s.estimator.nis_mean > 0.3 and $s.estimator.nis_mean < 4
	and all($s.estimator.innovation_rms_theta_rad[]; . > 0 and . < 0.01)'
# run.csv: 39 columns, the estimate's and the truth's filled
awk -F, '/^#/ { next } !h { h = 1; for (i = 1; i <= NF; i++) c[$i] = i; next }
	NF != 39 || $c["est_tip1_rad"] == "nan" || $c["true_tip2_rad"] == "nan" || $c["nis"] == "nan" { bad = 1 }
	END { exit bad || !h }' "$T/step0/run.csv" || fail "run.csv lacks the estimator's or the truth's columns"

# offset-free: a bearing that sticks (0.02 and 0.005 N m, breakaway and
# kinetic) stops joint 1 short for good without the integral; with it the
# hub is brought in (docs/closed-loop.md, "Offset-free")
STICK="--set backend.sim.stiction_Nm=[0.02,0.005] --set backend.sim.hub_coulomb_Nm=[0.02,0.005]
	--set loop.duration_s=10"
expect_exit 0 ./flexrig run "$P" --out "$T/stick" $STICK
expect_exit 0 ./flexrig report "$T/stick"
jt stick 'all($j[]; (.true_final_error_rad | fabs) <= 0.002)'
expect_exit 0 ./flexrig run "$P" --out "$T/stick0" $STICK --set 'control.lqr.integral_rad_s=[0, 0]'
expect_exit 0 ./flexrig report "$T/stick0"
jt stick0 '($j[0].true_final_error_rad | fabs) >= 0.03'
# integral action on one joint alone is refused
expect_exit 78 ./flexrig check "$P" --set 'control.lqr.integral_rad_s=[0.01, 0]'
expect_out 'integral action on one joint needs it on both'

# min-jerk over 1.5 s: overshoot <= 10 %, held at 8
for m in 0 0.1; do
	run "mj$m" "$P" --set rig.payload.mass_kg=$m $MJ
	jt "mj$m" 'all($j[]; .settled and .true_overshoot_pct <= 8 and .overshoot_pct <= 8)'
done

# a payload the model does not know, open loop: the filter's tip angles
# against the truth, and the open-loop observer's (its own hub angle plus
# its deflection) at least ten times worse; the tip estimate the loop
# records (the measured hub plus the copy's deflection) is near the
# filter's, its error being the deflection's alone (docs/closed-loop.md)
run unknown config/paper.yaml --set estimator.type=kalman --set estimator.encoder_offset_counts=0.5 \
	--set backend.sim.payload_mass_kg=0.05
jt unknown 'all($s.estimator.tip_error_rms_rad[]; . <= 0.002)
	and ([0, 1] | all(. as $k | $s.estimator.tip_error_rms_rad[$k] * 10
		<= $s.estimator.observer_model_tip_error_rms_rad[$k]))'

# identify, then control: 0.05 kg the config does not know.  Designed for
# none, the loop is unstable on it (the design check cannot see a payload
# it is not told of): the estimate runs away and the supervisor trips; a
# 2 s open-loop move, flexrig fit of the payload, and the LQR designed for
# the fitted value less 10 % meet the step targets.  (Designed for none
# the loop now rides it out, but outside the targets: 9.4 and 7.7 %
# overshoot, 4.2 and 5.4 s to settle, 6.3 mrad short at 6 s.)
expect_exit 0 ./flexrig run "$P" --out "$T/blind" --set loop.duration_s=6 \
	--set backend.sim.payload_mass_kg=0.05
expect_exit 0 ./flexrig report "$T/blind"
jt blind 'all($j[]; .true_settling_time_s > 3 and (.true_final_error_rad | fabs) > 0.001)'
expect_exit 0 ./flexrig run config/paper.yaml --out "$T/ident" --set loop.duration_s=2 \
	--set backend.sim.payload_mass_kg=0.05
expect_exit 0 ./flexrig fit "$T/ident" --params rig.payload.mass_kg=0:0.2 --quiet
mp=$(jq -r '.params[0].value' "$T/ident/fit.json")
awk -v m="$mp" 'BEGIN { exit !(m > 0.045 && m < 0.055) }' || fail "fitted payload $mp kg, the rig has 0.05"
run ided "$P" --set backend.sim.payload_mass_kg=0.05 --set rig.payload.mass_kg="$mp" \
	--set control.lqr.payload_margin=0.1
jt ided "$STEP"
jt ided "$EST"

# a design refused: unstable on the observer model, or too close to the unit circle
expect_exit 78 ./flexrig run "$P" --out "$T/r1" --set rig.payload.mass_kg=0.1 \
	--set control.lqr.payload_margin=0.95
expect_out 'control.lqr: the closed loop is unstable on the observer model: a pole of radius 1\.[0-9]+ per tick'
expect_exit 78 ./flexrig check "$P" --set control.lqr.max_pole_radius=0.95
expect_out 'control.lqr: .* beyond control.lqr.max_pole_radius 0.95 .*too close to the unit circle'
expect_exit 78 ./flexrig run "$P" --out "$T/r3" --set estimator.type=none
expect_out 'lqr feeds back the Kalman estimate: it needs estimator.type kalman'
expect_exit 78 ./flexrig check "$P" --set control.design_modes=5
expect_out 'control.design_modes.*4 coupled flexible modes'
[ ! -e "$T/r1" ] && [ ! -e "$T/r3" ] || fail "a refused design left a run directory"

# a diverging estimate trips the rig with its own reason: bridge 2 wired
# the wrong way round (its deflection reads with the wrong sign; the
# preset's loop rides out bridge 1 so wired, a trip at tick 54 with the
# earlier weights, and completes); the
# estimated tip's limit and swing, and the encoders' jump and rate, which
# trip it sooner, out of the way
NOTIP="--set safety.deflection_limit_m=[10,10] --set safety.oscillation_s=0
	--set safety.encoder_jump_rad=100 --set safety.rate_limit_rad_per_s=[1e4,1e4]"
expect_exit 1 ./flexrig run "$P" --out "$T/div" --set backend.bridges.1.m_per_V=-5.966e-3 $NOTIP
expect_out 'supervisor: the estimate diverged: (gauge|encoder) [12].s innovation beyond 50 sigma for 10 ticks'
jq -e '.end_reason | test("estimate diverged")' "$T/div/summary.json" >/dev/null ||
	fail "summary.json does not say the estimate diverged"
# ... and with the bound off it does not trip for that reason
./flexrig run "$P" --out "$T/div0" --set backend.bridges.1.m_per_V=-5.966e-3 $NOTIP \
	--set estimator.divergence_s=0 >"$T/out" 2>&1
grep -q 'estimate diverged' "$T/out" && fail "divergence_s 0 still tripped on the estimate"
exit 0
