# SPDX-License-Identifier: GPL-3.0-or-later
# Out of memory in `flexrig report`, SQLite's way: a whole run of the paper
# preset reported with its Nth allocation made to fail (tests/preload/
# libinterpose.so), for N = 1, 2, ... until no call is left to break.
# Every N: no crash, and either exit 0 with report.html and metrics.json
# byte for byte what they are without the failure, or exit 1 with one line
# saying "out of memory" (or strerror's "Cannot allocate memory") and
# neither file written: none where there were none (odd N), the previous
# ones untouched, the same files (inode) with the same bytes (even N).
# Nothing on stdout (--quiet), no temporary file left.  gnuplot is a
# stand-in that writes every figure as a small SVG (the real one takes
# half a second a run); the page embeds them as it embeds gnuplot's.
# FLEXRIG_FAULT_JOBS (default 2) reports run side by side;
# FLEXRIG_FAULT_FROM=N starts at N; FLEXRIG_FAULT_STEP=S breaks every Sth
# allocation only (default 1; 4 under SANITIZE=1, whose reports are
# several times slower).  The loop runs shell builtins only,
# but for flexrig itself and a cmp of the files it wrote.  Under
# SANITIZE=1 a sanitizer's report is a line too many on stderr, and its
# exit code none of 0 and 1: LeakSanitizer checks every N's unwind.
. tests/lib.sh

fault_setup "$1"
if [ -n "$san" ]; then
	export UBSAN_OPTIONS="$UBSAN_OPTIONS:halt_on_error=1:exitcode=97"
	step=${FLEXRIG_FAULT_STEP:-4}
fi
jobs=${FLEXRIG_FAULT_JOBS:-2} from=${FLEXRIG_FAULT_FROM:-1} step=${step:-${FLEXRIG_FAULT_STEP:-1}}

mkdir -p "$T/bin"
cat >"$T/bin/gnuplot" <<'EOF'
#!/usr/bin/awk -f
BEGIN { FS = "'" }
/^set output / { print "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"8\" height=\"8\"/>" > $2; close($2) }
EOF
chmod +x "$T/bin/gnuplot"
PATH=$T/bin:$PATH
export PATH

./flexrig run config/paper.yaml --out "$T/run" --quiet >"$T/out" 2>&1 || fail "run: $(cat "$T/out")"

