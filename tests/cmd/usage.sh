# SPDX-License-Identifier: GPL-3.0-or-later
# Every flexrig command with options answers a wrong command line the
# same way (config/cmdline.c): -h and --help print its usage on stdout and
# exit 0; an unknown option, an option without its argument, an operand
# too many or one missing print getopt's complaint (if any) and the same
# usage on stderr and exit 64, touching nothing (no daemon is dialled).
. tests/lib.sh

# run NAME ARGS...: flexrig ARGS with stdout in $T/NAME.out, stderr in $T/NAME.err; $rc its exit
run() {
	name=$1
	shift
	FLEXRIG_SOCKET=$T/none.sock ./flexrig "$@" >"$T/$name.out" 2>"$T/$name.err" </dev/null
	rc=$?
}
# bad_usage RUN PROG HELP WHAT ARGS...: RUN (run or drun) of PROG ARGS exits 64,
# nothing on stdout, and stderr ends with the usage -h printed into $T/HELP.out
bad_usage() {
	runner=$1 prog=$2 help=$T/$3.out what=$4
	shift 4
	$runner bad "$@"
	[ "$rc" -eq 64 ] || fail "$prog $* ($what) exited $rc, expected 64: $(cat "$T/bad.err")"
	[ ! -s "$T/bad.out" ] || fail "$prog $* ($what) wrote to stdout: $(cat "$T/bad.out")"
	tail -n "$(wc -l <"$help")" "$T/bad.err" | cmp -s - "$help" ||
		fail "$prog $* ($what): not -h's usage: $(cat "$T/bad.err")"
}
# usage_error WHAT CMD ARGS...: flexrig CMD ARGS, as bad_usage
usage_error() {
	what=$1
	shift
	bad_usage run flexrig help "$what" "$@"
}

# CMD OPTION-WITHOUT-ITS-ARGUMENT (or with one it does not take) OPERANDS-ONE-TOO-MANY
count=0
while read -r c needs extra; do
	count=$((count + 1))
	run help "$c" -h
	[ "$rc" -eq 0 ] || fail "flexrig $c -h exited $rc: $(cat "$T/help.err")"
	[ ! -s "$T/help.err" ] || fail "flexrig $c -h wrote to stderr: $(cat "$T/help.err")"
	head -1 "$T/help.out" | grep -q "^usage: flexrig $c" || fail "flexrig $c -h: $(cat "$T/help.out")"
	run long "$c" --help
	[ "$rc" -eq 0 ] && cmp -s "$T/help.out" "$T/long.out" || fail "flexrig $c --help differs from -h"

	usage_error "unknown option" "$c" --bogus
	[ "$(head -1 "$T/bad.err")" = "$c: unrecognized option '--bogus'" ] ||
		fail "flexrig $c --bogus: $(head -1 "$T/bad.err")"
	usage_error "unknown short option" "$c" -Z
	usage_error "no argument" "$c" "$needs"
	grep -Eq "^$c: option .*(requires|doesn't allow) an argument" "$T/bad.err" ||
		fail "flexrig $c $needs: $(cat "$T/bad.err")"
	# shellcheck disable=SC2086 # $extra is the operands, split
	usage_error "an operand too many" "$c" $extra
	[ "$(wc -l <"$T/bad.err")" -eq "$(wc -l <"$T/help.out")" ] ||
		fail "flexrig $c $extra: more than the usage: $(cat "$T/bad.err")"
	# an error ends the options: a later -h is not reached
	usage_error "unknown option, then -h" "$c" --bogus -h
done <<'EOF'
run --out a b
status --socket x
reset --socket x
shutdown --socket x
stop --socket x
tail --decimation x
start --out a b
modes --json=x a b
report --baseline a b
export --out a b
sweep --payload a b
fit --params a b
safe --set a b
can-rig --fault a b
EOF

# commands that need an operand: without it, the usage (export says what is missing first)
for c in run start modes report sweep fit can-rig; do
	run help "$c" -h
	usage_error "no operand" "$c"
	[ "$(wc -l <"$T/bad.err")" -eq "$(wc -l <"$T/help.out")" ] ||
		fail "flexrig $c: more than the usage: $(cat "$T/bad.err")"
