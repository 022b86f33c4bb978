#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# Which control plugins flexrigd loads for a client (docs/controllers.md,
# "Trust"): only from the directories of its own config's
# daemon.plugin_dirs, each of them, the file and every directory above
# them owned by root and not writable by group or others.  Through the
# socket, a plugin named by its bare name there runs; one outside them
# (by path, through .., through a symlink out of them), one that is
# group-writable, one in a world-writable directory, and one the
# client's own file claims is trusted (its daemon.plugin_dirs) are each
# refused with exit 78 and the reason, and the daemon carries on; the
# daemon resolves no path of the client's to decide (a 0600 plugin there
# is the lab's own, loaded for any member of daemon.group).  A
# plugin that crashes takes flexrigd down with SIGSEGV, for the service
# manager's ExecStopPost=flexrig safe (docs/safety.md), which then runs.
. tests/lib.sh

[ "$(id -u)" -eq 0 ] || fail "needs root (the trusted directory is root's)"
X=$1/examples/controllers
D=$(cd "$1" && pwd -P)/plugin-trust.$$ # as the daemon resolves it
G=frp$$g
U=frp$$u
groupadd "$G" || fail "groupadd $G"
useradd -M -N -g nogroup -G "$G" -s /usr/sbin/nologin "$U" || fail "useradd $U"
trap '[ -z "$dpid" ] || kill $dpid 2>/dev/null; userdel "$U"; groupdel "$G"; rm -rf "$T" "$D"' EXIT
mkdir -m 755 "$D" "$D/open" || fail "mkdir $D"
chmod 777 "$D/open"
cp "$X/pd_strain.so" "$D/pd.so"
cp "$X/pd_strain.so" "$D/groupw.so"
chmod 664 "$D/groupw.so"
cp "$X/pd_strain.so" "$D/open/pd.so"
plugin_cc "$D/crash.so" tests/plugins/misbehave.c
cp "$X/pd_strain.so" "$T/pd.so"
ln -s "$T/pd.so" "$D/link.so"
chmod 755 "$T"
cp config/paper-pid.yaml "$T/pid.yaml" && chmod 644 "$T/pid.yaml"

S=$T/flexrigd.sock
start_daemon config/paper-pid.yaml --set daemon.plugin_dirs="$D:$D/open" --set daemon.group="$G" \
	--set safety.max_consecutive_overruns=0
# start PATH [ARG...]: the paper PID with the plugin PATH, 0.4 s
start() {
	st_path=$1
	shift
	./flexrig start config/paper-pid.yaml --socket "$S" --set loop.duration_s=0.4 \
		--set control.type=plugin --set control.plugin.path="$st_path" "$@" >"$T/out" 2>&1
}

# inside: by bare name, and by its absolute path
start pd.so --wait || fail "pd.so by name: $(cat "$T/out")"
expect_out 'paper-pid: completed, 200 ticks'
start "$D/pd.so" --wait || fail "$D/pd.so: $(cat "$T/out")"
expect_out 'paper-pid: completed, 200 ticks'
# refused REGEX PATH [ARG...]: exit 78 with REGEX, and the daemon is idle
refused() {
	rf_re=$1
	shift
	start "$@"
	rf_code=$?
	[ $rf_code -eq 78 ] || fail "start $*: exit $rf_code, expected 78: $(cat "$T/out")"
	expect_out "$rf_re"
	daemon_idle || fail "start $*: the daemon is not idle after the refusal"
}
refused "plugin $T/pd.so: $T/pd.so: outside daemon.plugin_dirs \\($D:$D/open\\): a client's experiment may load a plugin only from those" "$T/pd.so"
refused "a client's plugin is named by an absolute path without \\. or \\.\\." "$D/../plugin-trust.$$/pd.so"
# a relative --set path is the current directory's: outside too
refused "plugin $PWD/$X/pd_strain.so: .*outside daemon.plugin_dirs" "$X/pd_strain.so"
refused "$D/link.so resolves to $T/pd.so, outside daemon.plugin_dirs" "$D/link.so"
refused "file $D/groupw.so is writable by its group" groupw.so
refused "directory $D/open is writable by others" "$D/open/pd.so"
# the client's own daemon.plugin_dirs is its file's, not the daemon's: it changes nothing
refused "outside daemon.plugin_dirs \\($D:$D/open\\)" "$T/pd.so" --set daemon.plugin_dirs="$T"
# flexrig run, the user's own process, loads what the user names
expect_exit 0 ./flexrig run config/paper-pid.yaml --set loop.duration_s=0.4 --set control.type=plugin \
	--set control.plugin.path="$T/pd.so" --out "$T/own"

# a crash inside the plugin: flexrigd dies by SIGSEGV, for ExecStopPost
start crash.so --set 'control.plugin.params={mode: crash, after_s: 0.1}'
wait_until 5 gone "$dpid" || fail "flexrigd still runs after its plugin crashed"
wait "$dpid"
code=$?
dpid=
# (a sanitizer build's AddressSanitizer takes the SIGSEGV, reports it and exits non-zero)
if ldd ./flexrigd | grep -q libasan; then
	[ $code -ne 0 ] || fail "flexrigd exited 0 after its plugin crashed"
else
	[ $code -eq 139 ] || fail "flexrigd exited $code after its plugin crashed, expected 139 (SIGSEGV)"
fi
# what the unit's ExecStopPost runs then (here: the sim drives nothing)
expect_exit 0 ./flexrig safe config/paper-pid.yaml
echo "plugin-trust: 3 trusted starts, 8 refusals, the crash left to the service manager"
exit 0
