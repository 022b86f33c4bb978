# SPDX-License-Identifier: GPL-3.0-or-later
# A supervisor trip in service mode: the limit is the daemon's own, the
# experiment ends "fault" with the reason, the outputs are at 0 V, motion
# is refused until `flexrig reset`, and the journal (stderr) says why.
. tests/lib.sh

S=$T/flexrigd.sock
start_daemon config/paper.yaml --set loop.priority=80 --set 'safety.deflection_limit_m=[0.001, 0.05]'

# an experiment cannot loosen the daemon's limits
expect_exit 1 ./flexrig start config/paper.yaml --socket "$S" --wait \
	--set 'safety.deflection_limit_m=[0.05, 0.05]'
expect_out 'fault at tick [0-9]+: supervisor: link 1 deflects -?1\.[0-9]* mm at its gauge, beyond \+/-1 mm'
expect_exit 0 ./flexrig status --socket "$S"
expect_out '^flexrigd: tripped: supervisor: link 1 deflects'
expect_out '^joint 1 .* 0\.000$'
expect_exit 1 ./flexrig start config/paper.yaml --socket "$S"
expect_out 'the rig is tripped .*`flexrig reset` first'
# while the link still rings beyond the limit a reset trips again at once;
# once it has settled, the reset holds
reset_holds() {
	./flexrig reset --socket "$S" >"$T/out" 2>&1 && return 0
	grep -q 'tripped again at once: supervisor: link 1 deflects' "$T/out" || fail "reset: $(cat "$T/out")"
	return 1
}
wait_until 10 reset_holds || fail "no reset held in 10 s: $(cat "$T/out")"
expect_exit 0 ./flexrig status --socket "$S"
expect_out '^flexrigd: idle'
grep -q 'flexrigd: tripped: supervisor: link 1 deflects' "$T/daemon.log" || fail "log: $(cat "$T/daemon.log")"
grep -q 'flexrigd: reset: the rig is idle' "$T/daemon.log" || fail "log: $(cat "$T/daemon.log")"
expect_exit 0 ./flexrig shutdown --socket "$S"
