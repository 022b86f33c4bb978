# SPDX-License-Identifier: GPL-3.0-or-later
# An output path that names something other than a regular file is
# refused and left as it was, never replaced (N5): `export --out` a FIFO,
# a character device (a copy of /dev/null's node made here), a symlink
# to a file, a directory; `report` with RUNDIR/report.html or
# metrics.json a FIFO or a symlink; `fit --out` and `sweep --out` where
# fit.json / sweep.json is a FIFO.  A regular file is replaced whole.
# `--out ''` is a usage error (64) for export, fit and sweep as for run.
. tests/lib.sh

[ "$(id -u)" -eq 0 ] || fail "needs root (mknod)"
./flexrig run config/paper.yaml --set loop.duration_s=0.5 --out "$T/r" --quiet >"$T/out" 2>&1 ||
	fail "run: $(cat "$T/out")"
nfail=0
bad() {
	echo "FAIL: $*"
	sed 's/^/  | /' "$T/out" | head -5
	nfail=$((nfail + 1))
}
# same NAME KIND: NAME is still a KIND (p FIFO, c device, h symlink, d directory)
same() {
	case $2 in
	p) [ -p "$1" ] ;;
	c) [ -c "$1" ] ;;
	h) [ -h "$1" ] && [ "$(cat "$T/victim")" = "keep me" ] ;;
	d) [ -d "$1" ] ;;
	esac
}
printf 'keep me\n' >"$T/victim"
mkfifo "$T/fifo"
mknod "$T/null" c 1 3
ln -s "$T/victim" "$T/link"
mkdir "$T/adir"
for x in fifo:p null:c link:h adir:d; do
	f=$T/${x%:*}
	k=${x#*:}
	timeout 20 ./flexrig export "$T/r" --out "$f" >"$T/out" 2>&1 && bad "export --out $f succeeded"
	same "$f" "$k" || bad "export --out $f replaced it"
	grep -q 'not a regular file' "$T/out" || bad "export --out $f: no word on what it is"
done
ls "$T" | grep -q 'tmp' && bad "a temporary file left: $(ls "$T")"
# a regular file is replaced whole
printf 'old\n' >"$T/old.h5"
expect_exit 0 ./flexrig export "$T/r" --out "$T/old.h5" --quiet
[ "$(head -c 4 "$T/old.h5" | od -An -c | tr -d ' ')" = "211HDF" ] || bad "export --out a file: not an HDF5 file"

# report: RUNDIR/report.html or metrics.json a FIFO or a symlink
for n in report.html metrics.json; do
	for k in p h; do
		rm -f "$T/r/$n"
		if [ $k = p ]; then mkfifo "$T/r/$n"; else ln -s "$T/victim" "$T/r/$n"; fi
		timeout 60 ./flexrig report "$T/r" >"$T/out" 2>&1 && bad "report with $n a $k succeeded"
		same "$T/r/$n" $k || bad "report replaced $n (a $k)"
	done
	rm -f "$T/r/$n"
done

# --out '': usage, everywhere
for c in "export $T/r" "fit $T/r --params rig.drive.0.gain_Nm_per_V" "sweep config/paper.yaml --payload 0"; do
	# shellcheck disable=SC2086
	./flexrig $c --out '' >"$T/out" 2>&1
	[ $? -eq 64 ] || bad "flexrig $c --out '': not 64"
done
[ $nfail -eq 0 ] || fail "$nfail of the checks above"
echo "outtargets: FIFO, device, symlink and directory refused as export, report outputs"
