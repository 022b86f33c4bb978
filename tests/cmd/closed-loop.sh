# SPDX-License-Identifier: GPL-3.0-or-later
# The closed loop on the sim rig (config/paper-pid.yaml, virtual clock):
# step responses within the stated overshoot and settling bounds, read by
# `flexrig report` from metrics.json; stable over the payload range with
# the same gains; a saturating command with a large integral gain does
# not wind up; min-jerk and trapezoid setpoints are followed; the tip
# estimate is reported and can be the feedback; strain feedback damps the
# links; config errors name the key.
. tests/lib.sh
P=config/paper-pid.yaml

# run NAME [--set K=V ...]: a run and its report, metrics in $T/NAME/metrics.json
run() {
	n=$1
	shift
	expect_exit 0 ./flexrig run "$P" --out "$T/$n" "$@"
	expect_exit 0 ./flexrig report "$T/$n"
}
# jt NAME FILTER: jq over the run's tracking section, exit status of -e
jt() {
	jq -e ".tracking.joints as \$j | $2" "$T/$1/metrics.json" >/dev/null ||
		fail "$1: $2: $(jq -c '.tracking.joints[] | {overshoot_pct, settling_time_s, settled, final_error_rad}' "$T/$1/metrics.json")"
}

# nominal: both hubs step at 0.1 s; overshoot <= 5 %, 2 % settling <= 2.0 s
run step
jt step '($j | length) == 2 and all($j[]; .moved and .settled)'
jt step 'all($j[]; .overshoot_pct <= 5 and .settling_time_s <= 2.0)'
jt step '$j[0].target_rad == -0.5 and $j[1].target_rad == 0.35'
jt step 'all($j[]; (.final_error_rad | fabs) <= 0.01)'
jq -e '.end_reason == "completed"' "$T/step/summary.json" >/dev/null || fail "step did not complete"
grep -q 'Closed loop: setpoint tracking' "$T/step/report.html" || fail "no tracking section"
n=$(grep -o '<img [^>]*src="data:image/svg+xml;base64,' "$T/step/report.html" | wc -l)
[ "$n" -eq 6 ] || fail "report.html has $n figures, expected 6 (5 + tracking)"
# the tip estimate is in run.csv and its error in the report
head -20 "$T/step/run.csv" | grep -q 'setpoint1_rad,setpoint2_rad,tip1_rad,tip2_rad' ||
	fail "run.csv lacks the setpoint and tip columns"
jt step 'all($j[]; .tip_error_rms_rad > 0 and .tip_error_rms_rad < 0.2)'

# stable from 0 to 0.1 kg with the same gains: completes, ends at the target,
# and is still at the end (no limit cycle: over the last second each hub
# stays within 4 encoder counts, 12.6 mrad)
for m in 0.05 0.1; do
	run "p$m" --set rig.payload.mass_kg=$m --set loop.duration_s=8
	jt "p$m" 'all($j[]; .settled and .overshoot_pct <= 40 and (.final_error_rad | fabs) <= 0.01)'
	awk -F, '!/^#/ && $2 + 0 >= 7 { for (j = 9; j <= 10; j++) {
			if (!(j in lo) || $j < lo[j]) lo[j] = $j; if (!(j in hi) || $j > hi[j]) hi[j] = $j } }
		END { for (j = 9; j <= 10; j++) if (hi[j] - lo[j] > 0.0126) bad = 1; exit bad }' \
		"$T/p$m/run.csv" || fail "payload $m: a hub still moves in the last second"
done

# a saturating command (limit 0.1 V) with a large integral gain: the
# integral stops while clipped, so no wind-up overshoot (without the
# anti-windup this run overshoots 146 % and does not settle in 6 s).  One
# encoder count (3.1 mrad) kicks the derivative by 0.7 V, beyond the 0.1 V
# limit: once there the command chatters from limit to limit, which the
# oscillation trip (docs/safety.md) would end; it is off here
run windup --set control.joints.0.ki_V_per_rad_s=2 --set control.joints.0.limit_V=0.1 \
	--set profile.joints.1.type=zero --set loop.duration_s=6 --set safety.oscillation_s=0
jt windup '$j[0].settled and $j[0].overshoot_pct <= 25'
awk -F, '!/^#/ && $2 + 0 > 0.2 && $2 + 0 < 1 && ($3 > 0.1 + 1e-9 || $3 < -0.1 - 1e-9) { bad = 1 } END { exit bad }' \
	"$T/windup/run.csv" || fail "the command left the 0.1 V limit"
jt windup '$j[1].moved == false and ($j[1].final_error_rad | fabs) <= 0.05'

# smooth setpoints are followed: the hub error stays small all the way
for k in min-jerk trapezoid; do
	run "$k" --set profile.joints.0.type=$k --set profile.joints.0.move_s=1.5 \
		--set profile.joints.1.type=$k --set profile.joints.1.move_s=1.5
	jt "$k" 'all($j[]; .settled and .hub_error_max_rad <= 0.06 and .overshoot_pct <= 10)'
done

# tip feedback: the loop closes on the tip estimate and still settles
run tip --set control.feedback=tip --set loop.duration_s=5
jt tip 'all($j[]; .settled and .overshoot_pct <= 10)'

# strain feedback on link 1 damps it: lower deflection RMS after the step
defl_rms() {
	awk -F, '!/^#/ && $2 + 0 >= 0.3 && $2 + 0 <= 1.5 { n++; s += $11; q += $11 * $11 }
		END { m = s / n; printf "%.9g\n", sqrt(q / n - m * m) }' "$T/$1/run.csv"
}
run strain --set control.joints.0.strain_gain_V_per_m=300
a=$(defl_rms step)
b=$(defl_rms strain)
awk -v a="$a" -v b="$b" 'BEGIN { exit !(b < 0.9 * a) }' ||
	fail "strain feedback: link 1 deflection RMS $b m, without $a m"

# config errors: exit 78 with the key
expect_exit 78 ./flexrig run "$P" --set profile.joints.0.type=bang-bang \
	--set profile.joints.0.amplitude_V=0.1 --set profile.joints.0.switch_s=1 \
	--set profile.joints.0.stop_s=2 --out "$T/e1"
expect_out 'profile.joints.0.type=bang-bang: bang-bang commands volts.*hub-angle setpoint'
expect_exit 78 ./flexrig run "$P" --set control.type=open --out "$T/e2"
expect_out 'step is a hub-angle setpoint: it needs control.type pid'
expect_exit 78 ./flexrig run "$P" --set control.joints.1.kp_V_per_rad=0 --out "$T/e3"
expect_out 'control.joints.1.kp_V_per_rad=0: must be greater than 0 with control.type pid'
expect_exit 78 ./flexrig run "$P" --set safety.theta_limit_rad=[0.4,3] --out "$T/e4"
expect_out 'target_rad.*theta_limit'
expect_exit 78 ./flexrig run "$P" --set profile.joints.0.type=trapezoid --out "$T/e5"
expect_out 'move_s'
expect_exit 78 ./flexrig run "$P" --set control.feedback=tips --out "$T/e6"
expect_out 'did you mean|hub, tip|tip'
[ ! -e "$T/e1" ] && [ ! -e "$T/e2" ] || fail "a config error left a run directory"
exit 0
