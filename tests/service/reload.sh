# SPDX-License-Identifier: GPL-3.0-or-later
# SIGHUP reloads the rig's config when idle: new safety limits take effect
# for the next experiment; a file with errors, or one that changes the
# backend, the period or the CPUs, is refused and the running config kept.
. tests/lib.sh

S=$T/flexrigd.sock
sed 's/^safety:.*//' config/paper.yaml >"$T/rig.yaml"
printf 'safety:\n  deflection_limit_m: [0.001, 0.05]\n' >>"$T/rig.yaml"
start_daemon "$T/rig.yaml" --set loop.priority=80
# logged N REGEX: the daemon's log has N lines matching REGEX
logged() { [ "$(grep -c -- "$2" "$T/daemon.log")" -eq "$1" ]; }

# the tight limit trips the paper move
expect_exit 1 ./flexrig start "$T/rig.yaml" --socket "$S" --wait
expect_out 'supervisor: link 1 deflects'
wait_until 10 ./flexrig reset --socket "$S" >/dev/null 2>&1 || fail "no reset held in 10 s"

# a broken file is refused, the daemon keeps going
printf 'safety:\n  deflection_limit_m: [oops]\n' >"$T/broken.yaml"
cp "$T/rig.yaml" "$T/good.yaml"
cp "$T/broken.yaml" "$T/rig.yaml"
kill -HUP $dpid
wait_until 5 logged 1 'reload refused, keeping the running config: .*rig.yaml:2:' ||
	fail "broken reload: $(cat "$T/daemon.log")"

# a period change needs a restart
sed 's/period_ms: 10 /period_ms: 5 /' "$T/good.yaml" >"$T/rig.yaml"
grep -q 'period_ms: 5 ' "$T/rig.yaml" || fail "test setup: no period line to change"
kill -HUP $dpid
wait_until 5 logged 1 'reload refused: .* changes the backend or the period' ||
	fail "period reload: $(cat "$T/daemon.log")"

# so does a move of the RT thread to another CPU
awk '/^loop:$/ { print; print "  cpu: 0"; next } { print }' "$T/good.yaml" >"$T/rig.yaml"
grep -q '^  cpu: 0' "$T/rig.yaml" || fail "test setup: no loop section to add cpu to"
kill -HUP $dpid
# (the second such refusal: the period's was the first)
wait_until 5 logged 2 'reload refused: .* or loop.cpu or loop.other_cpus, which needs a restart' ||
	fail "loop.cpu reload: $(cat "$T/daemon.log")"

# a looser limit: reloaded, and the same move now completes
sed 's/deflection_limit_m: \[0.001, 0.05\]/deflection_limit_m: [0.05, 0.05]/' "$T/good.yaml" >"$T/rig.yaml"
kill -HUP $dpid
wait_until 5 logged 1 'reloaded .*rig.yaml' || fail "reload: $(cat "$T/daemon.log")"
expect_exit 0 ./flexrig start "$T/rig.yaml" --socket "$S" --wait --set loop.duration_s=1.5
expect_out 'paper: completed'
expect_exit 0 ./flexrig shutdown --socket "$S"
