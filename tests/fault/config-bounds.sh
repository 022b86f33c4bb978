# SPDX-License-Identifier: GPL-3.0-or-later
# The YAML loader's bounds, and what a socket peer may be told of a file.
# A FIFO, a directory or /dev/zero named as an experiment or rig file is
# refused at once (exit 78) by check, run, flexrigd and a daemon's start;
# a file over 1 MiB, or nested deeper than 16 levels, is refused before it
# is parsed, in well under a second; an unknown key as it streams in; a daemon still answers status while
# and after refusing them; a start naming a file its requester could not
# read is refused without a byte of the file in the reply (a member of
# the daemon's group asking for /etc/shadow, or for a 0600 file of root's:
# the client opens it with its own rights; tests/service/clientfiles.sh
# has the rest).
. tests/lib.sh

[ "$(id -u)" -eq 0 ] || fail "needs root (it creates a user and a group)"
mkfifo "$T/fifo"
mkdir "$T/dir"
python3 -c "print('name: ' + '{x: ' * 40000 + '1' + '}' * 40000)" >"$T/deep.yaml"
python3 - "$T/big.yaml" <<'PY'
import sys
with open(sys.argv[1], "w") as f:
    i = 0
    while f.tell() < 2_000_000:
        f.write("k%d: 1\n" % i)
        i += 1
PY
for f in fifo dir; do
	expect_exit 78 timeout 10 ./flexrig check "$T/$f"
	expect_out "not a regular file \\(a (FIFO|directory)\\)"
	expect_exit 78 timeout 10 ./flexrig run "$T/$f" --out "$T/r-$f"
	expect_out "not a regular file"
	expect_exit 78 timeout 10 ./flexrigd -c "$T/$f" --socket "$T/x.sock"
	expect_out "not a regular file"
done
expect_exit 78 timeout 10 ./flexrig check /dev/zero
expect_out '/dev/zero: not a regular file \(a character device\)'
expect_exit 78 timeout 10 ./flexrig check "$T/deep.yaml"
expect_out 'deep.yaml:1:[0-9]+: \(root\): nested more than 16 mappings and sequences deep'
expect_exit 78 timeout 10 ./flexrig check "$T/big.yaml"
expect_out 'big.yaml: [0-9]+ bytes, more than the 1048576 allowed'
# a file just under the cap, of unknown keys after a bad value and before a
# syntax error: the first unknown key is refused as it streams in, at the
# memory of checking a preset (before: 29 MB, the whole document built first)
head -c 1040000 "$T/big.yaml" >"$T/unknown.yaml"
printf 'loop: {period_ms: abc}\n' | cat - "$T/unknown.yaml" >"$T/unknown2.yaml"
printf 'profile: [\n' >>"$T/unknown2.yaml"
/usr/bin/time -f '%M' -o "$T/rss0" ./flexrig check config/paper.yaml >/dev/null ||
	fail "checking the preset failed"
/usr/bin/time -f '%M' -o "$T/rss1" ./flexrig check "$T/unknown2.yaml" >"$T/out" 2>&1
expect_out 'unknown2.yaml:2:1: k0: unknown key'
rss0=$(tail -1 "$T/rss0")
rss1=$(tail -1 "$T/rss1")
[ "$rss1" -le $((rss0 + 4096)) ] ||
	fail "1 MB of unknown keys took $rss1 KB to refuse; checking a preset takes $rss0 KB"
echo "config-bounds: 1 MB of unknown keys refused in $rss1 KB (a preset: $rss0 KB)"

# hex numbers and a NUL inside a string are refused, not read as something else
expect_exit 78 ./flexrig check config/paper.yaml --set loop.period_ms=0x10
expect_out "loop.period_ms=0x10: expected a number, got '0x10'"
{ printf 'name: "a\\0b"\n'; grep -v '^name:' config/paper.yaml; } >"$T/nul.yaml"
expect_exit 78 ./flexrig check "$T/nul.yaml"
expect_out 'nul.yaml:1:7: name: contains a NUL character'

G=frb$$g
IN=frb$$i
groupadd "$G" || fail "groupadd $G"
useradd -M -N -g nogroup -G "$G" -s /usr/sbin/nologin "$IN" || fail "useradd $IN"
chmod 755 "$T"
S=$T/flexrigd.sock
trap 'kill $dpid 2>/dev/null; userdel "$IN"; groupdel "$G"; rm -rf "$T"' EXIT
start_daemon config/paper.yaml --set daemon.group="$G" --set safety.max_consecutive_overruns=0
as() {
	setpriv --reuid="$IN" --regid=nogroup --init-groups "$@"
}

for f in fifo dir deep.yaml big.yaml; do
	expect_exit 78 timeout 10 ./flexrig start "$T/$f" --socket "$S"
	expect_exit 0 timeout 5 ./flexrig status --socket "$S"
	expect_out '^flexrigd: idle'
done

# a file of root's that the member cannot read: no byte of it comes back
printf 'secret_key_42: value\n' >"$T/private.yaml"
chmod 600 "$T/private.yaml"
for f in "$T/private.yaml" /etc/shadow /proc/1/environ; do
	expect_exit 78 as ./flexrig start "$f" --socket "$S"
	expect_out "cannot open: Permission denied"
	grep -q 'secret_key_42\|root:' "$T/out" && fail "the reply quotes the file: $(cat "$T/out")"
done
# the same file made readable to the member: the full message, quoted
chmod 644 "$T/private.yaml"
expect_exit 78 as ./flexrig start "$T/private.yaml" --socket "$S"
expect_out "private.yaml:1:1: secret_key_42: unknown key"
# root may have any file quoted, as with flexrig check
chmod 600 "$T/private.yaml"
expect_exit 78 ./flexrig start "$T/private.yaml" --socket "$S"
expect_out "secret_key_42: unknown key"

# a refused start gives back what its parse took: the locked memory is
# what it was before (within 1 MiB)
lck() { awk '/^VmLck/ { print $2 }' /proc/$dpid/status; }
before=$(lck)
for i in 1 2 3; do
	python3 - "$T/mb.yaml" <<'PY'
import sys
with open(sys.argv[1], "w") as f:
    i = 0
    while f.tell() < 1_000_000:
        f.write("k%d: 1\n" % i)
        i += 1
PY
	expect_exit 78 ./flexrig start "$T/mb.yaml" --socket "$S"
done
after=$(lck)
[ $((after - before)) -le 1024 ] || fail "locked memory $before kB before, $after kB after three refused starts"
echo "VmLck: $before kB before, $after kB after three refused 1 MB starts"
exit 0
