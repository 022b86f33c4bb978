# SPDX-License-Identifier: GPL-3.0-or-later
# A stop or safe that reaches the daemon right after a start, before the
# loop has taken the experiment, is for that experiment: it ends at tick 0
# and the arm never moves.  A safe sent before a start does not cancel it.
# Both lines go down one connection in one write: the safe waits for the
# start's reply (replies keep the order of requests), then reaches the loop
# before the experiment's first tick.  A start being prepared holds up no
# other client.
. tests/lib.sh

S=$T/flexrigd.sock
start_daemon config/paper.yaml --set safety.max_consecutive_overruns=0

# send LINE... on one connection at once; print each reply, then the state
# and DAC volts 0.3 s later
pair() {
	EXP=$PWD/config/paper.yaml python3 - "$S" "$@" <<'PY'
import json, os, socket, sys, time
s = socket.socket(socket.AF_UNIX)
s.connect(sys.argv[1])
f = s.makefile("rw")
# the experiment file passed as descriptor 0 with the lines (docs/socket.md)
fd = os.open(os.environ["EXP"], os.O_RDONLY)
socket.send_fds(s, ["".join(l + "\n" for l in sys.argv[2:]).encode()], [fd])
os.close(fd)
for _ in sys.argv[2:]:
    print(f.readline().strip())
time.sleep(0.3)
f.write('{"cmd":"status"}\n')
f.flush()
st = json.loads(f.readline())
print("state", st["state"], "dac", st["last"]["cmd_V"][0], st["last"]["cmd_V"][1])
PY
}
start='{"cmd":"start","file":0,"name":"'$PWD'/config/paper.yaml","cwd":"/"}'

for cmd in safe stop; do
	pair "$start" '{"cmd":"'$cmd'"}' >"$T/out" 2>&1
	expect_out '"ok":true,"experiment":"paper"'
	expect_out '^state idle dac 0(\.0)? 0(\.0)?$'
	expect_exit 0 ./flexrig status --socket "$S"
	want=$([ $cmd = safe ] && echo safe || echo stopped)
	expect_out "^last experiment: paper: $want at tick 0 "
done

# the other order: safe, then start: the experiment runs
pair '{"cmd":"safe"}' "$start" >"$T/out" 2>&1
expect_out '^state running dac -?0\.15 '
expect_exit 0 ./flexrig stop --socket "$S"
# a start that takes long to prepare (a CSV profile of 999,999 rows) does
# not hold up the others: a second client's status is answered while the
# first client still waits for its start's reply
python3 -c "
print('time_s,volts')
for i in range(999999): print('%.6f,0' % (i * 1e-5))" >"$T/long.csv"
python3 - "$S" "$PWD/config/paper.yaml" "$T/long.csv" >"$T/out" 2>&1 <<'PY2'
import json, os, select, socket, sys
a = socket.socket(socket.AF_UNIX); a.connect(sys.argv[1])
b = socket.socket(socket.AF_UNIX); b.connect(sys.argv[1])
fds = [os.open(sys.argv[2], os.O_RDONLY), os.open(sys.argv[3], os.O_RDONLY)]
socket.send_fds(a, [(json.dumps({"cmd": "start", "file": 0, "name": sys.argv[2], "cwd": "/",
    "profiles": [1, None], "set": {"profile.joints.0.type": "csv",
    "profile.joints.0.file": sys.argv[3]}}) + "\n").encode()], fds)
b.sendall(b'{"cmd":"status"}\n')
st = json.loads(b.makefile().readline())
pending = not select.select([a], [], [], 0)[0]
print("status", st["state"], "while the start was prepared:", pending)
print("start", a.makefile().readline().strip())
PY2
expect_out '^status idle while the start was prepared: True$'
expect_out '^start \{"ok":true,"experiment":"paper"'
expect_exit 0 ./flexrig stop --socket "$S"
grep -q 'experiment paper: safe at tick 0' "$T/daemon.log" ||
	fail "the daemon's log does not say the experiment ended at tick 0: $(cat "$T/daemon.log")"

# a client that leaves before its start's reply (its deadline passed, or
# it was interrupted) does not leave the arm moving with nobody told: the
# prepared start is not started
python3 - "$S" "$PWD/config/paper.yaml" "$T/long.csv" >"$T/out" 2>&1 <<'PY3'
import json, os, socket, sys
a = socket.socket(socket.AF_UNIX); a.connect(sys.argv[1])
fds = [os.open(sys.argv[2], os.O_RDONLY), os.open(sys.argv[3], os.O_RDONLY)]
socket.send_fds(a, [(json.dumps({"cmd": "start", "file": 0, "name": sys.argv[2], "cwd": "/",
    "profiles": [1, None], "set": {"profile.joints.0.type": "csv",
    "profile.joints.0.file": sys.argv[3]}}) + "\n").encode()], fds)
a.close()
PY3
left() { grep -q 'experiment paper: its client left before it was prepared: not started' "$T/daemon.log"; }
wait_until 20 left || fail "a start whose client left: no 'not started' in the daemon's log: $(tail -5 "$T/daemon.log")"
expect_exit 0 ./flexrig status --socket "$S"
expect_out '^flexrigd: idle'
exit 0
