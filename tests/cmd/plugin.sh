#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# control.type plugin on the sim (docs/controllers.md): the two example
# plugins (examples/controllers/, built by make) run to the end; the
# LQR re-expressed as a plugin gives the built-in LQR's run.csv byte for
# byte but for the timing columns, on a sim whose stiffness (EI x 0.95)
# and drive gains (x 1.05) differ from what the config says (and which
# has 4 modes a link to the model's 2); the PD with strain feedback gives
# the built-in PID's with the same gains as exactly, brings both hubs to
# their setpoints, and its strain feedback damps link 1; flexrig check
# loads a plugin and prints its name, version and the parameters it took;
# a bare name is looked up in daemon.plugin_dirs; summary.json names it;
# the tutorial of docs/controllers.md and a plugin in C++ build and load.
. tests/lib.sh

X=$1/examples/controllers
[ -e "$X/lqr.so" ] && [ -e "$X/pd_strain.so" ] || fail "no $X/*.so (make builds them)"
sim="--set backend.sim.ei_scale=0.95 --set backend.sim.drive_gain_scale=1.05"

# the built-in LQR and the LQR plugin: the same run.csv, timing columns aside
expect_exit 0 ./flexrig run config/paper-lqr.yaml $sim --out "$T/builtin"
expect_exit 0 ./flexrig run config/paper-lqr.yaml $sim --set control.type=plugin \
	--set control.plugin.path="$X/lqr.so" --out "$T/plugin"
expect_out 'paper-lqr: completed, 400 ticks'
# the columns by name: everything but latency_ns and compute_ns
cols=$(grep -v '^#' "$T/builtin/run.csv" | head -1 | tr , '\n' | grep -nvxE 'latency_ns|compute_ns' |
	cut -d: -f1 | paste -sd, -)
for r in builtin plugin; do
	grep -v '^#' "$T/$r/run.csv" | cut -d, -f"$cols" >"$T/$r.rows"
done
[ "$(wc -l <"$T/plugin.rows")" -eq 401 ] || fail "plugin run.csv has $(wc -l <"$T/plugin.rows") lines"
cmp "$T/builtin.rows" "$T/plugin.rows" >/dev/null ||
	fail "the LQR plugin's run.csv differs from the built-in LQR's: $(diff "$T/builtin.rows" "$T/plugin.rows" | head -4)"
# and the plugin moved the arm: hub 1 within 20 mrad of -0.5 rad at the end
tail -1 "$T/plugin.rows" | awk -F, '{ d = $9 + 0.5; exit !(d < 0.02 && d > -0.02) }' ||
	fail "LQR plugin: hub 1 ends at $(tail -1 "$T/plugin.rows" | cut -d, -f9) rad"
grep -q '"name": *"lqr"' "$T/plugin/summary.json" || fail "summary.json: no plugin: $(cat "$T/plugin/summary.json")"
grep -q '"outputs_clamped": *0' "$T/plugin/summary.json" || fail "summary.json: outputs clamped"

# the PD with strain feedback: the built-in PID's run.csv with the same
# gains (300 V/m on link 1), and both hubs at their setpoints (-0.5,
# 0.35 rad) within 10 mrad
expect_exit 0 ./flexrig run config/paper-pid.yaml $sim --set control.type=plugin \
	--set control.plugin.path="$X/pd_strain.so" --out "$T/pd"
expect_out 'paper-pid: completed, 2000 ticks'
expect_exit 0 ./flexrig run config/paper-pid.yaml $sim --set control.joints.0.strain_gain_V_per_m=300 \
	--out "$T/pid"
for r in pd pid; do
	grep -v '^#' "$T/$r/run.csv" | cut -d, -f"$cols" >"$T/$r.rows"
done
cmp "$T/pid.rows" "$T/pd.rows" >/dev/null ||
	fail "pd-strain's run.csv differs from the built-in PID's: $(diff "$T/pid.rows" "$T/pd.rows" | head -4)"
grep -v '^#' "$T/pd/run.csv" | tail -1 | awk -F, '{
	a = $9 + 0.5; b = $10 - 0.35; exit !(a < 0.01 && a > -0.01 && b < 0.01 && b > -0.01) }' ||
	fail "pd-strain: hubs end at $(grep -v '^#' "$T/pd/run.csv" | tail -1 | cut -d, -f9,10)"
# its strain feedback does something: without it (ks1 0) link 1's gauge
# RMS from 0.3 to 1.5 s is over 10 % higher (23 % here)
expect_exit 0 ./flexrig run config/paper-pid.yaml $sim --set control.type=plugin \
	--set control.plugin.path="$X/pd_strain.so" --set 'control.plugin.params={ks1: 0}' --out "$T/pd0"
