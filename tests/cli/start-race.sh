# A stop or safe that reaches the daemon right after a start, before the
# loop has taken the experiment, is for that experiment: it ends at tick 0
# and the arm never moves.  A safe sent before a start does not cancel it.
# Both lines go down one connection in one write, so the control thread
# hands the start to the loop and sets the command in the same pass.
. tests/cli-lib.sh

S=$T/flexrigd.sock
./flexrigd -c config/paper.yaml --socket "$S" --set output.dir="$T/runs" \
	--set safety.max_consecutive_overruns=0 >"$T/daemon.log" 2>&1 &
dpid=$!
trap 'kill $dpid 2>/dev/null; rm -rf "$T"' EXIT
for i in $(seq 50); do [ -S "$S" ] && break; sleep 0.1; done
[ -S "$S" ] || fail "no socket after 5 s: $(cat "$T/daemon.log")"

# send LINE... on one connection at once; print each reply, then the state
# and DAC volts 0.3 s later
pair() {
	python3 - "$S" "$@" <<'PY'
import json, socket, sys, time
s = socket.socket(socket.AF_UNIX)
s.connect(sys.argv[1])
f = s.makefile("rw")
f.write("".join(l + "\n" for l in sys.argv[2:]))
f.flush()
for _ in sys.argv[2:]:
    print(f.readline().strip())
time.sleep(0.3)
f.write('{"cmd":"status"}\n')
f.flush()
st = json.loads(f.readline())
print("state", st["state"], "dac", st["last"]["cmd_V"][0], st["last"]["cmd_V"][1])
PY
}
start='{"cmd":"start","file":"'$PWD'/config/paper.yaml"}'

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
grep -q 'experiment paper: safe at tick 0' "$T/daemon.log" ||
	fail "the daemon's log does not say the experiment ended at tick 0: $(cat "$T/daemon.log")"
exit 0
