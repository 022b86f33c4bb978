#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# The mistakes a newcomer makes first, each with what is wrong, where and
# what to do, and one exit code per kind across commands (docs/config.md,
# "Exit codes"): a key typo, a value with its unit written in, a missing
# file (78 for every command that takes a config; where a relative name
# was looked for), no such run (66 for report, export and fit), and no
# daemon on the socket (which socket, how to start one, the service's).
. tests/lib.sh

printf 'name: t\nloop:\n  duraton_s: 5\n' >"$T/typo.yaml"
expect_exit 78 ./flexrig check "$T/typo.yaml"
expect_out "$T/typo.yaml:3:3: loop.duraton_s: unknown key \(did you mean duration_s\?\)"

printf 'name: t\nloop:\n  duration_s: 5 s\n' >"$T/unit.yaml"
expect_exit 78 ./flexrig check "$T/unit.yaml"
expect_out "$T/unit.yaml:3:15: loop.duration_s: expected a number, got '5 s': the unit is the key's \(s\); write the number alone: 5$"
expect_exit 78 ./flexrig run config/paper.yaml --set rig.payload.mass_kg=50g
expect_out "expected a number, got '50g': the key's unit is kg; write the value in kg, without a unit"

# a missing file: 78 and where it was looked for, whichever command
mkdir "$T/elsewhere"
top=$(pwd)
for c in check run modes sweep safe start; do
	(cd "$T/elsewhere" && "$top/flexrig" $c nothere.yaml $([ $c = sweep ] && echo --payload 0)) >"$T/out" 2>&1
	rc=$?
	[ $rc -eq 78 ] || fail "flexrig $c of a missing file exited $rc, not 78: $(cat "$T/out")"
	expect_out "nothere\.yaml: cannot open: No such file or directory \(looked for in $T/elsewhere, the current directory: give the path from there, or an absolute one\)"
done
expect_exit 78 ./flexrigd -c "$T/nothere.yaml"
expect_out "$T/nothere.yaml: cannot open: No such file or directory$"

# no such run: 66, whichever command reads one
expect_exit 66 ./flexrig report "$T/norun"
expect_exit 66 ./flexrig export "$T/norun"
expect_exit 66 ./flexrig fit "$T/norun" --params rig.drive.0.gain_Nm_per_V

# no daemon: the socket tried, how to start one on it, the service
expect_exit 1 ./flexrig status --socket "$T/no.sock"
expect_out "flexrigd is not running at $T/no\.sock \(no socket there\): start one on it \(\`flexrigd -c RIG\.yaml --socket $T/no\.sock\`\), or the service \(\`systemctl start flexrigd\`, socket /run/flexrig/flexrigd\.sock\)"
FLEXRIG_SOCKET=$T/env.sock expect_exit 1 ./flexrig stop
expect_out "not running at $T/env\.sock"
# a daemon that takes the connection and never answers: said so, not
# "closed the connection"
python3 -c '
import socket, sys, time
s = socket.socket(socket.AF_UNIX)
s.bind(sys.argv[1])
s.listen(1)
c, _ = s.accept()
time.sleep(20)' "$T/mute.sock" &
mute=$!
wait_until 5 test -S "$T/mute.sock"
expect_exit 1 ./flexrig status --socket "$T/mute.sock"
expect_out "flexrigd did not answer within 5 s"
kill $mute
echo "first-errors: typo, unit, missing file, no run, no daemon, a mute daemon"
exit 0
