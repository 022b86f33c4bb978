# SPDX-License-Identifier: GPL-3.0-or-later
# Durability: flexrigd (service mode, real clock, SCHED_FIFO 80) is killed
# with SIGKILL at 20 random points of an experiment.  Each time run.csv
# must read back (runcsv_load, through `flexrig report`) with whole rows
# only - ticks 0, 1, 2, ... with all 39 fields, at most the very last line
# torn - and must hold every tick up to 5 periods before the last one the
# daemon reported just before the kill: the flush policy of
# daemon/runlog.c (rows reach the file within 20 ms of their tick, plus
# the writer's own scheduling; docs/faults.md).
. tests/lib.sh

S=$T/flexrigd.sock
trap '[ -n "$dpid" ] && kill -9 $dpid 2>/dev/null; rm -rf "$T"' EXIT
worst=0 torn=0
for i in $(seq 20); do
	start_daemon --runs "$T/runs-$i" config/paper.yaml --set loop.priority=80
	expect_exit 0 ./flexrig start config/paper.yaml --socket "$S" --set loop.duration_s=5
	sleep "$(awk -v s="$i" 'BEGIN { srand(s * 7919 + 17); printf "%.3f", 0.1 + rand() * 1.4 }')"
	./flexrig status --socket "$S" >"$T/status" 2>&1
	kill -9 $dpid
	wait $dpid 2>/dev/null
	dpid=
	seen=$(sed -n 's/.*(tick \([0-9]*\) of .*/\1/p' "$T/status")
	[ -n "$seen" ] || fail "run $i: no running status before the kill: $(cat "$T/status")"
	dir=$(ls -d "$T/runs-$i"/*)
	csv=$dir/run.csv
	# whole rows, in order; the last line may be torn only if it has no newline
	last=$(awk -F, '/^#/ { next } !h { h = 1; next } { if (NF != 39 || $1 != n) { print "bad " NR; exit } n++ }
		END { print n - 1 }' "$csv")
	case $last in bad*) [ -n "$(tail -c1 "$csv")" ] && [ "$(grep -vc '^#' "$csv")" -gt 1 ] ||
		fail "run $i: run.csv line ${last#bad } is not a whole row and not the torn end" ;;
	esac
	if [ -n "$(tail -c1 "$csv")" ]; then
		torn=$((torn + 1))
		last=$(($(grep -v '^#' "$csv" | sed '$d' | wc -l) - 2))
	fi
	expect_exit 0 ./flexrig report "$dir" --quiet
	lost=$((seen - last))
	[ $lost -le 5 ] || fail "run $i: the daemon was at tick $seen, run.csv ends at tick $last"
	[ $lost -gt $worst ] && worst=$lost
done
echo "kill -9 x20: every run.csv whole up to its last row ($torn ended in a torn line, dropped);" \
	"at most $worst row(s) behind the last tick reported before the kill"
