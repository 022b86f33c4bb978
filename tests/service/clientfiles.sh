# SPDX-License-Identifier: GPL-3.0-or-later
# The daemon run as root never opens, reads or writes a path a client
# names with its own rights (docs/socket.md, "Files"): an unprivileged
# member of daemon.group (a user and group made for the test) starts
# experiments and is held to what it could do itself.
#  N1  a symlink to a 0644 file inside a 0700 directory, /proc/self/maps
#      (the daemon's own), a CSV profile inside a 0700 directory: no byte
#      and no name the member could not read comes back;
#  N2  a symlink flipped to /etc/shadow while starts go on: never quoted;
#  N3  --out into a 0700 directory, or one the member may read but not
#      write: nothing made there;
#  N6  a relative path in --set: the caller's directory, as check takes it;
#  an old client's path-based start: a clear error, nothing read;
#  the same daemon run as a service user of its own: the member's 0600
#  file in its 0700 directory runs, --out into its group-writable one;
#  run directories in replies are absolute whatever the daemon's working
#  directory, and `start --wait` loads the run from anywhere, exiting
#  non-zero when the member cannot read it.
. tests/lib.sh

[ "$(id -u)" -eq 0 ] || fail "needs root (it creates a user and a group)"
G=frc$$g
IN=frc$$i
SVC=frc$$s
groupadd "$G" || fail "groupadd $G"
useradd -M -N -g nogroup -G "$G" -s /usr/sbin/nologin "$IN" || fail "useradd $IN"
trap 'kill $dpid 2>/dev/null; kill $flip 2>/dev/null; userdel "$IN"; userdel "$SVC" 2>/dev/null
	groupdel "$G"; rm -rf "$T"' EXIT
flip=
chmod 755 "$T"
TOP=$(pwd)
as() {
	setpriv --reuid="$IN" --regid=nogroup --init-groups "$@"
}
nfail=0
bad() {
	echo "FAIL: $*"
	sed 's/^/  | /' "$T/out" | head -20
	nfail=$((nfail + 1))
}

# the member's own directory, a root-only one, one the member may read only
mkdir "$T/pub" "$T/secret" "$T/ro" "$T/mine" "$T/elsewhere"
chown "$IN" "$T/pub" "$T/mine"
chmod 700 "$T/secret"
chmod 755 "$T/ro"
cp config/paper.yaml "$T/pub/paper.yaml"
chmod 644 "$T/pub/paper.yaml"
printf 'secret-token-4711: 1\n' >"$T/secret/exp.yaml"
chmod 644 "$T/secret/exp.yaml"
ln -s "$T/secret/exp.yaml" "$T/pub/link.yaml"
csvexp() { # csvexp FILE CSV: paper.yaml with a CSV profile for joint 1
	{
		sed -n '/^profile:/q;p' config/paper.yaml
		printf 'profile:\n  joints:\n    - { type: csv, file: %s }\n    - { type: zero }\n' "$2"
	} >"$1"
	chmod 644 "$1"
}
csvexp "$T/pub/hidden.yaml" "$T/secret/there.csv"
csvexp "$T/pub/missing.yaml" "$T/secret/nothere.csv"
printf 'time_s,volts\n0,0\n0.2,0.5\n0.4,0\n' >"$T/secret/there.csv"
printf 'time_s,volts\n0,0\n0.2,0.5\n0.4,0\n' >"$T/mine/rel.csv"
chmod 644 "$T/secret/there.csv" "$T/mine/rel.csv"
printf 'loop: {duration_s: -1}\n' >"$T/pub/bad.yaml"
chmod 644 "$T/pub/bad.yaml"

S=$T/flexrigd.sock
# started in another directory with a relative output.dir
cd "$T/elsewhere" || fail "cd"
"$TOP/flexrigd" -c "$TOP/config/paper.yaml" --socket "$S" --set output.dir=runs \
	--set daemon.group="$G" --set safety.max_consecutive_overruns=0 >"$T/daemon.log" 2>&1 &
