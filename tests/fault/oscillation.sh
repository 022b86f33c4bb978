# SPDX-License-Identifier: GPL-3.0-or-later
# What the gauges do not see trips the rig: a closed loop's sustained
# oscillation (its command chattering at the limit, or the Kalman
# filter's tip swinging), with its own reason, and the deflection limit
# on the estimated tip as well as the gauge.  A tripped run is never
# "completed" and `flexrig run` exits 1; with safety.oscillation_s 0 the
# same run completes (so the trip, not the plant, ended it); an
# open-loop profile's volts are never taken for an oscillation.
. tests/lib.sh

# tripped NAME REASON_REGEX CONFIG [--set K=V ...]: the run ends by a trip for REASON
tripped() {
	n=$1 why=$2 c=$3
	shift 3
	expect_exit 1 ./flexrig run "$c" --out "$T/$n" --quiet --set loop.duration_s=6 "$@"
	expect_out "supervisor: $why"
	jq -e --arg w "$why" '.end_reason | test("^fault at tick [0-9]+: supervisor: " + $w)' \
		"$T/$n/summary.json" >/dev/null ||
		fail "$n: end_reason $(jq .end_reason "$T/$n/summary.json"), expected a trip for $why"
}

# a command chattering from limit to limit, tick after tick: the PID's
# derivative unfiltered, 5 V s/rad on a count of 3.1 mrad at 2 ms
CHATTER="--set control.joints.0.kd_V_s_per_rad=5 --set control.joints.0.derivative_filter_s=0"
tripped chatter "oscillation: joint 1's command swung between \+/-0\.45 V \(its limit 0\.5 V\) 6 times within 2 s" \
	config/paper-pid.yaml $CHATTER
# at most 2 s of it: the trip's tick is within the window (the PID at 2 ms)
jq -e '.ticks <= 1000' "$T/chatter/summary.json" >/dev/null || fail "chatter tripped late: $(jq .ticks "$T/chatter/summary.json")"
# fewer swings asked for trip sooner; none asked for (0 s), it runs to the end
tripped chatter3 "oscillation: joint 1's command swung .* 3 times within 0\.5 s" config/paper-pid.yaml $CHATTER \
	--set safety.oscillation_reversals=3 --set safety.oscillation_s=0.5
expect_exit 0 ./flexrig run config/paper-pid.yaml --out "$T/chatter0" --quiet --set loop.duration_s=6 \
	$CHATTER --set safety.oscillation_s=0
jq -e '.end_reason == "completed"' "$T/chatter0/summary.json" >/dev/null || fail "chatter0 did not complete"

# the LQR with the weights the preset had before its prefilter and roll-off,
# all of them named so that a change of the preset leaves this loop as it was
# (its gain margin at joint 1 x1.2; docs/closed-loop.md, "Robustness"),
# on drives 16 % stronger than its design: the tips ring at 1.5 Hz, the
# gauges read a few mm
FRAGILE="--set control.lqr.angle_rad=[0.015,0.012] --set control.lqr.hub_rate_rad_per_s=[0.04,0.04]
--set control.lqr.tip_deflection_m=[0.002,0.002] --set control.lqr.tip_rate_m_per_s=[0.02,0.02]
--set control.lqr.volts_rate_V_per_s=[0.15,0.15] --set control.lqr.integral_rad_s=[0.01,0.01]
--set control.lqr.integral_band_rad=0.005 --set control.lqr.prefilter_s=0"
tripped ring "oscillation: link 1's estimated tip swung beyond \+/-10 mm 6 times within 2 s" \
	config/paper-lqr.yaml $FRAGILE --set backend.sim.drive_gain_scale=1.16
# 20 % stronger: link 1's tip goes beyond 50 mm while its gauge reads a few
tripped tip "link 1 deflects -?5[0-9.]* mm at its tip by the estimate, beyond \+/-50 mm" \
	config/paper-lqr.yaml $FRAGILE --set backend.sim.drive_gain_scale=1.2
# the nominal steps and the open-loop bang-bang run to the end
for c in config/paper-lqr.yaml config/paper-pid.yaml config/paper.yaml; do
	n=$(basename "$c" .yaml)
	expect_exit 0 ./flexrig run "$c" --out "$T/$n" --quiet --set loop.duration_s=6
	jq -e '.end_reason == "completed"' "$T/$n/summary.json" >/dev/null || fail "$n did not complete"
done
# bad values are config errors
expect_exit 78 ./flexrig check config/paper-lqr.yaml --set safety.oscillation_reversals=1
expect_out 'safety.oscillation_reversals=1: must be in \[2, 64\] swings'
expect_exit 78 ./flexrig check config/paper-lqr.yaml --set safety.oscillation_command_fraction=0
exit 0
