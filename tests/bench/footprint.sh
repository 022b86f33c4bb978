#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# footprint.sh - make bench's footprint part: peak RSS (VmHWM) and CPU use
# of flexrigd in service mode, idle and running an experiment at 100 Hz,
# on the default sim rig, on a lighter sim (one plant mode per link) and
# on the replay backend (a recording: no plant to integrate at all).  CPU
# is utime + stime of the whole process (every thread) over the window,
# as a share of one core.  A benchmark: it prints, it asserts nothing.
# Usage: tests/bench/footprint.sh [BUILD_DIR]
#   BENCH_FOOTPRINT_SECONDS  each measuring window (default 20)
set -u
W=${BENCH_FOOTPRINT_SECONDS:-20}
T=$(mktemp -d /tmp/flexrig-footprint-XXXXXX)
dpid=
trap '[ -n "$dpid" ] && kill $dpid 2>/dev/null; rm -rf "$T"' EXIT
HZ=$(getconf CLK_TCK)

jiffies() { awk '{ print $14 + $15 }' "/proc/$1/stat"; }
kb() { awk -v k="$2" '$1 == k":" { print $2 }' "/proc/$1/status"; }
cpu_over() { # PID SECONDS -> percent of one core
	a=$(jiffies "$1")
	sleep "$2"
	b=$(jiffies "$1")
	awk -v a="$a" -v b="$b" -v hz="$HZ" -v s="$2" 'BEGIN { printf "%.2f", 100 * (b - a) / hz / s }'
}

# a recording for the replay backend: the paper run, long enough for the window
./flexrig run config/paper.yaml --out "$T/rec" --quiet --set loop.duration_s=$((W + 15)) ||
	{ echo "bench footprint: cannot record a run"; exit 1; }

one() { # LABEL --set... : one daemon, idle then running
	label=$1
	shift
	S=$T/s.sock
	./flexrigd -c config/paper.yaml --socket "$S" --set output.dir="$T/runs" \
		--set loop.priority=80 "$@" >"$T/daemon.log" 2>&1 &
	dpid=$!
	for i in $(seq 50); do [ -S "$S" ] && break; sleep 0.1; done
	sleep 1
	idle_cpu=$(cpu_over $dpid "$W")
	idle_rss=$(kb $dpid VmHWM)
	./flexrig start config/paper.yaml --socket "$S" --set loop.duration_s=$((W + 10)) "$@" \
		>"$T/start.log" 2>&1 || { echo "bench footprint: start: $(cat "$T/start.log")"; }
	sleep 2
	run_cpu=$(cpu_over $dpid "$W")
	run_rss=$(kb $dpid VmHWM)
	./flexrig shutdown --socket "$S" >/dev/null 2>&1
	wait $dpid
	dpid=
	awk -v l="$label" -v ic="$idle_cpu" -v ir="$idle_rss" -v rc="$run_cpu" -v rr="$run_rss" \
		'BEGIN { printf "  %-34s idle %5.2f %% CPU, peak RSS %5.2f MiB;" \
		" running %5.2f %% CPU, peak RSS %5.2f MiB\n",
		l, ic, ir / 1024, rc, rr / 1024 }'
}

echo "bench footprint: flexrigd service mode, 10 ms period, SCHED_FIFO 80, ${W} s windows;" \
	"load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
one "sim (4 plant modes/link, default)"
one "sim (1 plant mode/link)" --set backend.sim.modes_per_link=1
one "replay (no plant)" --set backend.type=replay --set backend.replay.file="$T/rec/run.csv"