done
run help export -h
usage_error "no operand" export
[ "$(head -1 "$T/bad.err")" = "flexrig export: which run? give its directory (RUNDIR)" ] ||
	fail "flexrig export: $(head -1 "$T/bad.err")"
# a command's own checks after the options end the same way
run help fit -h
usage_error "no --params" fit "$T/run"
[ "$(head -1 "$T/bad.err")" = "flexrig: fit: --params is required" ] || fail "flexrig fit: $(cat "$T/bad.err")"
run help sweep -h
usage_error "no axis" sweep config/paper.yaml
[ "$(wc -l <"$T/bad.err")" -eq "$(wc -l <"$T/help.out")" ] || fail "flexrig sweep: $(cat "$T/bad.err")"
# flexrigd, both modes, through the same loop: ARGS... after ./flexrigd
drun() {
	name=$1
	shift
	./flexrigd "$@" >"$T/$name.out" 2>"$T/$name.err" </dev/null
	rc=$?
}
# dusage_error WHAT ARGS...: ./flexrigd ARGS, as bad_usage
dusage_error() {
	what=$1
	shift
	bad_usage drun flexrigd dhelp "$what" "$@"
}
for mode in service once; do
	pre=
	[ $mode = once ] && pre=--once
	# shellcheck disable=SC2086 # $pre is no word or one
	{
		drun dhelp $pre -h
		[ "$rc" -eq 0 ] && [ ! -s "$T/dhelp.err" ] || fail "flexrigd $pre -h: exit $rc: $(cat "$T/dhelp.err")"
		head -1 "$T/dhelp.out" | grep -q '^usage: flexrigd ' || fail "flexrigd $pre -h: $(cat "$T/dhelp.out")"
		drun dlong $pre --help
		[ "$rc" -eq 0 ] && cmp -s "$T/dhelp.out" "$T/dlong.out" || fail "flexrigd $pre --help differs from -h"
		dusage_error "unknown option" $pre --bogus
		dusage_error "unknown short option" $pre -Z
		dusage_error "unknown option, then -h" $pre --bogus -h
		dusage_error "no operand" $pre
	}
	[ "$(wc -l <"$T/bad.err")" -eq "$(wc -l <"$T/dhelp.out")" ] ||
		fail "flexrigd $pre: more than the usage: $(cat "$T/bad.err")"
done
drun dhelp -h
dusage_error "no argument" -c
grep -q "^./flexrigd: option requires an argument -- 'c'" "$T/bad.err" || fail "flexrigd -c: $(cat "$T/bad.err")"
dusage_error "an operand" -c config/paper.yaml extra
dusage_error "no -c" --socket "$T/x.sock"
# --version is a mode of its own: with anything else it is an unknown option
dusage_error "--version and more" --version -h
drun bad -c config/paper.yaml --set bad
[ "$rc" -eq 64 ] && [ "$(cat "$T/bad.err")" = "flexrigd: --set wants KEY=VALUE, got 'bad'" ] ||
	fail "flexrigd --set bad: exit $rc: $(cat "$T/bad.err")"
drun ver --version
[ "$rc" -eq 0 ] && grep -q '^flexrigd [0-9]' "$T/ver.out" || fail "flexrigd --version: exit $rc: $(cat "$T/ver.out")"
drun dhelp --once -h
dusage_error "no argument" --once --out
grep -q "^--once: option '--out' requires an argument" "$T/bad.err" || fail "flexrigd --once --out: $(cat "$T/bad.err")"
dusage_error "an operand too many" --once a b
dusage_error "an empty --out" --once config/paper.yaml --out ''
[ "$(head -1 "$T/bad.err")" = "flexrigd: --out needs a directory, got ''" ] ||
	fail "flexrigd --once --out '': $(cat "$T/bad.err")"
echo "usage: $count commands and flexrigd answer -h, bad options and operands with their usage"
exit 0
