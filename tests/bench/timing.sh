#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# timing.sh - make bench's timing part: wake-up latency of cyclictest
# (rt-tests: what this kernel can do) and of the RT loop of `flexrig run`
# (sim backend, real clock; the supervisor's overrun trip off, so that a
# run always lasts its full length and its overruns are counted), placed
# the same way: the measuring thread alone on one CPU (cyclictest -a,
# flexrigd's loop.cpu), every other thread on the other CPUs (cyclictest
# --mainaffinity, flexrigd's writer and progress threads off loop.cpu by
# itself), the same period, SCHED_FIFO priority and number of wake-ups,
# /dev/cpu_dma_latency held at 0 for both (cyclictest holds it itself);
# first on an idle machine and then under a stress-ng CPU and memory load;
# at 10 ms and at 1 ms.  A benchmark: it prints, it asserts nothing.
#
# Each condition is measured in rounds (5 idle, 3 loaded), one cyclictest slice
# then one flexrigd slice each, so that both see the same minute of a
# shared host.  Every round prints both sides' p50 / p99 / p99.9 / max and
# the ratios flexrigd / cyclictest; the condition's line gives the median
# ratio over the rounds with its spread (min-max), which is what the
# targets are stated on (p99 <= 1.2, p99.9 <= 2), and the pooled samples.
#
# Both measure the same thing: the time from the absolute deadline a
# clock_nanosleep(TIMER_ABSTIME) slept to, to the clock_gettime after it.
# cyclictest's samples come from -v -N (every wake-up, in ns), flexrigd's
# from run.csv's latency_ns column; both through the same nearest-rank
# percentile below.  After a stall longer than a period cyclictest skips
# the periods it missed (its next deadline is the first one still ahead),
# while flexrigd runs the missed ticks at once, without sleeping, and
# counts them as overruns: those ticks, whose predecessor ended past their
# deadline (latency_ns + compute_ns of the tick before >= the period),
# measure no wake-up and are left out of flexrigd's samples, as the
# skipped periods are out of cyclictest's ("over" counts them).
#
# Usage: tests/bench/timing.sh [BUILD_DIR]
#   BENCH_SECONDS  length of each slice (default: 10 s, and at least 3000
#                  wake-ups, 30 s at 10 ms, so that p99.9 is the third
#                  worst of a slice and not its maximum: one host stall
#                  would decide a p99.9 of 1000 samples)
#   BENCH_ROUNDS   rounds of an idle condition (default 5)
#   BENCH_ROUNDS_LOADED  rounds under load (default 3)
#   BENCH_CPU      the measured CPU (default: the last one)
#   BENCH_PERIODS  periods in ms (default "10 1")
#   BENCH_LOADS    conditions (default "idle loaded")
#   BENCH_TMP      where the runs are written (default /tmp)
#   BENCH_PLACEMENT  shared: the placement before loop.cpu, for comparison:
#                  each whole process (every thread) on the one CPU (taskset)
set -u
S_SET=${BENCH_SECONDS:-}
ROUNDS_IDLE=${BENCH_ROUNDS:-5}
ROUNDS_LOADED=${BENCH_ROUNDS_LOADED:-3}
NCPU=$(nproc)
CPU=${BENCH_CPU:-$((NCPU - 1))}
PERIODS=${BENCH_PERIODS:-10 1}
LOADS=${BENCH_LOADS:-idle loaded}
PRIO=80
PLACEMENT=${BENCH_PLACEMENT:-alone}
T=$(mktemp -d "${BENCH_TMP:-/tmp}/flexrig-timing-XXXXXX")
spid=
trap '[ -n "$spid" ] && kill $spid 2>/dev/null; rm -rf "$T"' EXIT

for tool in cyclictest stress-ng jq; do
	command -v $tool >/dev/null || {
		echo "bench timing: $tool is not installed (tools/apt-packages.txt)"
		exit 1
	}
