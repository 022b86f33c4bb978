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
	./flexrigd -c "$sd_config" --socket "$S" --set output.dir="$sd_runs" "$@" >"$sd_log" 2>&1 &
	dpid=$!
	wait_socket "$sd_log"
}
# wait_socket LOG: the socket $S is there within 5 s, else fail with LOG
wait_socket() {
	for sd_i in $(seq 50); do
		[ -S "$S" ] && return 0
		sleep 0.1
	done
	fail "no socket after 5 s: $1: $(cat "$1")"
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
