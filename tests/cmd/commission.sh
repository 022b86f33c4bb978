# SPDX-License-Identifier: GPL-3.0-or-later
# flexrig commission: on simulated rigs whose hidden parameters
# (backend.sim.*) the file does not know, the excitation experiments and the
# identification recover the drive gains, the payload's mass and inertia and
# both links' EI within docs/commission.md's tolerances (and, asked for,
# the bridges' scales), commissioned.yaml
# runs the same rig with a controller that meets the step targets, and each
# experiment is a run directory flexrig report reads; a rig the experiments
# cannot determine is refused (exit 65, no commissioned.yaml); a file whose
# safety limits leave no room, a backend that does not move the arm and an
# interrupted run each end cleanly, the experiments so far kept readable.
. tests/lib.sh

F=config/paper-lqr.yaml
PAY='--set backend.sim.payload_mass_kg=0.05 --set backend.sim.payload_inertia_kgm2=2.5e-4'

# within REL (a fraction) of WANT: near VALUE WANT REL WHAT
near() {
	awk -v v="$1" -v w="$2" -v r="$3" 'BEGIN { d = v - w; if (d < 0) d = -d
		exit !(d <= r * (w < 0 ? -w : w)) }' || fail "$4: $1, expected $2 within $3"
}
est() { jq -r --arg k "$2" '.identification.params[] | select(.key == $k) | .value' "$1/commission.json"; }

# commissioned DIR GAINSCALE EI1SCALE EI2SCALE [MASS INERTIA]: the tolerances
# on DIR's estimates, the truth being the paper-lqr rig with a payload (0.05
# kg, 2.5e-4 kg m^2 unless given), drive gains GAINSCALE x the file's and
# each link's EI its scale x the file's; the hubs' Coulomb friction, fitted
# beside them, is the sim's bearings' (2e-4 N m; joint 2's 2e-5 is below
# what the experiments resolve, and is none)
commissioned() {
	d=$1
	near "$(est "$d" 'rig.drive[0].gain_Nm_per_V')" "$(awk -v s="$2" 'BEGIN { print 1.298 * s }')" 0.03 "$d: joint 1 gain"
	near "$(est "$d" 'rig.drive[1].gain_Nm_per_V')" "$(awk -v s="$2" 'BEGIN { print 0.646 * s }')" 0.03 "$d: joint 2 gain"
	near "$(est "$d" 'rig.payload.mass_kg')" "${5:-0.05}" 0.10 "$d: payload mass"
	near "$(est "$d" 'rig.payload.inertia_kgm2')" "${6:-2.5e-4}" 0.30 "$d: payload inertia"
	near "$(est "$d" 'rig.links[0].flexural_rigidity_Nm2')" "$(awk -v s="$3" 'BEGIN { print 1.40 * s }')" 0.05 "$d: link 1 EI"
	near "$(est "$d" 'rig.links[1].flexural_rigidity_Nm2')" "$(awk -v s="$4" 'BEGIN { print 0.482 * s }')" 0.05 "$d: link 2 EI"
	near "$(est "$d" 'rig.drive[0].coulomb_Nm')" 2e-4 0.5 "$d: joint 1 Coulomb friction"
	jq -e '.status == "commissioned" and .rig_time_s <= 90
		and ([.identification.params[] | select(.none_resolved | not) | .sigma | . > 0] | all)
		and ([.identification.params[] | select(.key == "rig.drive[1].coulomb_Nm") | .none_resolved] == [true])
		and (.identification.correlation | length == $np)
		and .start.distance_start < .start.distance_file
		and .experiments[3].held_back
		and .experiments[3].rms_identified[1] < .experiments[3].rms_file[1]
		and ([.margins.inputs[] | .gain_up > 1.3 and .phase_deg > 10 and .disk > 0.2] | all)
		and ([.confirm.tracking.joints[] | .true_overshoot_pct <= 5 and .true_settling_time_s <= 2
			and (.true_final_error_rad | fabs) <= 1e-3] | all)' --argjson np "${NP:-8}" "$d/commission.json" >/dev/null ||
		fail "$d/commission.json: $(jq -c '{status, reason, confirm}' "$d/commission.json")"
	for f in commissioned.yaml commission.json commission.html; do [ -s "$d/$f" ] || fail "$d: no $f"; done
	grep -q 'gain_Nm_per_V: .*# identified: .* +- ' "$d/commissioned.yaml" || fail "$d: commissioned.yaml has no sigma"
	grep -q 'Identified parameters' "$d/commission.html" || fail "$d: commission.html has no table"
	grep -q 'Stability margins' "$d/commission.html" || fail "$d: commission.html has no margins"
	# commissioned.yaml is a file flexrig loads, and drives the same rig
	./flexrig check "$d/commissioned.yaml" >/dev/null || fail "$d: commissioned.yaml does not load"
}

