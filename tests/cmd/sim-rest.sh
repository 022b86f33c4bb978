# SPDX-License-Identifier: GPL-3.0-or-later
# The simulated rig in service mode leaves every state without a restart:
# after an experiment its hubs come to rest (the sim's bearing friction,
# backend.sim.hub_coulomb_Nm), where a frictionless arm drifts on; and a
# hub that has gone beyond its angle limit, which no hand can push back,
# is brought home by the reset (hal/sim.c, sim_reset), so the reset holds.
. tests/lib.sh

S=$T/flexrigd.sock
start_daemon config/paper.yaml --set loop.priority=80 --set 'safety.theta_limit_rad=[0.3, 100]'
angles() { ./flexrig status --socket "$S" | awk '/^joint [12] / { printf "%s ", $3 }'; }

# the paper move goes past the 0.3 rad limit: a trip; the hub coasts on beyond it
expect_exit 1 ./flexrig start config/paper.yaml --socket "$S" --wait
expect_out 'supervisor: hub 1 at -0\.3[0-9]* rad, beyond the limit of \+/-0\.3 rad'
sleep 0.5
# one reset brings the simulated arm home and holds
expect_exit 0 ./flexrig reset --socket "$S"
sleep 0.3
expect_exit 0 ./flexrig status --socket "$S"
expect_out '^flexrigd: idle'
expect_out '^joint 1 +-?0\.0000 '
expect_out '^joint 2 +-?0\.0000 '

# a move within the limits: the arm comes to rest after it, and stays
expect_exit 0 ./flexrig start config/paper.yaml --socket "$S" --wait \
	--set 'profile.joints[0].amplitude_V=-0.05' --set 'profile.joints[1].amplitude_V=-0.01'
expect_out 'paper: completed'
sleep 4
a=$(angles)
sleep 4
b=$(angles)
[ "$a" = "$b" ] || fail "the arm is not at rest 4 s after the move: $a then $b (rad)"
echo "sim-rest: at rest at $b rad"
expect_exit 0 ./flexrig shutdown --socket "$S"
wait $dpid
dpid=
exit 0
