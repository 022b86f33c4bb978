# SPDX-License-Identifier: GPL-3.0-or-later
# Who may command flexrigd: the CLI run as unprivileged users made for
# the test (removed after).  The socket is 0660 in daemon.group: a user
# outside the group cannot even connect, and is told how to get access.
# A member may start, stop, reset and shut down.  With the socket opened
# to everyone (chmod 0666), an outsider may read (status, tail) and every
# command that moves the arm or changes the daemon is refused by the
# daemon itself (SO_PEERCRED), with the reason.
. tests/lib.sh

[ "$(id -u)" -eq 0 ] || fail "needs root (it creates users and a group)"
G=frt$$g
IN=frt$$i
OUT=frt$$o
groupadd "$G" || fail "groupadd $G"
useradd -M -N -g nogroup -G "$G" -s /usr/sbin/nologin "$IN" || fail "useradd $IN"
useradd -M -N -g nogroup -s /usr/sbin/nologin "$OUT" || fail "useradd $OUT"
chmod 755 "$T"
# the experiment file where the test users can read it, whatever the
# checkout's own permissions (a clone under /root is 0700)
cp config/paper.yaml "$T/paper.yaml" && chmod 644 "$T/paper.yaml"
S=$T/flexrigd.sock
trap 'kill $dpid 2>/dev/null; userdel "$IN"; userdel "$OUT"; groupdel "$G"; rm -rf "$T"' EXIT
start_daemon config/paper.yaml --set daemon.group="$G" --set safety.max_consecutive_overruns=0
[ "$(stat -c '%a %U %G' "$S")" = "660 root $G" ] ||
	fail "socket is $(stat -c '%a %U %G' "$S"), expected 660 root $G"

as() {
	u=$1
	shift
	setpriv --reuid="$u" --regid=nogroup --init-groups "$@"
}

# outside the group: the file system keeps the user out, and says what to do
expect_exit 1 as "$OUT" ./flexrig status --socket "$S"
expect_out "permission denied on $S: ask to be added to group"
expect_exit 1 as "$OUT" ./flexrig stop --socket "$S"
expect_out "permission denied on $S"

# a member: everything
expect_exit 0 as "$IN" ./flexrig status --socket "$S"
expect_out '^flexrigd: idle'
expect_exit 0 as "$IN" ./flexrig start "$T/paper.yaml" --socket "$S" \
	--set loop.duration_s=0.5 --wait
expect_out 'paper: completed, 50 ticks'
expect_exit 1 as "$IN" ./flexrig reset --socket "$S"
expect_out 'not tripped'

# the socket opened to all: reading yes, commanding no
chmod 0666 "$S"
expect_exit 0 as "$OUT" ./flexrig status --socket "$S"
expect_out '^flexrigd: idle'
expect_exit 0 as "$OUT" ./flexrig tail --count 5 --socket "$S"
[ "$(grep -c '^[0-9]' "$T/out")" -eq 5 ] || fail "tail as $OUT: $(cat "$T/out")"
for c in stop reset shutdown; do
	expect_exit 1 as "$OUT" ./flexrig $c --socket "$S"
	expect_out "permission denied: '$c' moves the arm or changes the daemon; only root and members of group"
	expect_out 'you may: status, subscribe'
done
expect_exit 1 as "$OUT" ./flexrig start "$T/paper.yaml" --socket "$S"
expect_out "permission denied: 'start' moves the arm"
# `safe`: refused by the daemon, it falls back to the rig's device, which
# this user may not open either (here: not even the default rig file)
as "$OUT" ./flexrig safe --socket "$S" >"$T/out" 2>&1 && fail "safe as $OUT succeeded: $(cat "$T/out")"
expect_exit 0 ./flexrig status --socket "$S"
expect_out '^flexrigd: idle'
expect_out 'experiments: 1|last experiment: paper: completed'

# the member ends it
expect_exit 0 as "$IN" ./flexrig shutdown --socket "$S"
wait $dpid || fail "flexrigd exited $?: $(cat "$T/daemon.log")"
grep -q 'shut down on request' "$T/daemon.log" || fail "daemon log: $(cat "$T/daemon.log")"