# --- four hidden rigs: a payload; with it both links softer (EI x 0.9); link
# 2 softer still (x 0.85) with drive gains x 1.1; a heavier payload with gains
# x 1.05 ---------------------------------------------------------------------
expect_exit 0 ./flexrig commission $F --out "$T/a" $PAY
expect_out 'commissioned in'
expect_out '^    joint 1: gain up to x[0-9.]*, phase [0-9.]* deg, disk 0\.[0-9]*$'
expect_out 'meets the targets'
commissioned "$T/a" 1 1 1
expect_exit 0 ./flexrig commission $F --out "$T/b" --quiet $PAY --set backend.sim.ei_scale=0.9
commissioned "$T/b" 1 0.9 0.9
expect_exit 0 ./flexrig commission $F --out "$T/c" --quiet $PAY --set 'backend.sim.ei_scale=[1, 0.85]' \
	--set backend.sim.drive_gain_scale=1.1
commissioned "$T/c" 1.1 1 0.85
expect_exit 0 ./flexrig commission $F --out "$T/d" --quiet --set backend.sim.payload_mass_kg=0.08 \
	--set backend.sim.payload_inertia_kgm2=4e-4 --set backend.sim.drive_gain_scale=1.05
commissioned "$T/d" 1.05 1 1 0.08 4e-4
# the payload rig whose bridges read 1.1 and 0.9 x what their m_per_V
# assumes, the bridges' scales fitted beside the defaults: the defaults
# alone take joint 1's friction for none and joint 2's gain 2.4 % low
# (docs/commission.md); bridge 1 within 5 % of its static calibration,
# bridge 2 within 15 % (the observer's deflection at the gauge is 0.89-0.93
# x what a statically calibrated bridge reads of link 2's strain here)
DEF=rig.drive.0.gain_Nm_per_V,rig.drive.1.gain_Nm_per_V,rig.payload.mass_kg,rig.payload.inertia_kgm2
DEF=$DEF,rig.links.0.flexural_rigidity_Nm2,rig.links.1.flexural_rigidity_Nm2,rig.drive.0.coulomb_Nm,rig.drive.1.coulomb_Nm
expect_exit 0 ./flexrig commission $F --out "$T/e" --quiet $PAY --set 'backend.sim.bridge_gain_scale=[1.1, 0.9]' \
	--params $DEF,backend.bridges.0.m_per_V,backend.bridges.1.m_per_V
NP=10 commissioned "$T/e" 1 1 1
near "$(est "$T/e" 'backend.bridges[0].m_per_V')" "$(awk 'BEGIN { print 4.444e-3 / 1.1 }')" 0.05 "bridge 1's scale"
near "$(est "$T/e" 'backend.bridges[1].m_per_V')" "$(awk 'BEGIN { print 5.966e-3 / 0.9 }')" 0.15 "bridge 2's scale"
grep -q '^    - m_per_V: .*# identified: .* +- .* m/V (1 sigma); the file said 0.004444' "$T/e/commissioned.yaml" ||
	fail "commissioned.yaml: no identified bridge scale"
# each experiment is an ordinary run
expect_exit 0 ./flexrig report "$T/a/excite-joint2"
[ -s "$T/a/excite-joint2/report.html" ] || fail "report of an experiment"

# --- must be refused: two unknowns the experiments see only together --------
expect_exit 65 ./flexrig commission $F --out "$T/r" --quiet $PAY \
	--set 'backend.sim.hub_viscous_Nms_per_rad=[0.005, 0]' --params rig.drive.0.viscous_Nms_per_rad,rig.drive.0.back_emf_Vs_per_rad
