# SPDX-License-Identifier: GPL-3.0-or-later
# flexrig check: good presets pass and print units; bad files give
# file:line:col, the key, and exit 78; usage errors exit 64.
. tests/lib.sh

for f in config/paper.yaml config/paper-payload-0.05.yaml config/paper-payload-0.1.yaml; do
	expect_exit 0 ./flexrig check "$f"
	expect_out "^$f: ok"
	expect_out 'length_m: 0.5 +# m'
done

cat >"$T/bad.yaml" <<'Y'
rig:
  links:
    - { length_m: 0.5, mass_kg: 0.08, flexural_rigidity_Nm2: 1.4, hub_inertia_kgm2: 1.46e-3, gauge_position_m: 0.1 }
    - { length_m: 0.5, mass_kg: -0.05, flexural_rigidity_Nm2: 0.482, hub_inertia_kgm2: 0.6e-3, gauge_position_m: 0.1 }
  hub2_mass_kg: 0.155
Y
expect_exit 78 ./flexrig check "$T/bad.yaml"
expect_out "bad.yaml:4:[0-9]+: rig.links\[1\].mass_kg: must be in"

printf 'rig:\n  linkz: []\n' >"$T/unknown.yaml"
expect_exit 78 ./flexrig check "$T/unknown.yaml"
expect_out "unknown.yaml:2:3: rig.linkz: unknown key"

expect_exit 78 ./flexrig check config/paper.yaml --set rig.payload.mass_kg=abc
expect_out "rig.payload.mass_kg=abc: expected a number"

expect_exit 78 ./flexrig check "$T/does-not-exist.yaml"
expect_exit 64 ./flexrig check
expect_exit 64 ./flexrig frobnicate
expect_out "unknown command 'frobnicate'"
