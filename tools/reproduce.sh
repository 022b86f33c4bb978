#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# reproduce.sh - regenerates the tables and figures of docs/reproduction.md
# from the presets: the calibration, the paper's experiment at its three
# payloads (run, report, sweep), the paper-literal variants and the
# kinematics each way.  Run by
# `make reproduce`; everything else it writes is in BUILD/reproduce/.
# Usage: tools/reproduce.sh [BUILD_DIR]
set -eu
cd "$(dirname "$0")/.."
B=${1:-build}
out=$B/reproduce
doc=docs/reproduction.md
figs=docs/reproduction
rm -rf "$out"
mkdir -p "$out" "$figs"

echo "== calibration ($B/repro/calibrate config/paper.yaml)"
rc=0
"$B/repro/calibrate" config/paper.yaml >"$out/calibration.md" || rc=$?
if [ "$rc" -eq 2 ]; then
	grep 'is not at this calibration' "$out/calibration.md" >&2
	echo "reproduce: update the presets to the calibration above, or the tables will not match it" >&2
	exit 1
fi
[ "$rc" -eq 0 ] || exit 1
sed -n 's/^Gains[^*]*\*\*\([0-9.]*\)\*\* and \*\*\([0-9.]*\)\*\*.*/  gains \1, \2 N m\/V/p' "$out/calibration.md"

echo "== the presets: flexrig run, flexrig report"
for p in paper paper-payload-0.05 paper-payload-0.1; do
	./flexrig run "config/$p.yaml" --out "$out/$p" --quiet
	./flexrig report "$out/$p" --figures --quiet
	echo "  $out/$p/report.html"
done

echo "== the sweep: flexrig sweep config/paper.yaml --payload 0,0.05,0.1"
./flexrig sweep config/paper.yaml --payload 0,0.05,0.1 --out "$out/sweep" --figures --quiet
echo "  $out/sweep/report.html"

echo "== the paper-literal variants"
# name | what | overrides (the calibrated drive and timing are kept: no refit).
# The simulated plant's automatic step is too long for two of them (the run faults
# with a saturated bridge at tick 3), so they give it a fixed one: eq. (30)'s
# damping overdamps the plant's higher modes, and Table 1's EI puts modes near
# 1.5 kHz (there the observer chooses its own step too: substeps 0).
variants() {
	cat <<'EOF'
consistent|flexrig (consistent stiffness, 2 % modal damping)|
stiffness-paper|model.stiffness: paper (K = omega^2 m, eq. 29)|--set model.stiffness=paper
damping-paper|model.damping: paper (D = 0.1 sqrt(K), eq. 30)|--set model.damping=paper --set backend.sim.substeps=400
both-paper|stiffness and damping: paper|--set model.stiffness=paper --set model.damping=paper --set backend.sim.substeps=400
ei-table1|Table 1's EI (1768.80, 597.87 N m^2)|--set rig.links.0.flexural_rigidity_Nm2=1768.8 --set rig.links.1.flexural_rigidity_Nm2=597.87 --set model.substeps=0 --set backend.sim.substeps=2000
EOF
}
{
	echo "| variant | payload (kg) | link | steady state (rad) | settling (s) | overshoot (%) | max deflection (mm) | mode 1 (Hz) | mode 2 (Hz) |"
	echo "|---|--:|--:|--:|--:|--:|--:|--:|--:|"
	variants | while IFS='|' read -r name what sets; do
		for m in 0 0.1; do
			d="$out/variant-$name-$m"
			# shellcheck disable=SC2086 # $sets is a list of options
			./flexrig run config/paper.yaml --out "$d" --quiet $sets \
				--set rig.payload.mass_kg=$m \
				--set "rig.payload.inertia_kgm2=$(awk -v m="$m" 'BEGIN { print m * 0.005 }')"
			./flexrig report "$d" --quiet
			for j in 0 1; do
				jq -r --arg what "$what" --arg m "$m" --argjson j "$j" '
					def f(d): if . == null then "—" else (. * pow(10; d) | round / pow(10; d) | tostring) end;
					.model.links[$j] as $l
					| "| \(if $j == 0 and $m == "0" then $what else "" end) | \(if $j == 0 then $m else "" end) | \($j + 1) | \($l.steady_state_rad | f(3)) | \($l.settling_time_s | f(2)) | \($l.overshoot_pct | f(1)) | \($l.max_deflection_mm | f(2)) | \($l.resonance_hz[0] | f(2)) | \($l.resonance_hz[1] | f(2)) |"' \
					"$d/metrics.json"
			done
		done
	done
	echo
	echo "The model's columns of each run (the simulated rig keeps consistent stiffness; it follows \`model.damping\` and the rig's EI)."
} >"$out/variants.md"
echo "  $out/variants.md"

