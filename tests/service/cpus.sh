# SPDX-License-Identifier: GPL-3.0-or-later
# loop.cpu: in `flexrig run --clock real` and in flexrigd's service mode
# (control, notify and writer threads up), the RT thread runs on loop.cpu
# alone and every other thread on the other CPUs, or on loop.other_cpus;
# without loop.cpu nothing is pinned; a CPU the process may not use is a
# config error (78) that names it and touches nothing; the virtual clock
# pins nothing.  Placement only: no timing is asserted here.
. tests/lib.sh

n=$(nproc)
if [ "$n" -lt 2 ]; then
	echo "one CPU: loop.cpu needs another for the other threads; skipped"
	exit 0
fi
C=$((n - 1))
ALL=$(awk '/^Cpus_allowed_list/ { print $2 }' /proc/self/status)
OTHERS=$([ $C -eq 1 ] && echo 0 || echo "0-$((C - 1))")
L=$1/tools/notifylisten
N=$T/notify.sock
S=$T/flexrigd.sock
pid=
lpid=
trap 'kill $pid $lpid 2>/dev/null; rm -rf "$T"' EXIT

# placement PID: one line per thread, "main|other COMM CPUS"
placement() {
	for t in /proc/$1/task/*; do
		k=other
		[ "${t##*/}" = "$1" ] && k=main
		echo "$k $(cat "$t/comm") $(awk '/^Cpus_allowed_list/ { print $2 }' "$t/status")"
	done
}
# expect_placement PID MAIN_CPUS OTHER_CPUS MIN_THREADS
expect_placement() {
	placement "$1" >"$T/threads"
	[ "$(wc -l <"$T/threads")" -ge "$4" ] || fail "only $(wc -l <"$T/threads") threads: $(cat "$T/threads")"
	grep -q "^main .* $2\$" "$T/threads" || fail "the RT thread is not on $2: $(cat "$T/threads")"
	if grep '^other' "$T/threads" | grep -vq " $3\$"; then
		fail "a thread is not on $3: $(cat "$T/threads")"
	fi
}

# flexrig run on the real clock: the RT thread (the main one) and the writer
./flexrig run config/paper.yaml --clock real --quiet --set loop.duration_s=3 \
	--set loop.cpu=$C --set safety.max_consecutive_overruns=0 --out "$T/a" >"$T/a.log" 2>&1 &
pid=$!
wait_until 5 test -e "$T/a/run.csv" || fail "no run.csv after 5 s: $(cat "$T/a.log")"
sleep 0.3
expect_placement $pid "$C" "$OTHERS" 2
grep -q '^other flexrig-log ' "$T/threads" || fail "no writer thread: $(cat "$T/threads")"
wait $pid || fail "flexrig run: $(cat "$T/a.log")"
pid=
jq -e '.end_reason == "completed"' "$T/a/summary.json" >/dev/null || fail "run: $(cat "$T/a.log")"

# without loop.cpu: nothing pinned
./flexrig run config/paper.yaml --clock real --quiet --set loop.duration_s=2 \
	--set safety.max_consecutive_overruns=0 --out "$T/b" >"$T/b.log" 2>&1 &
pid=$!
wait_until 5 test -e "$T/b/run.csv" || fail "no run.csv after 5 s: $(cat "$T/b.log")"
sleep 0.3
expect_placement $pid "$ALL" "$ALL" 2
wait $pid
pid=

# flexrigd, with its notify thread (a stand-in service manager) and an experiment
"$L" "$N" --seconds 30 >"$T/notify.log" 2>&1 &
lpid=$!
wait_until 5 test -e "$N" || fail "notifylisten did not bind $N: $(cat "$T/notify.log")"
NOTIFY_SOCKET=$N ./flexrigd -c config/paper.yaml --socket "$S" --set output.dir="$T/runs" \
	--set loop.cpu=$C --set loop.other_cpus=0 --set safety.max_consecutive_overruns=0 \
	>"$T/daemon.log" 2>&1 &
pid=$!
wait_socket "$T/daemon.log"
expect_exit 0 ./flexrig start config/paper.yaml --socket "$S" --set loop.duration_s=3
sleep 0.5
# main (RT), flexrig-ctl, the notify thread, flexrig-log
expect_placement $pid "$C" 0 4
grep -q '^other flexrig-ctl 0$' "$T/threads" || fail "control thread: $(cat "$T/threads")"
grep -q '^other flexrig-log 0$' "$T/threads" || fail "writer thread: $(cat "$T/threads")"
./flexrig shutdown --socket "$S" >/dev/null 2>&1
wait $pid
pid=

# CPUs the process may not use: 78, a message that names them, no run directory
expect_exit 78 taskset -c 0 ./flexrig run config/paper.yaml --clock real --set loop.cpu=$C \
	--out "$T/c"
expect_out "loop.cpu = $C: this process may not run on CPU $C \\(its CPUs: 0\\)"
[ ! -e "$T/c" ] || fail "a CPU error created the run directory"
expect_exit 78 taskset -c $C ./flexrig run config/paper.yaml --clock real --set loop.cpu=$C \
	--out "$T/c"
expect_out "loop.cpu = $C leaves no CPU for flexrigd's other threads"
expect_exit 78 ./flexrig run config/paper.yaml --clock real --set loop.cpu=$C \
	--set loop.other_cpus=$((n + 7)) --out "$T/c"
expect_out "loop.other_cpus = '$((n + 7))': this process may not run on CPU $((n + 7))"
expect_exit 78 ./flexrig run config/paper.yaml --clock real --set loop.cpu=$C \
	--set loop.other_cpus=$C --out "$T/c"
expect_out "must not contain loop.cpu"
expect_exit 78 taskset -c 0 ./flexrigd -c config/paper.yaml --socket "$T/x.sock" --set loop.cpu=$C
expect_out "loop.cpu = $C: this process may not run on CPU $C"
[ ! -e "$T/c" ] || fail "a CPU error created the run directory"

# the virtual clock has no deadline and pins nothing
expect_exit 0 taskset -c 0 ./flexrig run config/paper.yaml --set loop.cpu=$C --out "$T/d" --quiet
echo "RT thread alone on CPU $C, the others on $OTHERS (or loop.other_cpus); CPU errors are 78"