done
if [ "$NCPU" -lt 2 ]; then
	echo "bench timing: one CPU only: no CPU to keep the other threads on; skipped"
	exit 0
fi
# every CPU but the measured one, as a list for --mainaffinity
OTHERS=$(awk -v n="$NCPU" -v c="$CPU" 'BEGIN { for (i = 0; i < n; i++) if (i != c) printf "%s%d", (s++ ? "," : ""), i }')

# pct FILE: "p50 p99 p99.9 max n" in us of the ns values in FILE, one a line (nearest rank)
pct() {
	sort -n "$1" | awk '{ v[NR] = $1 }
		function r(p,  k) { k = int(p * NR + 0.999999); if (k < 1) k = 1; if (k > NR) k = NR; return v[k] / 1000 }
		END { if (NR == 0) { print "0 0 0 0 0"; exit }
		      printf "%.1f %.1f %.1f %.1f %d\n", r(0.5), r(0.99), r(0.999), v[NR] / 1000, NR }'
}
# ratio A B: A / B to two decimals, "-" if B is 0
ratio() { awk -v a="$1" -v b="$2" 'BEGIN { if (b > 0) printf "%.2f", a / b; else printf "-" }'; }
# spread FILE: "median (min-max)" of the numbers in FILE
spread() {
	sort -g "$1" | awk '{ v[NR] = $1 } END { if (!NR) { print "-"; exit }
		m = NR % 2 ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2
		printf "%.2f (%.2f-%.2f)", m, v[1], v[NR] }'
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
	stress-ng --cpu "$NCPU" --vm 2 --vm-bytes 256M --timeout $((2 * ROUNDS * S + 120))s \
		>"$T/stress.log" 2>&1 &
	spid=$!
	sleep 2
}
load_stop() {
	kill $spid 2>/dev/null
	wait $spid 2>/dev/null
	spid=
}

# slice PERIOD_MS: its length in s, BENCH_SECONDS or 10 s and 3000 wake-ups at least
slice() { [ -n "$S_SET" ] && echo "$S_SET" || awk -v p="$1" 'BEGIN { s = 3 * p; print (s > 10 ? s : 10) }'; }