# one N of worker $W: flexrig report of $W/new (odd N) or $W/old (even N)
run_report() {
	if [ $((fault_n % 2)) -eq 1 ]; then d=$W/new; else d=$W/old; fi
	ref=$d.ref
	faulty ./flexrig report "$d" --quiet >"$W/stdout" 2>"$W/stderr"
}
check_report() {
	n=$fault_n code=$fault_code
	[ ! -s "$W/stdout" ] || fail "alloc:$n: exit $code, stdout: $(cat "$W/stdout")"
	for f in "$d"/*.tmp; do
		[ -e "$f" ] && fail "alloc:$n: exit $code, and $f left"
	done
	case $code in
	0)
		[ ! -s "$W/stderr" ] || fail "alloc:$n: exit 0, but: $(cat "$W/stderr")"
		cmp -s "$d/report.html" "$ref.html" ||
			fail "alloc:$n: exit 0 with a report.html that is not the normal one"
		cmp -s "$d/metrics.json" "$ref.json" ||
			fail "alloc:$n: exit 0 with a metrics.json that is not the normal one"
		if [ "$d" = "$W/new" ]; then
			rm "$d/report.html" "$d/metrics.json"
		else # the same bytes in new files: those are the previous ones now
			rm "$W/old.html" "$W/old.json"
			ln "$d/report.html" "$W/old.html"
			ln "$d/metrics.json" "$W/old.json"
		fi
		clean=$((clean + 1))
		;;
	1)
		msg='' more=
		{
			read -r msg
			read -r more
		} <"$W/stderr"
		[ -z "$more" ] || fail "alloc:$n: exit 1, more than one line: $(cat "$W/stderr")"
		case $msg in
		"flexrig: out of memory" | "flexrig: "*": out of memory" | \
			"flexrig: "*": out of memory while parsing" | \
			"flexrig: "*": Cannot allocate memory") ;;
		*) fail "alloc:$n: exit 1, not out of memory: $(cat "$W/stderr")" ;;
		esac
		if [ "$d" = "$W/new" ]; then
			[ -e "$d/report.html" ] && fail "alloc:$n: $msg, and report.html written"
			[ -e "$d/metrics.json" ] && fail "alloc:$n: $msg, and metrics.json written"
		else # the same files (flexrig never rewrites one in place: the same bytes)
			# shellcheck disable=SC3013 # -ef: dash's test and bash's have it
			[ "$d/report.html" -ef "$W/old.html" ] && [ "$d/metrics.json" -ef "$W/old.json" ] ||
				fail "alloc:$n: $msg, and the previous report.html or metrics.json replaced"
		fi
		failed=$((failed + 1))
		;;
	*) fail "alloc:$n: exit $code: $(tail -5 "$W/stderr")" ;;
	esac
	[ ! -e "$T/stop" ] # a worker that failed stops the others
}

# worker W: N = FROM+W, FROM+W+jobs, ... in copies of the run of its own:
# $W/new never has a report before flexrig's (odd N), $W/old always has
# the normal one (even N), also hard-linked as $W/old.html and old.json
worker() {
	W=$T/w$1
	mkdir -p "$W"
	for d in new old; do
		cp -r "$T/run" "$W/$d"
		./flexrig report "$W/$d" --quiet >"$W/out" 2>&1 && [ ! -s "$W/out" ] ||
			fail "report: $(cat "$W/out")"
	done
	mv "$W/new/report.html" "$W/new.ref.html" # the page names its directory
	mv "$W/new/metrics.json" "$W/new.ref.json"
	cp "$W/old/report.html" "$W/old.ref.html"
	cp "$W/old/metrics.json" "$W/old.ref.json"
	ln "$W/old/report.html" "$W/old.html"
	ln "$W/old/metrics.json" "$W/old.json"
	clean=0 failed=0 fault_rep=$W/rep fault_log=$W/stderr
	fault_loop alloc $((from + $1 * step)) $((jobs * step)) run_report check_report
	n=$fault_n
	cmp -s "$W/old/report.html" "$W/old.ref.html" && cmp -s "$W/old/metrics.json" "$W/old.ref.json" ||
		fail "the previous report.html or metrics.json changed"
	[ -e "$T/stop" ] || echo "$n $clean $failed" >"$W/done"
}

t0=$(date +%s)
w=0 pids=
while [ $w -lt "$jobs" ]; do
	( (worker $w) || touch "$T/stop") >"$T/w$w.log" 2>&1 &
	pids="$pids $!"
	w=$((w + 1))
done
for p in $pids; do
	wait "$p"
done
w=0 calls=0 clean=0 failed=0 ok=1
while [ $w -lt "$jobs" ]; do
	[ -s "$T/w$w.log" ] && cat "$T/w$w.log"
	if [ -e "$T/w$w/done" ]; then
		read -r n c f <"$T/w$w/done"
		[ $((n - 1)) -gt "$calls" ] && calls=$((n - 1))
		clean=$((clean + c)) failed=$((failed + f))
	else
		ok=0
	fi
	w=$((w + 1))
done
[ $ok -eq 1 ] || fail "a worker failed"
# the last N with a hit is at most jobs * step below the first without
[ $((clean + failed)) -ge $(((calls - from + 1) / step - jobs)) ] ||
	fail "$((clean + failed)) of about $(((calls - from + 1) / step)) N checked"
[ "$failed" -gt 0 ] && [ "$calls" -gt 1000 ] || fail "$calls calls, $failed failures: not the report's"
[ "$step" -eq 1 ] && which=allocations || which="allocations (every ${step}th)"
echo "fault-report: $((clean + failed)) $which broken one at a time: $failed clean failures" \
	"(out of memory, nothing written), $clean worked around (the same page and metrics.json);" \
	"$(($(date +%s) - t0)) s"