dpid=$!
cd "$TOP" || fail "cd"
wait_socket "$T/daemon.log"
st() { # st ARG...: flexrig start as the member, the output in $T/out
	wait_until 5 daemon_idle
	as ./flexrig start --socket "$S" "$@" >"$T/out" 2>&1
}
raw() { # raw FILE: a start request naming FILE sent as the member by a client of its own
	wait_until 5 daemon_idle
	as ./build/tools/ctlraw "$S" 1 "{\"cmd\":\"start\",\"file\":\"$1\"}\n" >"$T/out" 2>&1
}

# N1: a symlink into a 0700 directory
st "$T/pub/link.yaml" && bad "N1: a start through a symlink into a 0700 directory succeeded"
grep -q 'secret-token-4711' "$T/out" && bad "N1: the reply quotes a file the member cannot read"
raw "$T/pub/link.yaml"
grep -q 'secret-token-4711' "$T/out" && bad "N1: a raw start through the symlink quoted the file"
# N1: /proc/self/maps is the client's, never the daemon's
st /proc/self/maps
grep -q 'flexrigd' "$T/out" && bad "N1: /proc/self/maps quoted the daemon's own mappings"
raw /proc/self/maps
grep -Eq "[0-9a-f]{8,}-[0-9a-f]{8,} r" "$T/out" && bad "N1: a raw start of /proc/self/maps quoted the daemon's mappings"
# N1: whether a name exists in a 0700 directory does not show
st "$T/pub/hidden.yaml"
sed "s#there.csv#X#g; s#hidden.yaml#Y#g" "$T/out" >"$T/a"
st "$T/pub/missing.yaml"
sed "s#nothere.csv#X#g; s#missing.yaml#Y#g" "$T/out" >"$T/b"
cmp -s "$T/a" "$T/b" || {
	cat "$T/a" "$T/b" >"$T/out"
	bad "N1: a CSV profile in a 0700 directory: the replies differ on whether it exists"
}
grep -q 'started' "$T/a" && bad "N1: a CSV profile the member cannot read was run"

# N2: a symlink flipped between a public file and /etc/shadow
ln -s "$T/pub/bad.yaml" "$T/pub/flip.yaml"
chown -h "$IN" "$T/pub/flip.yaml"
# flipped as fast as rename(2) goes, so that a check-then-open is caught between
python3 -c '
import os, sys
f, a, b = sys.argv[1:]
while True:
    for t in (a, b):
        try:
            os.symlink(t, f + ".n")
        except FileExistsError:
            os.unlink(f + ".n")
            os.symlink(t, f + ".n")
        os.replace(f + ".n", f)' "$T/pub/flip.yaml" /etc/shadow "$T/pub/bad.yaml" &
flip=$!
leaks=0
i=0
while [ $i -lt 60 ]; do
	st "$T/pub/flip.yaml"
	grep -q "root:[*!]" "$T/out" && leaks=$((leaks + 1))
	raw "$T/pub/flip.yaml"
	grep -q "root:[*!]" "$T/out" && leaks=$((leaks + 1))
	i=$((i + 1))
done
kill $flip
wait $flip 2>/dev/null
flip=
[ $leaks -eq 0 ] || bad "N2: /etc/shadow quoted in $leaks of 120 starts"

# N3: --out where the member may not write
st "$T/pub/paper.yaml" --set loop.duration_s=0.1 --out "$T/secret/run1" &&
	bad "N3: --out into a 0700 directory succeeded"
[ -e "$T/secret/run1" ] && bad "N3: the daemon made $T/secret/run1 for the member"
st "$T/pub/paper.yaml" --set loop.duration_s=0.1 --out "$T/ro" &&
	bad "N3: --out into a directory the member may not write succeeded"
[ -z "$(ls "$T/ro")" ] || {
	ls -l "$T/ro" >"$T/out"
	bad "N3: the daemon wrote into $T/ro for the member"
}

# an old client's start by path: refused, saying why
raw "$T/pub/paper.yaml"
grep -q '"ok":false' "$T/out" && grep -q 'descriptor' "$T/out" ||
	bad "a path-based start: not refused with a word on descriptors"

# N6 and absolute run directories: --set file=rel.csv from the member's directory
csvexp "$T/pub/csv.yaml" rel.csv
(cd "$T/mine" && as "$TOP/flexrig" check "$T/pub/csv.yaml" --set profile.joints[0].file=rel.csv \
	--set loop.duration_s=0.3) >"$T/out" 2>&1 || bad "N6: check with --set file=rel.csv"
