# SPDX-License-Identifier: GPL-3.0-or-later
# flexrig fit: on sim runs whose true parameters differ from the model's
# (backend.sim.*, seeded noise) the fit recovers them within the stated
# tolerances (docs/fit.md) and lowers the error; with nothing changed the
# replayed observer is run.csv's model to round-off; a parameter the record
# does not determine is refused; fit.yaml merged into the config loads and
# gives the fitted values; a closed-loop record fits as an open-loop one;
# bad arguments and bad records fail cleanly.
. tests/lib.sh

P=config/paper.yaml
G=rig.drive.0.gain_Nm_per_V,rig.drive.1.gain_Nm_per_V

# within REL (a fraction) of WANT: near VALUE WANT REL WHAT
near() {
	awk -v v="$1" -v w="$2" -v r="$3" 'BEGIN { d = v - w; if (d < 0) d = -d
		exit !(d <= r * (w < 0 ? -w : w)) }' || fail "$4: $1, expected $2 within $3"
}
value() { jq -r --argjson i "$2" '.params[$i].value' "$1/fit.json"; }

# --- drive gains 1.15 x the model's, seed 7 ---------------------------------
expect_exit 0 ./flexrig run $P --out "$T/g" --quiet --set backend.sim.drive_gain_scale=1.15 \
	--set backend.sim.seed=7
expect_exit 0 ./flexrig fit "$T/g" --params $G
expect_out 'converged'
expect_out 'rig.drive\[1\].gain_Nm_per_V'
for f in fit.yaml fit.json fit.html; do [ -s "$T/g/$f" ] || fail "no $f"; done
near "$(value "$T/g" 0)" "$(awk 'BEGIN { print 1.296 * 1.15 }')" 0.01 "joint 1 gain"
near "$(value "$T/g" 1)" "$(awk 'BEGIN { print 0.652 * 1.15 }')" 0.01 "joint 2 gain"
j="$T/g/fit.json"
jq -e '.status == "converged" and .ticks == 500 and (.params | length == 2)
	and ([.params[].sigma | . > 0 and . < 0.01] | all)
	and .correlation[0][1] == .correlation[1][0] and .correlation[0][0] == 1
	and .cost_after < .cost_before
	and .rms_after[0] < 0.2 * .rms_before[0] and .rms_after[1] < 0.5 * .rms_before[1]' \
	"$j" >/dev/null || fail "fit.json: $(jq -c . "$j")"
# the replay at the run's values is the run's observer, to run.csv's 9 digits
jq -e '.replay.reproduces_run and .replay.max_abs_diff[0] < 1e-8 and .replay.max_abs_diff[1] < 1e-8
	and .replay.max_abs_diff[2] < 1e-10 and .replay.max_abs_diff[3] < 1e-10' "$j" >/dev/null ||
	fail "replay: $(jq -c .replay "$j")"
for s in 'Fitted parameters' 'RMS over the record' 'Hub angles: rig'; do grep -q "$s" "$T/g/fit.html" || fail "fit.html lacks '$s'"; done
n=$(grep -o '<img [^>]*src="data:image/svg+xml;base64,' "$T/g/fit.html" | wc -l)
[ "$n" -eq 3 ] || fail "fit.html has $n figures, expected 3"

# a config whose observer is not the run's is noticed
expect_exit 0 ./flexrig fit "$T/g" --params rig.drive.0.gain_Nm_per_V --out "$T/g4" \
	--set model.damping_ratio=0.05 --quiet
jq -e '.replay.reproduces_run == false' "$T/g4/fit.json" >/dev/null || fail "changed model not noticed"