expect_out 'viscous_Nms_per_rad and rig.drive\[0\].back_emf_Vs_per_rad are not identifiable apart'
[ -e "$T/r/commissioned.yaml" ] && fail "a refused commissioning wrote commissioned.yaml"
jq -e '.status == "refused" and (.reason | test("back_emf"))' "$T/r/commission.json" >/dev/null ||
	fail "refused: $(jq -c '{status, reason}' "$T/r/commission.json")"

# --- the controller designed on the identified model below the file's
# minimum margin: no confirming step, exit 1, the margin named ------------
expect_exit 1 ./flexrig commission $F --out "$T/mm" --quiet $PAY --set control.lqr.min_phase_margin_deg=60
expect_out "no confirming step: the controller designed on the identified model is refused: the loop broken at joint 1's input has a phase margin of [0-9.]* deg .*below control.lqr.min_phase_margin_deg 60"
[ -e "$T/mm/confirm" ] && fail "a refused design, yet a confirming step ran"
jq -e '.status == "not confirmed" and (.margins.error | test("phase margin"))' "$T/mm/commission.json" >/dev/null ||
	fail "refused design: $(jq -c '{status, margins}' "$T/mm/commission.json")"

# --- no room for excitation: hub rates of 20 mrad/s at most ------------------
expect_exit 78 ./flexrig commission $F --out "$T/n" --set 'safety.rate_limit_rad_per_s=[0.02, 0.02]'
expect_out 'no room for excitation: within half of safety.rate_limit_rad_per_s the excitation of joint 1'
[ -e "$T/n/excite-joint1/run.csv" ] && fail "no room, yet an experiment ran"

# --- a backend that does not move the arm (drive gains 1e-4 x) ---------------
# the supervisor trips the first experiment on the frozen encoder ...
expect_exit 1 ./flexrig commission $F --out "$T/m" --quiet --set backend.sim.drive_gain_scale=1e-4
expect_out 'experiment excite-joint1 failed \(exit 1\): .*encoder 1 has not changed for 0.5 s'
expect_exit 0 ./flexrig report "$T/m/excite-joint1"
# ... and without that check, the identification refuses to start
expect_exit 65 ./flexrig commission $F --out "$T/m2" --quiet --set backend.sim.drive_gain_scale=1e-4 \
	--set safety.stale_s=0
expect_out 'the backend is not moving the arm: in excite-joint1 joint 1'
jq -e '.status == "refused"' "$T/m2/commission.json" >/dev/null || fail "not moving: commission.json"

# --- interrupted midway: the real clock, SIGTERM during the first experiment -
./flexrig commission $F --out "$T/i" --quiet --set loop.clock=real >"$T/i.out" 2>&1 &
pid=$!
has_rows() { [ "$({ wc -l <"$T/i/excite-joint1/run.csv"; } 2>/dev/null || echo 0)" -gt 50 ]; }
wait_until 20 has_rows || fail "the first experiment never started"
kill -TERM $pid
st=0
wait $pid || st=$?
[ $st = 143 ] || fail "interrupted: exit $st, expected 143: $(cat "$T/i.out")"
grep -q 'interrupted by signal 15 during excite-joint1: the outputs are at 0 V' "$T/i.out" ||
	fail "interrupted: $(cat "$T/i.out")"
# the run stopped on the signal (its stop path puts the DACs at 0 V) and its record reads back
jq -e '.end_reason | startswith("stopped")' "$T/i/excite-joint1/summary.json" >/dev/null ||
	fail "the run was not stopped: $(jq .end_reason "$T/i/excite-joint1/summary.json")"
expect_exit 0 ./flexrig report "$T/i/excite-joint1"
[ -e "$T/i/excite-joint2" ] && fail "an experiment started after the signal"
jq -e '.status == "interrupted"' "$T/i/commission.json" >/dev/null || fail "interrupted: commission.json"

# --- usage -------------------------------------------------------------------
expect_exit 64 ./flexrig commission $F
expect_out '--out DIR is required'
expect_exit 78 ./flexrig commission "$T/none.yaml" --out "$T/x"
echo "commission: 4 rigs commissioned, 1 refused, no room, not moving, interrupted"
exit 0