(cd "$T/mine" && as "$TOP/flexrig" start "$T/pub/csv.yaml" --socket "$S" --wait \
	--set profile.joints[0].file=rel.csv --set loop.duration_s=0.3) >"$T/out" 2>&1 ||
	bad "N6: start with --set file=rel.csv from the caller's directory"
grep -q 'started paper .* into /' "$T/out" || bad "the run directory in start's reply is not absolute"
grep -q 'paper: completed' "$T/out" || bad "start --wait from another directory did not load the run"
./flexrig status --socket "$S" >"$T/out" 2>&1
grep -Eq "$T/elsewhere/runs/paper-" "$T/out" || bad "status: the last run directory is not absolute"

# start --wait when the member cannot read the run: non-zero
chmod 700 "$T/elsewhere"
st "$T/pub/paper.yaml" --set loop.duration_s=0.1 --wait &&
	bad "start --wait exited 0 though the member could not read the run's summary"
chmod 755 "$T/elsewhere"

./flexrig shutdown --socket "$S" >/dev/null 2>&1
wait $dpid
dpid=

# (it needs the unit's LimitMEMLOCK=infinity: a service user's daemon
# locks its memory, and an 8 MiB limit leaves no room to read a file)
if [ "$(ulimit -Hl)" != unlimited ]; then
	[ $nfail -eq 0 ] || fail "$nfail of the checks above"
	echo "clientfiles: 120 flipped starts, 0 leaks; the service-user pass needs RLIMIT_MEMLOCK unlimited, this machine allows $(ulimit -Hl) KiB: not run here (tests/vm/systemd.sh runs its checks against the installed service, user flexrig)"
	exit 0
fi
# the same daemon as a service user of its own (in daemon.group), the
# member its client: the member's files in its own 0700 directory start,
# a run goes into the member's group-writable directory, nothing into the
# root-only one, and a path is still refused
useradd -M -N -g "$G" -s /usr/sbin/nologin "$SVC" || fail "useradd $SVC"
mkdir "$T/svc" "$T/priv" "$T/shared"
chown "$SVC" "$T/svc"
chown "$IN" "$T/priv"
chown "$IN:$G" "$T/shared"
chmod 700 "$T/priv"
chmod 770 "$T/shared"
cp "$T/pub/paper.yaml" "$T/priv/mine.yaml"
chown "$IN" "$T/priv/mine.yaml"
chmod 600 "$T/priv/mine.yaml"
S=$T/svc/flexrigd.sock
setpriv --reuid="$SVC" --regid="$G" --init-groups ./flexrigd -c config/paper.yaml --socket "$S" \
	--set output.dir="$T/svc/runs" --set daemon.group="$G" \
	--set safety.max_consecutive_overruns=0 >"$T/daemon.log" 2>&1 &
dpid=$!
wait_socket "$T/daemon.log"
st "$T/priv/mine.yaml" --set loop.duration_s=0.2 --wait ||
	bad "service user: the member's own 0600 file in its 0700 directory did not run"
grep -q "into $T/svc/runs/paper-" "$T/out" || bad "service user: not under its output.dir"
st "$T/priv/mine.yaml" --set loop.duration_s=0.2 --out "$T/shared/r1" --wait ||
	bad "service user: --out into the member's group-writable directory"
[ -s "$T/shared/r1/summary.json" ] || bad "service user: no summary.json in $T/shared/r1"
st "$T/pub/paper.yaml" --set loop.duration_s=0.1 --out "$T/secret/run2" &&
	bad "service user: --out into a 0700 root directory succeeded"
[ -e "$T/secret/run2" ] && bad "service user: $T/secret/run2 was made"
raw "$T/pub/paper.yaml"
grep -q 'descriptor' "$T/out" || bad "service user: a path-based start not refused"
./flexrig shutdown --socket "$S" >/dev/null 2>&1
wait $dpid
dpid=
[ $nfail -eq 0 ] || fail "$nfail of the checks above"
echo "clientfiles: 120 flipped starts, 0 leaks"