rms() {
	grep -v '^#' "$1/run.csv" |
		awk -F, 'NR > 1 && $2 >= 0.3 && $2 <= 1.5 { s += $11 * $11; n++ }
			END { printf "%.9g", sqrt(s / n) }'
}
awk -v a="$(rms "$T/pd")" -v b="$(rms "$T/pd0")" 'BEGIN { exit !(a < 0.9 * b) }' ||
	fail "strain feedback: link 1 gauge RMS $(rms "$T/pd") m with it, $(rms "$T/pd0") m without"

# flexrig check: loads it, runs its init dry, says what it took
expect_exit 0 ./flexrig check config/paper-pid.yaml --set control.type=plugin \
	--set control.plugin.path="$X/pd_strain.so" --set 'control.plugin.params={kp1: 1.2, ks1: 250}'
expect_out '^# plugin: pd-strain, version 1.0, controller ABI 1, from /'
expect_out '^# plugin parameters taken: kp1 = 1.2, ks1 = 250$'
expect_out '^# plugin inputs: no estimate'
expect_exit 0 ./flexrig check config/paper-lqr.yaml --set control.type=plugin \
	--set control.plugin.path="$X/lqr.so"
expect_out '^# plugin parameters taken: none$'
expect_out '^# plugin inputs: the Kalman estimate, the LQR design$'

# a bare name: looked up in daemon.plugin_dirs, in order
expect_exit 0 ./flexrig run config/paper-lqr.yaml --set loop.duration_s=0.5 --set control.type=plugin \
	--set daemon.plugin_dirs="$T/none:$X" --set control.plugin.path=lqr.so --out "$T/bare"
expect_out 'completed, 50 ticks'
expect_exit 78 ./flexrig run config/paper-lqr.yaml --set control.type=plugin \
	--set daemon.plugin_dirs="$T/none" --set control.plugin.path=lqr.so --out "$T/bare2"
expect_out "control.plugin.path: plugin lqr.so: lqr.so: no such plugin in daemon.plugin_dirs \\($T/none\\)"
# docs/controllers.md's tutorial, as written: its C builds, checks and runs
awk '/^```c$/ { on = 1; next } /^```$/ && on { exit } on' docs/controllers.md >"$T/hold.c"
[ "$(wc -l <"$T/hold.c")" -ge 30 ] || fail "no tutorial code in docs/controllers.md"
plugin_cc "$T/hold.so" "$T/hold.c"
expect_exit 0 ./flexrig check config/paper-pid.yaml --set control.type=plugin \
	--set control.plugin.path="$T/hold.so" --set 'control.plugin.params={kp: 0.7}'
expect_out '^# plugin: hold, version 0.1, controller ABI 1'
expect_out '^# plugin parameters taken: kp = 0.7$'
expect_exit 0 ./flexrig run config/paper-pid.yaml --set control.type=plugin \
	--set control.plugin.path="$T/hold.so" --set 'control.plugin.params={kp: 0.7}' --out "$T/hold"
expect_out 'paper-pid: completed, 2000 ticks'
# the header is C++'s too (build-essential's g++): a plugin in C++ loads
cat >"$T/cpp.cc" <<'CPP'
#include "controller.h"
static int init(const flexrig_ctl_setup *s, void **st, char *err, size_t n)
{
	double k;

	*st = nullptr;
	return flexrig_param_double(s, "k", 1, &k, err, n);
}
static void step(void *, const flexrig_ctl_input *in, double out[2])
{
	out[0] = -in->hub_rad[0];
	out[1] = 0;
}
extern "C" FLEXRIG_CONTROLLER_EXPORT const flexrig_controller flexrig_controller = {
	FLEXRIG_CONTROLLER_ABI, "cpp", "0", init, nullptr, step, nullptr};
CPP
g++ -shared -fPIC -O2 -Wall -Wextra -Werror -Iinclude/flexrig -o "$T/cpp.so" "$T/cpp.cc" ||
	fail "a C++ plugin does not build against controller.h"
expect_exit 0 ./flexrig check config/paper-pid.yaml --set control.type=plugin \
	--set control.plugin.path="$T/cpp.so" --set 'control.plugin.params={k: 2}'
expect_out '^# plugin: cpp, version 0, controller ABI 1'
echo "plugin: the LQR plugin = the built-in LQR, pd-strain = the built-in PID (run.csv, timing aside)"
exit 0
