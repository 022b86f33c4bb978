# SPDX-License-Identifier: GPL-3.0-or-later
# The LQG of config/paper-lqr.yaml on a rig that is not its model: the
# preset's steps, 6 s runs on the virtual clock, with the sim's own
# parameters set apart from the config's over the mismatch box of
# docs/closed-loop.md ("Robustness"): each drive's gain x0.8 to x1.3, each
# link's EI x0.85 to x1.15, 0.05 kg of payload and 1e-3 kg m^2 of inertia
# the design does not know, a stick of 0.02 and 0.005 N m, link 2 to
# 1.5 rad with 0.1 kg, one tick of DAC delay, and corners of several at
# once.  In every case, on the sim's true angles: no trip, overshoot
# <= 10 %, 2 % settling <= 3.0 s, final error <= 1 mrad (2 with the stick),
# the gauges within 0.2 mm peak to peak over the last second; at the
# nominal points the step targets, <= 5 %, <= 2.0 s, <= 0.5 V.
#
# Today's design meets the box in the cases below that are not in
# OUTSIDE; docs/closed-loop.md ("Robustness") has the table and why the
# rest is outside.  Each case in OUTSIDE must still miss (a design that
# brings one inside updates the list and the table), each other case must
# meet every target; and no case at all completes with a limit cycle the
# supervisor let run (the gauges beyond 1 mm peak to peak in the last
# second: it trips first, or it completes short of a target).
. tests/lib.sh
OUTSIDE="payload0 payload0.05 stick cornerA cornerB cornerC"
P=config/paper-lqr.yaml

# box NAME FINAL_RAD OVERSHOOT_PCT SETTLING_S PEAK_V [--set K=V ...]
box() {
	n=$1 fin=$2 ov=$3 ts=$4 pk=$5
	shift 5
	case " $(echo $OUTSIDE) " in
	*" $n "*) bad=$T/outside ;;
	*) bad=$T/bad ;;
	esac
	: >"$bad.$n"
	box_run "$@"
	if [ "$bad" = "$T/outside" ] && [ ! -s "$bad.$n" ]; then
		echo "$n: meets the box, but is listed as outside it" >>"$T/bad"
	fi
	cat "$bad.$n" >>"$bad"
}
box_run() {
	./flexrig run "$P" --out "$T/$n" --quiet --set loop.duration_s=6 "$@" >"$T/out" 2>&1
	rc=$?
	expect_exit 0 ./flexrig report "$T/$n"
	r=$(jq -r .end_reason "$T/$n/summary.json")
	[ "$rc" = 0 ] && [ "$r" = completed ] || {
		echo "$n: exit $rc, $r" >>"$bad.$n"
		return
	}
	jq -e --argjson fin "$fin" --argjson ov "$ov" --argjson ts "$ts" --argjson pk "$pk" '
		.tracking.joints | length == 2 and all(.[]; .moved and .truth and .true_settled
		and .true_overshoot_pct <= $ov and .true_settling_time_s <= $ts
		and (.true_final_error_rad | fabs) <= $fin and .peak_cmd_V <= $pk)' \
		"$T/$n/metrics.json" >/dev/null ||
		echo "$n: $(jq -c '[.tracking.joints[] | {ov: .true_overshoot_pct,
			ts: .true_settling_time_s, err: .true_final_error_rad, V: .peak_cmd_V}]' \
			"$T/$n/metrics.json")" >>"$bad.$n"
	# no ringing left: each gauge's reading over the last second, peak to peak
	awk -F, -v n="$n" '/^#/ { next } !h { h = 1; for (i = 1; i <= NF; i++) c[$i] = i; next }
		$c["t_s"] >= 5 { for (j = 1; j <= 2; j++) { d = $c["defl" j "_m"]
			if (!(j in lo) || d < lo[j]) lo[j] = d; if (!(j in hi) || d > hi[j]) hi[j] = d } }
		END { for (j = 1; j <= 2; j++) {
			pp = (hi[j] - lo[j]) * 1e3
			if (pp > 0.2) # the target missed
				printf "%s: gauge %d rings %.3g mm peak to peak in the last second\n",
					n, j, pp > "/dev/stderr"
			if (pp > 1) # a limit cycle let through
				printf "%s: gauge %d rings %.3g mm peak to peak in the last second, and the run completed\n",
					n, j, pp } }' "$T/$n/run.csv" 2>>"$bad.$n" >>"$T/bad"
	return 0
}
S=backend.sim
: >"$T/bad"
: >"$T/outside"
# the nominal points: each payload's own design on a rig that is its model
for m in 0 0.05 0.1; do
	box "nominal$m" 0.001 5 2.0 0.5 --set rig.payload.mass_kg=$m
done
# each drive's gain, the corners
for g in '[0.8, 0.8]' '[0.8, 1.3]' '[1.3, 0.8]' '[1.3, 1.3]'; do
	box "gain$(echo "$g" | tr -d '[] ,')" 0.001 10 3.0 10 --set "$S.drive_gain_scale=$g"
done
# each link's EI, the corners
for e in '[0.85, 0.85]' '[0.85, 1.15]' '[1.15, 0.85]' '[1.15, 1.15]'; do
	box "ei$(echo "$e" | tr -d '[] ,')" 0.001 10 3.0 10 --set "$S.ei_scale=$e"
done
# a payload the design does not know: 0.05 kg more, and 1e-3 kg m^2 of inertia
for m in 0 0.05; do
	box "payload$m" 0.001 10 3.0 10 --set rig.payload.mass_kg=$m \
		--set "$S.payload_mass_kg=$(echo "$m + 0.05" | bc)" --set "$S.payload_inertia_kgm2=1e-3"
done
# a stick at each hub (breakaway and kinetic friction alike)
box stick 0.002 10 3.0 10 --set "$S.stiction_Nm=[0.02, 0.005]" --set "$S.hub_coulomb_Nm=[0.02, 0.005]"
# link 2 to 1.5 rad with 0.1 kg
box pose 0.001 10 3.0 10 --set rig.payload.mass_kg=0.1 --set profile.joints.1.target_rad=1.5
# one tick between the read and the torque
box delay 0.001 10 3.0 10 --set "$S.dac_delay_ticks=1"
# corners of several at once
box cornerA 0.002 10 3.0 10 --set "$S.drive_gain_scale=[1.3, 1.3]" --set "$S.ei_scale=[0.85, 0.85]" \
	--set "$S.dac_delay_ticks=1" --set "$S.stiction_Nm=[0.02, 0.005]" --set "$S.hub_coulomb_Nm=[0.02, 0.005]"
box cornerB 0.002 10 3.0 10 --set "$S.drive_gain_scale=[0.8, 0.8]" --set "$S.ei_scale=[1.15, 1.15]" \
	--set rig.payload.mass_kg=0.05 --set "$S.payload_mass_kg=0.1" --set "$S.payload_inertia_kgm2=1e-3" \
	--set "$S.stiction_Nm=[0.02, 0.005]" --set "$S.hub_coulomb_Nm=[0.02, 0.005]"
box cornerC 0.001 10 3.0 10 --set "$S.drive_gain_scale=[1.3, 0.8]" --set "$S.ei_scale=[0.85, 1.15]" \
	--set rig.payload.mass_kg=0.1 --set "$S.payload_mass_kg=0.15" --set "$S.dac_delay_ticks=1"
# what is outside, for the log
sed 's/^/outside: /' "$T/outside"
[ -s "$T/bad" ] && fail "against the box:
$(cat "$T/bad")"
exit 0
