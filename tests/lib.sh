# SPDX-License-Identifier: GPL-3.0-or-later
# lib.sh - helpers for the shell tests: sourced, not run.
set -u
T=$(mktemp -d /tmp/flexrig-cli-XXXXXX)
dpid=
# a test with a trap of its own kills $dpid there
trap '[ -z "$dpid" ] || kill $dpid 2>/dev/null; rm -rf "$T"' EXIT
fail() {
	echo "FAIL: $*"
	exit 1
}
# expect_exit CODE CMD...: run CMD, capture stdout+stderr in $T/out
expect_exit() {
	want=$1
	shift
	"$@" >"$T/out" 2>&1
	got=$?
	[ "$got" -eq "$want" ] || {
		cat "$T/out"
		fail "'$*' exited $got, expected $want"
	}
}
# expect_out REGEX: $T/out matches
expect_out() {
	grep -Eq -- "$1" "$T/out" || {
		cat "$T/out"
		fail "output does not match /$1/"
	}
}
# start_daemon [--runs DIR] [--log FILE] CONFIG [ARG...]: flexrigd -c CONFIG
# in service mode on the socket $S, output.dir DIR ($T/runs), then ARGs;
# its stdout and stderr in FILE ($T/daemon.log), its pid in $dpid.  A
# socket left by a daemon killed before is removed first (it would pass
# for this one's); fails with the log unless the socket is there in 5 s.
start_daemon() {
	sd_runs=$T/runs
	sd_log=$T/daemon.log
	while :; do
		case $1 in
		--runs) sd_runs=$2 ;;
		--log) sd_log=$2 ;;
		*) break ;;
		esac
		shift 2
	done
	sd_config=$1
	shift
	rm -f "$S"
	# a start waits for the arm at rest (loop.rest_*): that is
	# service/start-rest.sh's; the other tests stop in mid-move and start
	# again at once, which the sim's coasting hubs would refuse
	./flexrigd -c "$sd_config" --socket "$S" --set output.dir="$sd_runs" \
		--set loop.rest_rate_rad_per_s=1e4 --set loop.rest_deflection_m=10 \
		"$@" >"$sd_log" 2>&1 &
	dpid=$!
	wait_socket "$sd_log"
}
# wait_socket LOG: the socket $S is there within 5 s, else fail with LOG
wait_socket() {
	wait_until 5 test -S "$S" || fail "no socket after 5 s: $1: $(cat "$1")"
}
# wait_until SECONDS CMD...: run CMD (a command or a function of the
# test; its output is not redirected) every 0.1 s until it succeeds
# (return 0), for SECONDS (a whole number) of tries at most (return 1).
# In place of a fixed sleep: it waits no longer than the condition takes.
wait_until() {
	wu_n=$(($1 * 10))
	shift
	while :; do
		"$@" && return 0
		[ "$wu_n" -gt 0 ] || return 1
		wu_n=$((wu_n - 1))
		sleep 0.1
	done
}
# gone PID: no process PID is left (for wait_until)
gone() {
	! kill -0 "$1" 2>/dev/null
}
# daemon_idle: the daemon on $S says it is idle (for wait_until)
daemon_idle() {
	./flexrig status --socket "$S" 2>/dev/null | grep -q '^flexrigd: idle'
}
# stop_daemon: flexrig shutdown (its own exit unchecked), then the
# daemon's exit.  Return: flexrigd's exit status.
stop_daemon() {
	./flexrig shutdown --socket "$S" >/dev/null 2>&1
	wait $dpid
	sd_status=$?
	dpid=
	return $sd_status
}

# Fault injection, SQLite's way (tests/fault/fault-*.sh).  fault_setup
# BUILD: $P the interposer of BUILD (tests/preload/libinterpose.so), else a
# failure; in a sanitizer build (SANITIZE=1) $san=1 and the sanitizers
# exit with codes of their own (ASan 99, LeakSanitizer 98), UBSan with
# stacks; otherwise $san is empty.
fault_setup() {
	P=$1/preload/libinterpose.so
	[ -e "$P" ] || fail "no $P (make check builds it)"
	san=
	if ldd ./flexrig | grep -q libasan; then
		san=1
		export ASAN_OPTIONS=verify_asan_link_order=0:detect_leaks=1:exitcode=99
		# (a leak of libyaml's own on an out-of-memory path: tests/preload/lsan.supp)
		export LSAN_OPTIONS=exitcode=98:suppressions=$(pwd -P)/tests/preload/lsan.supp:print_suppressions=0
		export UBSAN_OPTIONS=print_stacktrace=1
	fi
}
# fault_loop CLASS FROM STEP RUN CHECK: for N = FROM, FROM+STEP, ...,
# RUN (a function of the test) runs flexrig as `faulty ./flexrig ...`,
# which makes flexrig's Nth call of CLASS (alloc, open, read) fail; then,
# if flexrig made an Nth such call, CHECK (another) judges the N: it
# fails the test, returns 0 for the next N or non-zero to end the loop
# (return 1).  The loop ends (return 0) at the first N that broke no
# call.  For both: $fault_n the N, $fault_code RUN's exit status.  The
# interposer counts into $fault_rep ($T/fault.rep unless set: one for
# each loop that runs beside another); $fault_log, if set, is the file
# whose end a failure shows.
fault_loop() {
	fault_class=$1 fault_n=$2 fl_step=$3 fl_run=$4 fl_check=$5
	fault_rep=${fault_rep:-$T/fault.rep}
	while :; do
		: >"$fault_rep"
		"$fl_run"
		fault_code=$?
		fl_hits=
		read -r _ _ _ fl_hits <"$fault_rep"
		[ -n "$fl_hits" ] || fail "$fault_class:$fault_n: no report from the interposer" \
			"(exit $fault_code): $(tail -3 "${fault_log:-/dev/null}")"
		[ "$fl_hits" -eq 0 ] && return 0
		"$fl_check" || return 1
		fault_n=$((fault_n + fl_step))
	done
}
# faulty CMD...: CMD with flexrig's Nth call of CLASS made to fail, as
# fault_loop has set them
faulty() {
	FLEXRIG_FAULT=$fault_class:$fault_n FLEXRIG_FAULT_PROG=flexrig FLEXRIG_FAULT_REPORT=$fault_rep \
		LD_PRELOAD=$P "$@"
}
# plugin_cc OUT.so SRC [CFLAG...]: a control plugin built as a user builds
# one, against the public header alone (docs/controllers.md); fails the
# test if it does not compile
plugin_cc() {
	pc_out=$1 pc_src=$2
	shift 2
	cc -shared -fPIC -O2 -Wall -Wextra -Werror -Iinclude/flexrig "$@" -o "$pc_out" "$pc_src" ||
		fail "cannot build $pc_src into $pc_out"
}