# --- fit.yaml merged into the run's config ----------------------------------
# each second-level block of the snippet replaces the config's (docs/fit.md)
awk 'function name(s) { sub(/:.*/, "", s); sub(/^ */, "", s); return s }
	NR == FNR { if ($0 ~ /^#/) next
		if ($0 ~ /^[^ ]/) { top = name($0); next }
		if ($0 ~ /^  [^ #]/) key = top "/" name($0)
		blk[key] = blk[key] $0 "\n"; next }
	/^[^ #]/ { top = name($0); skip = 0 }
	/^  [^ #]/ { key = top "/" name($0); skip = (key in blk)
		if (skip) { printf "%s", blk[key]; next } }
	!skip' "$T/g/fit.yaml" "$T/g/config.yaml" >"$T/merged.yaml"
expect_exit 0 ./flexrig check "$T/merged.yaml"
for i in 0 1; do
	got=$(awk -v i="$i" '/^  drive:/ { d = 1 } d && /gain_Nm_per_V/ { if (n++ == i) { print $3; exit } }' "$T/out")
	near "$got" "$(value "$T/g" "$i")" 0 "merged gain $i"
done
# the same as the --set line fit.yaml gives
# shellcheck disable=SC2046
expect_exit 0 ./flexrig check "$T/g/config.yaml" $(sed -n 's/^#   --set/--set/p' "$T/g/fit.yaml")
sed '1,2d' "$T/out" >"$T/a"
./flexrig check "$T/merged.yaml" | sed '1,2d' >"$T/b"
cmp -s "$T/a" "$T/b" || fail "merged fit.yaml and its --set line differ: $(diff "$T/a" "$T/b")"
# and the merged config's observer is the fitted model: it follows a rig with those gains
expect_exit 0 ./flexrig run "$T/merged.yaml" --out "$T/m" --quiet --set backend.sim.drive_gain_scale=1
jq -e '.observer.rms_angle_error_rad[0] < 0.01' "$T/m/summary.json" >/dev/null ||
	fail "merged config's observer: $(jq -c .observer "$T/m/summary.json")"

# --- a payload the model does not know --------------------------------------
expect_exit 0 ./flexrig run $P --out "$T/p" --quiet --set backend.sim.payload_mass_kg=0.05 \
	--set backend.sim.seed=11
expect_exit 0 ./flexrig fit "$T/p" --params rig.payload.mass_kg --quiet
near "$(value "$T/p" 0)" 0.05 0.05 "payload"
jq -e '.cost_after < .cost_before and .rms_after[1] < 0.05 * .rms_before[1]' "$T/p/fit.json" \
	>/dev/null || fail "payload errors: $(jq -c '[.rms_before, .rms_after]' "$T/p/fit.json")"

# --- three together, bounds given for one -----------------------------------
expect_exit 0 ./flexrig run $P --out "$T/c" --quiet --set backend.sim.payload_mass_kg=0.05 \
	--set backend.sim.drive_gain_scale=1.15 --set backend.sim.seed=3
expect_exit 0 ./flexrig fit "$T/c" --params rig.payload.mass_kg=0:0.2,$G --quiet
near "$(value "$T/c" 0)" 0.05 0.1 "payload (with the gains)"
near "$(value "$T/c" 1)" "$(awk 'BEGIN { print 1.296 * 1.15 }')" 0.05 "joint 1 gain (with the payload)"
near "$(value "$T/c" 2)" "$(awk 'BEGIN { print 0.652 * 1.15 }')" 0.05 "joint 2 gain (with the payload)"
jq -e '.params[0].lo == 0 and .params[0].hi == 0.2 and (.correlation | length == 3)' "$T/c/fit.json" \
	>/dev/null || fail "bounds: $(jq -c .params[0] "$T/c/fit.json")"

# --- the bridges' scale: bridge gains 1.1 and 0.9 x what m_per_V assumes ----
# run.csv holds volts x the file's m_per_V; a fitted m_per_V rescales the
# recorded deflection.  Fitted beside both links' EI (the modes' frequencies
# set EI, their amplitude EI with the scale), each follows its hidden bridge
# gain: the same rig with exact bridges gives m_per_V 1.1 and 0.9 times
# larger.  Against its static calibration bridge 1 is recovered within 5 %;
# bridge 2 comes out 12 % high on this rig, the observer's deflection at the
# gauge being 1.10 x what a statically calibrated bridge reads of its
# strain (docs/fit.md)
B=backend.bridges.0.m_per_V,backend.bridges.1.m_per_V
E=rig.links.0.flexural_rigidity_Nm2=0.9:2.1,rig.links.1.flexural_rigidity_Nm2=0.3:0.72
expect_exit 0 ./flexrig run $P --out "$T/br0" --quiet --set backend.sim.seed=9
expect_exit 0 ./flexrig run $P --out "$T/br" --quiet --set backend.sim.seed=9 \
	--set 'backend.sim.bridge_gain_scale=[1.1, 0.9]'
expect_exit 0 ./flexrig fit "$T/br0" --params $B,$E --quiet
expect_exit 0 ./flexrig fit "$T/br" --params $B,$E --quiet
near "$(value "$T/br" 0)" "$(awk 'BEGIN { print 4.444e-3 / 1.1 }')" 0.05 "bridge 1's scale"
near "$(value "$T/br" 0)" "$(awk -v v="$(value "$T/br0" 0)" 'BEGIN { print v / 1.1 }')" 0.005 "bridge 1's scale, against exact bridges"
near "$(value "$T/br" 1)" "$(awk -v v="$(value "$T/br0" 1)" 'BEGIN { print v / 0.9 }')" 0.005 "bridge 2's scale, against exact bridges"
near "$(value "$T/br" 2)" "$(value "$T/br0" 2)" 0.001 "link 1 EI beside the bridges"
near "$(value "$T/br" 3)" "$(value "$T/br0" 3)" 0.001 "link 2 EI beside the bridges"
jq -e '.status == "converged" and (.correlation[0][2] | fabs) < 0.5 and (.correlation[1][3] | fabs) < 0.5
	and .rms_after[2] < .rms_before[2] and .rms_after[3] < .rms_before[3]' "$T/br/fit.json" >/dev/null ||
	fail "bridges: $(jq -c '{status, correlation, rms_before, rms_after}' "$T/br/fit.json")"
grep -q '^    - m_per_V: .*# fitted: .* +- .*; was 0.004444' "$T/br/fit.yaml" || fail "fit.yaml: no bridge scale"
# shellcheck disable=SC2046
expect_exit 0 ./flexrig check "$T/br/config.yaml" $(sed -n 's/^#   --set/--set/p' "$T/br/fit.yaml")
grep -q "m_per_V: $(value "$T/br" 1)" "$T/out" || fail "fit.yaml's --set line: no bridge 2 scale"
# a record whose gauges bend only quasi-statically (a slow sine on joint 2,
# no edge to ring the modes) sees the scale only over EI: refused
expect_exit 0 ./flexrig run $P --out "$T/brs" --quiet --set 'backend.sim.bridge_gain_scale=[1.1, 0.9]' \
	--set profile.joints.0.type=zero --set profile.joints.1.type=segments \
	--set "profile.joints.1.points=$(awk 'BEGIN { printf "["; for (i = 0; i <= 20; i++)
		printf "%s[%g, %.4f]", i ? ", " : "", i / 4, 0.03 * sin(2 * 3.14159265 * i / 20); print "]" }')"
expect_exit 65 ./flexrig fit "$T/brs" --params backend.bridges.1.m_per_V,rig.links.1.flexural_rigidity_Nm2=0.3:0.72
expect_out 'backend.bridges\[1\].m_per_V and rig.links\[1\].flexural_rigidity_Nm2 are not identifiable apart'
# the scale alone, EI known, it determines
expect_exit 0 ./flexrig fit "$T/brs" --params backend.bridges.1.m_per_V --quiet

# --- a parameter whose best value is its bound ------------------------------
# (on a rig without friction: the sim's own bearing friction, which the
# model lacks, would otherwise give viscous friction a small true value)
expect_exit 0 ./flexrig run $P --out "$T/nf" --quiet --set backend.sim.drive_gain_scale=1.15 \
	--set backend.sim.seed=7 --set 'backend.sim.hub_coulomb_Nm=[0, 0]'
expect_exit 0 ./flexrig fit "$T/nf" --params $G,rig.drive.0.viscous_Nms_per_rad --out "$T/gb" --quiet
jq -e '.params[2].at_bound and .params[2].sigma == null and .params[2].value < 1e-6' \
	"$T/gb/fit.json" >/dev/null || fail "friction on its bound: $(jq -c .params[2] "$T/gb/fit.json")"
near "$(value "$T/gb" 0)" "$(awk 'BEGIN { print 1.296 * 1.15 }')" 0.01 "joint 1 gain beside friction"

# --- a replay-backend run fits as its recording does ------------------------
expect_exit 0 ./flexrig run "$T/g/config.yaml" --out "$T/r" --quiet \
	--set backend.type=replay --set backend.replay.file="$T/g/run.csv"
expect_exit 0 ./flexrig fit "$T/r" --params $G --quiet
near "$(value "$T/r" 0)" "$(value "$T/g" 0)" 1e-9 "replayed run, gain 1"
near "$(value "$T/r" 1)" "$(value "$T/g" 1)" 1e-9 "replayed run, gain 2"

# --- not identifiable: refused, with the reason ------------------------------
expect_exit 0 ./flexrig run $P --out "$T/z" --quiet --set profile.joints.1.type=zero \
	--set backend.sim.drive_gain_scale=1.15
expect_exit 65 ./flexrig fit "$T/z" --params $G
expect_out '^flexrig: rig.drive\[1\].gain_Nm_per_V is not identifiable from this record'
expect_out 'joint 2 is never driven'
[ "$(wc -l <"$T/out")" -eq 1 ] || fail "refusal is not one line: $(cat "$T/out")"
jq -e '.status == "not identifiable" and (.reason | test("never driven"))' "$T/z/fit.json" \
	>/dev/null || fail "refusal fit.json: $(jq -c '[.status, .reason]' "$T/z/fit.json")"
[ ! -e "$T/z/fit.yaml" ] || fail "a refused fit wrote fit.yaml"
# joint 1's gain alone is determined by the same record
expect_exit 0 ./flexrig fit "$T/z" --params rig.drive.0.gain_Nm_per_V --quiet
near "$(value "$T/z" 0)" "$(awk 'BEGIN { print 1.296 * 1.15 }')" 0.01 "joint 1 gain, joint 2 idle"
# hub friction the model lacks is recovered (the sim's own Coulomb bearing
# friction off, so that the viscous friction is the rig's only one); with
# back-EMF beside it, it is refused: the two act only through their sum
expect_exit 0 ./flexrig run $P --out "$T/v" --quiet --set backend.sim.hub_viscous_Nms_per_rad.0=0.005 \
	--set backend.sim.seed=5 --set 'backend.sim.hub_coulomb_Nm=[0, 0]'
expect_exit 0 ./flexrig fit "$T/v" --params rig.drive.0.viscous_Nms_per_rad --quiet
near "$(value "$T/v" 0)" 0.005 0.05 "hub 1 viscous friction"
expect_exit 65 ./flexrig fit "$T/v" --params rig.drive.0.viscous_Nms_per_rad,rig.drive.0.back_emf_Vs_per_rad
expect_out 'viscous_Nms_per_rad and rig.drive\[0\].back_emf_Vs_per_rad are not identifiable apart'
expect_out 'correlated at'

# --- bad arguments and bad records -------------------------------------------
expect_exit 0 ./flexrig fit --help
expect_out '^usage: flexrig fit RUNDIR --params'
expect_exit 64 ./flexrig fit
expect_exit 64 ./flexrig fit "$T/g"
expect_out '--params is required'
expect_exit 64 ./flexrig fit "$T/g" --params $G --max-iter 0
expect_exit 66 ./flexrig fit "$T/nothere" --params $G
expect_out "^flexrig: $T/nothere: No such file or directory$"
expect_exit 78 ./flexrig fit "$T/g" --params rig.payload.mas_kg
expect_out 'unknown key rig.payload.mas_kg \(did you mean rig.payload.mass_kg\?\)'
expect_exit 78 ./flexrig fit "$T/g" --params model.modes_per_link
expect_out 'not a real number \(an integer\)'
expect_exit 78 ./flexrig fit "$T/g" --params model.stiffness
expect_out 'not a real number \(a name\)'
expect_exit 78 ./flexrig fit "$T/g" --params backend.sim.ei_scale.0
expect_out 'not a parameter of the model'
expect_exit 78 ./flexrig fit "$T/g" --params backend.bridges.0.offset_V
expect_out 'not a parameter of the model'
expect_exit 78 ./flexrig fit "$T/g" --params rig.payload.mass_kg=0.2:0.1
expect_out 'bounds must satisfy LO < HI'
expect_exit 78 ./flexrig fit "$T/g" --params rig.payload.mass_kg=-1:1
expect_exit 78 ./flexrig fit "$T/g" --params rig.payload.mass_kg=0:x
expect_exit 78 ./flexrig fit "$T/g" --params rig.payload.mass_kg,rig.payload.mass_kg
expect_out 'given twice'
# --- a closed-loop record (config/paper-pid.yaml): the commanded volts are
# the controller's, the fit replays them all the same ------------------------
# (the sim's bearing friction off: the controller holds the hubs where it
# acts, and the gains would take up some of it, 1.4 % on joint 2)
expect_exit 0 ./flexrig run config/paper-pid.yaml --out "$T/pid" --quiet \
	--set backend.sim.drive_gain_scale=1.15 --set 'backend.sim.hub_coulomb_Nm=[0, 0]'
expect_exit 0 ./flexrig fit "$T/pid" --params $G
near "$(value "$T/pid" 0)" "$(awk 'BEGIN { print 1.296 * 1.15 }')" 0.01 "closed loop: joint 1 gain"
# joint 2 within 2 %: the chattering 2 ms loop drives the hubs to 17 rad/s and more,
# where the plant's foreshortening with 4 modes and the observer's with 2 differ
# most (+1.3 %; 0.4 % with a 4-mode observer, docs/fit.md)
near "$(value "$T/pid" 1)" "$(awk 'BEGIN { print 0.652 * 1.15 }')" 0.02 "closed loop: joint 2 gain"

mkdir "$T/e"
cp "$T/g/config.yaml" "$T/e/"
grep '^#\|^tick' "$T/g/run.csv" >"$T/e/run.csv"
expect_exit 65 ./flexrig fit "$T/e" --params $G
expect_out 'no ticks recorded \(an empty record\)'
mkdir "$T/n"
cp "$T/g/config.yaml" "$T/n/"
awk -F, -v OFS=, '/^[0-9]/ && $1 == 100 { $11 = "nan" } 1' "$T/g/run.csv" >"$T/n/run.csv"
expect_exit 65 ./flexrig fit "$T/n" --params $G
expect_out 'tick 100: defl1_m is not finite'
rm "$T/n/config.yaml"
expect_exit 66 ./flexrig fit "$T/n" --params $G
expect_out 'config.yaml: cannot open'
exit 0
