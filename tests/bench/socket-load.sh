#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# socket-load.sh - the loop's wake-up latency p99 of a 3 s experiment in
# service mode (SCHED_FIFO 80, real clock), once with the socket quiet and
# once under load (16 subscribers, 10,000 bad lines, a client that never
# reads), side by side.  A benchmark: it prints, it asserts nothing.
set -u
B=${1:-build}
T=$(mktemp -d /tmp/flexrig-bench-XXXXXX)
S=$T/s.sock
./flexrigd -c config/paper.yaml --socket "$S" --set output.dir="$T/runs" \
	--set loop.priority=80 >"$T/log" 2>&1 &
pid=$!
trap 'kill $pid 2>/dev/null; rm -rf "$T"' EXIT
for i in $(seq 50); do [ -S "$S" ] && break; sleep 0.1; done
p99() {
	jq -r '"\(.loop.latency_ns.p99 / 1000) us p99, \(.loop.latency_ns.max / 1000) us max, \(.overruns) overruns"' \
		"$(ls -d "$T"/runs/* | sort | tail -1)/summary.json"
}
./flexrig start config/paper.yaml --socket "$S" --set loop.duration_s=3 --wait >/dev/null
quiet=$(p99)
./flexrig start config/paper.yaml --socket "$S" --set loop.duration_s=3 >/dev/null
"$B"/tools/ctlload "$S" --subscribers 16 --malformed 10000 --seconds 2.5 >"$T/load" 2>&1
while ./flexrig status --socket "$S" | grep -q '^flexrigd: running'; do sleep 0.1; done
loaded=$(p99)
echo "bench loop latency, socket quiet:  $quiet"
echo "bench loop latency, socket loaded: $loaded ($(cat "$T/load"))"
./flexrig shutdown --socket "$S" >/dev/null
