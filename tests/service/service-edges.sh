# SPDX-License-Identifier: GPL-3.0-or-later
# flexrigd in service mode at its edges: a status right after an ok start
# says running; every socket line gets one reply, a blank one too; a
# relative or empty "out" is refused like a relative "file"; --socket
# naming a file that is not a socket is refused by the client and the
# daemon (which leaves the file alone); a SIGHUP during an experiment is
# logged at once and applied when it ends.
. tests/lib.sh

S=$T/flexrigd.sock
cp config/paper.yaml "$T/rig.yaml"
start_daemon "$T/rig.yaml" --set loop.priority=80
raw() { # raw BUILD REPLIES TEXT [FILE...]: TEXT sent, FILEs passed as descriptors
	b=$1
	shift
	"$b"/tools/ctlraw "$S" "$@" >"$T/out" 2>&1 || fail "ctlraw: $(cat "$T/out")"
}
idle() {
	wait_until 10 daemon_idle || fail "not idle after 10 s: $(./flexrig status --socket "$S" 2>&1 | head -3)"
}
exp=$(pwd)/config/paper.yaml

# a start and a status in one write, read together: the status already says running
raw "$1" 2 '{"cmd":"start","file":0,"name":"'"$exp"'","cwd":"/","set":{"loop.duration_s":"0.5"}}\n{"cmd":"status"}\n' "$exp"
sed -n 1p "$T/out" | jq -e '.ok' >/dev/null || fail "start: $(cat "$T/out")"
sed -n 2p "$T/out" | jq -e '.state == "running" and .experiment.name == "paper" and
	.experiment.ticks == 50' >/dev/null || fail "status right after start: $(sed -n 2p "$T/out")"
idle

# blank lines get a reply each, as a whitespace-only one does
raw "$1" 3 '\n \t\n{"cmd":"status"}\n'
[ "$(grep -c '"error": *"an empty line' "$T/out")" -eq 2 ] || fail "blank lines: $(cat "$T/out")"
sed -n 3p "$T/out" | jq -e '.ok' >/dev/null || fail "status after blank lines: $(cat "$T/out")"

# "out" a path (relative, empty or not), or a descriptor of a file: refused, nothing made
for out in '"runs/rel"' '""' '"/tmp/x"'; do
	raw "$1" 1 '{"cmd":"start","file":0,"name":"'"$exp"'","cwd":"/","out":'"$out"'}\n' "$exp"
	grep -q 'index of a descriptor' "$T/out" || fail "out $out: $(cat "$T/out")"
done
[ -e runs/rel ] && fail "a relative out made runs/rel in the daemon's directory"
raw "$1" 1 '{"cmd":"start","file":0,"name":"'"$exp"'","cwd":"/","out":1}\n' "$exp" "$exp"
grep -q "no directory's descriptor" "$T/out" || fail "out a file: $(cat "$T/out")"
# the file a FIFO: refused at once, never waited on
mkfifo "$T/fifo"
raw "$1" 1 '{"cmd":"start","file":0,"name":"'"$T/fifo"'","cwd":"/"}\n' "$T/fifo"
grep -q 'not a regular file (a FIFO)' "$T/out" || fail "a FIFO's descriptor: $(cat "$T/out")"
# a descriptor index that came with no descriptor
raw "$1" 1 '{"cmd":"start","file":1,"name":"'"$exp"'","cwd":"/"}\n' "$exp"
grep -q 'no descriptor 1 came' "$T/out" || fail "a missing descriptor: $(cat "$T/out")"
expect_exit 64 ./flexrig start config/paper.yaml --socket "$S" --out ''
expect_out "--out needs a directory"

# --socket naming a plain file: the client says so; the daemon refuses it and leaves it alone
printf 'keep me\n' >"$T/plain"
expect_exit 1 ./flexrig status --socket "$T/plain"
expect_out "$T/plain is not a socket"
expect_exit 1 ./flexrigd -c config/paper.yaml --socket "$T/plain"
expect_out "$T/plain exists and is not a socket"
[ "$(cat "$T/plain" 2>/dev/null)" = 'keep me' ] || fail "flexrigd removed or changed $T/plain"

# SIGHUP during an experiment: logged at once, applied at its end, before the next start
expect_exit 0 ./flexrig start config/paper.yaml --socket "$S" --set loop.duration_s=1.5
sed 's/^safety:.*//' config/paper.yaml >"$T/rig.yaml"
printf 'safety:\n  deflection_limit_m: [0.001, 0.05]\n' >>"$T/rig.yaml"
kill -HUP $dpid
wait_until 5 grep -q "SIGHUP during an experiment: $T/rig.yaml is reloaded when it ends" "$T/daemon.log" ||
	fail "the SIGHUP was not logged: $(cat "$T/daemon.log")"
grep -q 'flexrigd: reloaded' "$T/daemon.log" && fail "reloaded during the experiment: $(cat "$T/daemon.log")"
idle
grep -q "reloaded $T/rig.yaml .*after the experiment that ran at the SIGHUP" "$T/daemon.log" ||
	fail "not reloaded after the experiment: $(cat "$T/daemon.log")"
expect_exit 1 ./flexrig start "$T/rig.yaml" --socket "$S" --wait
expect_out 'supervisor: link 1 deflects .* beyond \+/-1 mm'
expect_exit 0 ./flexrig shutdown --socket "$S"
wait $dpid
dpid=
exit 0
