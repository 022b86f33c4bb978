# lib.sh - helpers for the shell tests: sourced, not run.
set -u
T=$(mktemp -d /tmp/flexrig-cli-XXXXXX)
trap 'rm -rf "$T"' EXIT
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