echo "== kinematics: the plant's and the observer's foreshortening, each way"
kin() { # true/false -> words
	[ "$1" = true ] && echo "foreshortening" || echo "first order"
}
{
	echo "The paper's experiment on each preset with the simulated plant's and the observer's kinematics set each way (\`backend.sim.foreshortening\`, \`model.foreshortening\`; the defaults, both true, in bold).  Rig − model, RMS over the 5 s record (\`flexrig report\`, observer section):"
	echo
	echo "| preset | plant | observer | hub angle 1 (mrad) | hub angle 2 (mrad) | deflection 1 (mm) | deflection 2 (mm) |"
	echo "|---|---|---|--:|--:|--:|--:|"
	for p in paper paper-payload-0.05 paper-payload-0.1; do
		first=1
		for plant in true false; do
			for obs in true false; do
				d="$out/kinematics-$p-$plant-$obs"
				./flexrig run "config/$p.yaml" --out "$d" --quiet \
					--set backend.sim.foreshortening=$plant --set model.foreshortening=$obs
				./flexrig report "$d" --quiet
				b=""
				[ $plant = true ] && [ $obs = true ] && b="**"
				jq -r --arg p "$([ $first = 1 ] && echo "$p")" --arg pl "$(kin $plant)" \
					--arg ob "$(kin $obs)" --arg b "$b" '
					def f(s; d): (. * s * pow(10; d) | round / pow(10; d) | tostring);
					.observer as $o
					| "| \($p) | \($pl) | \($ob) | \($b)\($o.rms_angle_error_rad[0] | f(1e3; 2))\($b) | \($b)\($o.rms_angle_error_rad[1] | f(1e3; 2))\($b) | \($b)\($o.rms_deflection_error_mm[0] | f(1; 3))\($b) | \($b)\($o.rms_deflection_error_mm[1] | f(1; 3))\($b) |"' \
					"$d/metrics.json"
				first=0
			done
		done
	done
	echo
	echo "The observer with and without foreshortening on the same volts (the default runs above, \`flexrig report\`'s kinematics section): the largest difference during the move (to 0.84 s) and over the record."
	echo
	echo "| preset | hub angles, move (mrad) | hub angles, record (mrad) | deflections, move (mm) |"
	echo "|---|--:|--:|--:|"
	for p in paper paper-payload-0.05 paper-payload-0.1; do
		jq -r --arg p "$p" '
			def f(s; d): (. * s * pow(10; d) | round / pow(10; d) | tostring);
			.kinematics.difference as $d
			| "| \($p) | \($d.max_angle_rad_move[0] | f(1e3; 1)), \($d.max_angle_rad_move[1] | f(1e3; 1)) | \($d.max_angle_rad[0] | f(1e3; 1)), \($d.max_angle_rad[1] | f(1e3; 1)) | \($d.max_deflection_mm_move[0] | f(1; 3)), \($d.max_deflection_mm_move[1] | f(1; 3)) |"' \
			"$out/kinematics-$p-true-true/metrics.json"
	done
	echo
	echo "And what the paper's measures become with the first-order kinematics in both (the rest of this page has the defaults): steady state, maximum gauge deflection and first resonance, model and rig."
	echo
	echo "| preset | kinematics | link | model steady (rad) | rig steady (rad) | model max defl. (mm) | rig max defl. (mm) | model mode 1 (Hz) | rig mode 1 (Hz) |"
	echo "|---|---|--:|--:|--:|--:|--:|--:|--:|"
	for p in paper paper-payload-0.05 paper-payload-0.1; do
		for both in true false; do
			for j in 0 1; do
				jq -r --arg p "$([ $both = true ] && [ $j = 0 ] && echo "$p")" \
					--arg k "$([ $j = 0 ] && kin $both)" --argjson j "$j" '
					def f(d): if . == null then "—" else (. * pow(10; d) | round / pow(10; d) | tostring) end;
					.model.links[$j] as $m | .rig.links[$j] as $r
					| "| \($p) | \($k) | \($j + 1) | \($m.steady_state_rad | f(3)) | \($r.steady_state_rad | f(3)) | \($m.max_deflection_mm | f(2)) | \($r.max_deflection_mm | f(2)) | \($m.resonance_hz[0] | f(2)) | \($r.resonance_hz[0] | f(2)) |"' \
					"$out/kinematics-$p-$both-$both/metrics.json"
			done
		done
	done
} >"$out/kinematics.md"
echo "  $out/kinematics.md"

echo "== figures into $figs/"
for f in angles deflections spectra error; do
	cp "$out/paper/figure-$f.svg" "$figs/payload-0-$f.svg"
	cp "$out/paper-payload-0.1/figure-$f.svg" "$figs/payload-0.1-$f.svg"
done
for f in resonances settling overshoot deflection steady; do
	cp "$out/sweep/figure-$f.svg" "$figs/sweep-$f.svg"
done

# Replace what stands between <!-- BEGIN name --> and <!-- END name --> in $doc.
splice() {
	name=$1
	file=$2
	awk -v name="$name" -v file="$file" '
		$0 == "<!-- BEGIN " name " -->" { print; while ((getline line < file) > 0) print line; skip = 1; next }
		$0 == "<!-- END " name " -->" { skip = 0 }
		!skip { print }' "$doc" >"$doc.tmp"
	mv "$doc.tmp" "$doc"
}
"$B/repro/calibrate" --literal config/paper.yaml >"$out/literal.md"
splice calibration "$out/calibration.md"
splice tables "$out/sweep/tables.md"
splice literal "$out/literal.md"
splice variants "$out/variants.md"
splice kinematics "$out/kinematics.md"
echo "== $doc: tables regenerated"
echo "reproduce: pages in $out/ (sweep/report.html, paper*/report.html)"
