#!/bin/sh
# timing.sh - make bench's timing part: wake-up latency of cyclictest
# (rt-tests: what this kernel can do) and of the RT loop of `flexrig run`
# (sim backend, real clock; the supervisor's overrun trip off, so that a
# run always lasts its full length and its overruns are counted), side by side under the same conditions: the
# same period, SCHED_FIFO priority and CPU (taskset), the same number of
# wake-ups, /dev/cpu_dma_latency held at 0 for both (cyclictest holds it
# itself), first on an idle machine and then under a stress-ng CPU and
# memory load.  At 10 ms and at 1 ms.  Prints p50 / p99 / p99.9 / max of
# each and the ratio flexrigd / cyclictest.  A benchmark: it prints, it
# asserts nothing.
#
# Both measure the same thing: the time from the absolute deadline a
# clock_nanosleep(TIMER_ABSTIME) slept to, to the clock_gettime after it.
# cyclictest's samples come from -v -N (every wake-up, in ns), flexrigd's
# from run.csv's latency_ns column (every tick, in ns); both through the
# same nearest-rank percentile below.
#
# Usage: tests/bench/timing.sh [BUILD_DIR]
#   BENCH_SECONDS  length of each of the 8 measurements (default 15)
#   BENCH_CPU      the CPU both are pinned to (default: the last one)
#   BENCH_PERIODS  periods in ms (default "10 1")
#   BENCH_ROUNDS   slices each measurement is taken in, alternating (default 5)
#   BENCH_TMP      where the runs are written (default /tmp)
set -u
S=${BENCH_SECONDS:-15}
CPU=${BENCH_CPU:-$(($(nproc) - 1))}
PERIODS=${BENCH_PERIODS:-10 1}
ROUNDS=${BENCH_ROUNDS:-5}
PRIO=80
T=$(mktemp -d "${BENCH_TMP:-/tmp}/flexrig-timing-XXXXXX")
spid=
trap '[ -n "$spid" ] && kill $spid 2>/dev/null; rm -rf "$T"' EXIT

for tool in cyclictest stress-ng taskset; do
	command -v $tool >/dev/null || {
		echo "bench timing: $tool is not installed (tools/apt-packages.txt)"
		exit 1
	}
done

# pct FILE: "p50 p99 p99.9 max" in us of the ns values in FILE, one a line (nearest rank)
pct() {
	sort -n "$1" | awk '{ v[NR] = $1 }
		function r(p,  k) { k = int(p * NR + 0.999999); if (k < 1) k = 1; if (k > NR) k = NR; return v[k] / 1000 }
		END { if (NR == 0) { print "- - - - 0"; exit }
		      printf "%.1f %.1f %.1f %.1f %d\n", r(0.5), r(0.99), r(0.999), v[NR] / 1000, NR }'
}

# hold /dev/cpu_dma_latency at 0 (no deep C-states) while fd 3 is open, as cyclictest does
if [ -w /dev/cpu_dma_latency ]; then
	exec 3>/dev/cpu_dma_latency
	printf '\000\000\000\000' >&3
	dma="held at 0 us"
else
	dma="not writable: left as it is"
fi

load_start() {
	# every CPU busy with arithmetic, plus 2 workers walking 256 MB each
	stress-ng --cpu "$(nproc)" --vm 2 --vm-bytes 256M --timeout $((4 * S + 30))s \
		>"$T/stress.log" 2>&1 &
	spid=$!
	sleep 2
}
load_stop() {
	kill $spid 2>/dev/null
	wait $spid 2>/dev/null
	spid=
}

# one_pair PERIOD_MS LOAD: cyclictest and flexrig run with the same
# settings, in ROUNDS alternating slices (a shared or virtual machine
# drifts: what both see in the same minute is what is compared)
one_pair() {
	p=$1
	load=$2
	tag=$p-$load
	n=$((S * 1000 / p / ROUNDS))
	: >"$T/cyc-$tag.ns"
	: >"$T/run-$tag.ns"
	over=0 ends=
	for r in $(seq "$ROUNDS"); do
		taskset -c "$CPU" cyclictest -m -p $PRIO -i $((p * 1000)) -l $n -t 1 -a "$CPU" -N -v -q \
			>"$T/cyc.raw" 2>"$T/cyc.err"
		awk -F: 'NF == 3 && $1 + 0 == 0 && $2 ~ /^ *[0-9]+ *$/ { print $3 + 0 }' "$T/cyc.raw" \
			>>"$T/cyc-$tag.ns"
		rm -rf "$T/run"
		taskset -c "$CPU" ./flexrig run config/paper.yaml --clock real --quiet \
			--set loop.priority=$PRIO --set loop.period_ms="$p" \
			--set loop.duration_s="$(awk -v a="$n" -v p="$p" 'BEGIN { print a * p / 1000 }')" \
			--set safety.max_consecutive_overruns=0 \
			--out "$T/run" >"$T/run.log" 2>&1
		awk -F, '/^#/ { next } !c { for (i = 1; i <= NF; i++) if ($i == "latency_ns") c = i; next }
			{ print $c }' "$T/run/run.csv" >>"$T/run-$tag.ns" 2>/dev/null
		over=$((over + $(jq -r '.overruns' "$T/run/summary.json" 2>/dev/null || echo 0)))
		e=$(jq -r '.end_reason' "$T/run/summary.json" 2>/dev/null || echo 'no summary')
		[ "$e" = completed ] || ends="$ends; round $r: $e"
	done
	end=${ends:+not all completed$ends}
	end=${end:-all completed}
	set -- $(pct "$T/cyc-$tag.ns")
	c50=$1 c99=$2 c999=$3 cmax=$4 cn=$5
	set -- $(pct "$T/run-$tag.ns")
	f50=$1 f99=$2 f999=$3 fmax=$4 fn=$5
	printf '  %5s ms %-6s cyclictest %8s %8s %8s %8s %7s\n' "$p" "$load" $c50 $c99 $c999 $cmax "$cn"
	printf '  %5s    %-6s flexrigd   %8s %8s %8s %8s %7s   %s overruns, %s\n' "" "" \
		$f50 $f99 $f999 $fmax "$fn" "$over" "$end"
	awk -v a="$f50 $f99 $f999 $fmax" -v b="$c50 $c99 $c999 $cmax" 'BEGIN {
		split(a, x, " "); split(b, y, " ")
		printf "  %5s    %-6s ratio     ", "", ""
		for (i = 1; i <= 4; i++) printf " %8s", (y[i] > 0 ? sprintf("%.2f", x[i] / y[i]) : "-")
		printf "\n" }'
}

echo "bench timing: wake-up latency (us), SCHED_FIFO $PRIO, CPU $CPU of $(nproc)," \
	"$S s each in $ROUNDS alternating slices; cpu_dma_latency $dma; run.csv on" \
	"$(df --output=fstype "$T" | tail -1); kernel $(uname -r)"
echo "  load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
printf '  %-16s %-10s %8s %8s %8s %8s %7s\n' period load p50 p99 p99.9 max samples
for p in $PERIODS; do
	one_pair "$p" idle
	load_start
	one_pair "$p" loaded
	load_stop
done
