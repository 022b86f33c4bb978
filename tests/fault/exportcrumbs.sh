# SPDX-License-Identifier: GPL-3.0-or-later
# What a killed or failed `flexrig export` leaves: a temporary run.h5 of an
# export killed with SIGKILL (older than a minute, no one holds its lock)
# is removed by the next export beside it, one another export is writing
# (it holds its lock) is left alone; a full disk (a 64 KiB tmpfs) is said as the system says it,
# not "HDF5 gave no reason", and leaves no temporary file.
. tests/lib.sh

[ "$(id -u)" -eq 0 ] || fail "needs root (it mounts a tmpfs)"
./flexrig run config/paper.yaml --set loop.duration_s=5 --out "$T/r" --quiet >"$T/out" 2>&1 ||
	fail "run: $(cat "$T/out")"
# what a kill -9 mid-export leaves, and one being written now
printf 'half' >"$T/r/run.h5.tmp-Ab12Cd"
printf 'busy' >"$T/r/run.h5.tmp-Busy00"
touch -d '5 minutes ago' "$T/r/run.h5.tmp-Ab12Cd" "$T/r/run.h5.tmp-Busy00"
# held as an export holds its temporary file: an OFD lock (fcntl F_OFD_SETLK)
python3 -c '
import fcntl, os, struct, sys, time
fd = os.open(sys.argv[1], os.O_RDWR)
fcntl.fcntl(fd, 37, struct.pack("hhqqi", fcntl.F_WRLCK, 0, 0, 0, 0))  # F_OFD_SETLK
open(sys.argv[1] + ".held", "w").close()
time.sleep(30)' "$T/r/run.h5.tmp-Busy00" &
lpid=$!
trap 'kill $lpid 2>/dev/null; umount "$T/small" 2>/dev/null; rm -rf "$T"' EXIT
wait_until 5 test -e "$T/r/run.h5.tmp-Busy00.held"
expect_exit 0 ./flexrig export "$T/r" --quiet
nfail=0
[ -e "$T/r/run.h5.tmp-Ab12Cd" ] && {
	echo "FAIL: the killed export's run.h5.tmp-Ab12Cd is still there"
	nfail=$((nfail + 1))
}
[ -e "$T/r/run.h5.tmp-Busy00" ] || {
	echo "FAIL: a temporary file another export holds was removed"
	nfail=$((nfail + 1))
}
kill $lpid
# a full disk
mkdir "$T/small"
mount -t tmpfs -o size=64k tmpfs "$T/small" || fail "mount a tmpfs"
# full to the last block: HDF5 cannot even create its file
dd if=/dev/zero of="$T/small/fill" bs=1k count=100 2>/dev/null
./flexrig export "$T/r" --out "$T/small/run.h5" >"$T/out" 2>&1 && fail "export onto a full disk succeeded"
grep -q 'HDF5 gave no reason' "$T/out" && {
	echo "FAIL: a full disk: $(cat "$T/out")"
	nfail=$((nfail + 1))
}
grep -q 'No space left on device' "$T/out" || {
	echo "FAIL: a full disk not said: $(cat "$T/out")"
	nfail=$((nfail + 1))
}
[ "$(ls -A "$T/small")" = fill ] || {
	echo "FAIL: left on the full disk: $(ls -A "$T/small")"
	nfail=$((nfail + 1))
}
umount "$T/small"
[ $nfail -eq 0 ] || fail "$nfail of the checks above"
echo "exportcrumbs: a stale temporary removed, a held one kept, a full disk said"