# one_condition PERIOD_MS LOAD: ROUNDS rounds of a cyclictest slice then a flexrigd slice
one_condition() {
	p=$1
	load=$2
	tag=$p-$load
	n=$((S * 1000 / p))
	dur=$(awk -v a="$n" -v p="$p" 'BEGIN { print a * p / 1000 }')
	: >"$T/cyc-$tag.ns"
	: >"$T/run-$tag.ns"
	: >"$T/r99"
	: >"$T/r999"
	over=0 ends=
	for r in $(seq "$ROUNDS"); do
		if [ "$PLACEMENT" = shared ]; then
			taskset -c "$CPU" cyclictest -m -p $PRIO -i $((p * 1000)) -l $n -t 1 -a "$CPU" \
				-N -v -q >"$T/cyc.raw" 2>"$T/cyc.err"
			pin="taskset -c $CPU" cpuset=
		else
			cyclictest -m -p $PRIO -i $((p * 1000)) -l $n -t 1 -a "$CPU" \
				--mainaffinity="$OTHERS" -N -v -q >"$T/cyc.raw" 2>"$T/cyc.err"
			pin= cpuset="--set loop.cpu=$CPU"
		fi
		awk -F: 'NF == 3 && $1 + 0 == 0 && $2 ~ /^ *[0-9]+ *$/ { print $3 + 0 }' "$T/cyc.raw" \
			>"$T/cyc.ns"
		rm -rf "$T/run"
		$pin ./flexrig run config/paper.yaml --clock real --quiet $cpuset \
			--set loop.priority=$PRIO --set loop.period_ms="$p" \
			--set loop.duration_s="$dur" --set safety.max_consecutive_overruns=0 \
			--out "$T/run" >"$T/run.log" 2>&1
		# the ticks that slept: the one before ended before their deadline
		awk -F, -v P=$((p * 1000000)) '/^#/ { next }
			!c { for (i = 1; i <= NF; i++) { if ($i == "latency_ns") c = i; if ($i == "compute_ns") w = i }; next }
			{ if (n++ == 0 || prev < P) print $c; prev = $c + $w }' "$T/run/run.csv" >"$T/run.ns" 2>/dev/null
		o=$(jq -r '.overruns' "$T/run/summary.json" 2>/dev/null || echo 0)
		over=$((over + o))
		e=$(jq -r '.end_reason' "$T/run/summary.json" 2>/dev/null || echo "no summary: $(head -c 200 "$T/run.log")")
		[ "$e" = completed ] || ends="$ends; round $r: $e"
		cat "$T/cyc.ns" >>"$T/cyc-$tag.ns"
		cat "$T/run.ns" >>"$T/run-$tag.ns"
		set -- $(pct "$T/cyc.ns")
		c50=$1 c99=$2 c999=$3 cmax=$4
		set -- $(pct "$T/run.ns")
		f50=$1 f99=$2 f999=$3 fmax=$4
		q99=$(ratio "$f99" "$c99")
		q999=$(ratio "$f999" "$c999")
		echo "$q99" >>"$T/r99"
		echo "$q999" >>"$T/r999"
		printf '  %5s ms %-6s %5s %8s %8s %8s %8s | %8s %8s %8s %8s %5s | %6s %6s\n' \
			"$p" "$load" "$r" $c50 $c99 $c999 $cmax $f50 $f99 $f999 $fmax "$o" "$q99" "$q999"
	done
	end=${ends:+not all completed$ends}
	end=${end:-all completed}
	set -- $(pct "$T/cyc-$tag.ns")
	c50=$1 c99=$2 c999=$3 cmax=$4 cn=$5
	set -- $(pct "$T/run-$tag.ns")
	f50=$1 f99=$2 f999=$3 fmax=$4 fn=$5
	printf '  %5s ms %-6s %5s %8s %8s %8s %8s | %8s %8s %8s %8s %5s | %6s %6s   (%s and %s samples)\n' \
		"$p" "$load" pool $c50 $c99 $c999 $cmax $f50 $f99 $f999 $fmax "$over" \
		"$(ratio "$f99" "$c99")" "$(ratio "$f999" "$c999")" "$cn" "$fn"
	echo "  $p ms $load: median ratio over $ROUNDS rounds (min-max): p99 $(spread "$T/r99")," \
		"p99.9 $(spread "$T/r999"); flexrigd $end"
}

if [ "$PLACEMENT" = shared ]; then
	where="every thread on CPU $CPU of $NCPU (taskset: the placement before loop.cpu)"
else
	where="measured thread alone on CPU $CPU of $NCPU (the others on $OTHERS)"
fi
echo "bench timing: wake-up latency (us), SCHED_FIFO $PRIO, $where," \
	"$ROUNDS_IDLE rounds idle and $ROUNDS_LOADED loaded," \
	"slices of $([ -n "$S_SET" ] && echo "$S_SET s" || echo "10 s or 3000 wake-ups, the longer");" \
	"cpu_dma_latency $dma;" \
	"run.csv on $(df --output=fstype "$T" | tail -1); kernel $(uname -r)"
echo "  load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
printf '  %8s %-6s %5s %8s %8s %8s %8s | %8s %8s %8s %8s %5s | %6s %6s\n' period load round \
	'cyc p50' p99 p99.9 max 'flx p50' p99 p99.9 max over 'r p99' 'r p999'
for p in $PERIODS; do
	S=$(slice "$p")
	for load in $LOADS; do
		ROUNDS=$ROUNDS_IDLE
		[ "$load" = loaded ] && ROUNDS=$ROUNDS_LOADED
		[ "$load" = loaded ] && load_start
		one_condition "$p" "$load"
		[ "$load" = loaded ] && load_stop
	done
done
