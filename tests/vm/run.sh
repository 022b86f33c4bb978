#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# run.sh - the real-kernel tests: one boot of Debian's packaged kernel
# under QEMU runs tests/vm/guest/{comedi,can}.sh against the comedi,
# comedi_test, can, can-raw and vcan drivers.  Prints one line per check
# ("ok   vm/NAME" or "FAIL vm/NAME") and closes with
# "vm: N passed, N failed".  A boot that panics, hangs or stops before
# its DONE line fails as vm/boot.
# Usage: tests/vm/run.sh BUILD_DIR [GUEST_SCRIPT...]
B=${1:-build}
[ $# -gt 0 ] && shift
. tests/vm/lib.sh
[ $# -gt 0 ] || set -- tests/vm/guest/comedi.sh tests/vm/guest/can.sh
guests=$(echo "$@" | tr ' ' ',')
log="$VM/console.log"
mkdir -p "$VM/bin"

prep_fail() {
	echo "FAIL vm/prepare: $*"
	echo "vm: 0 passed, 1 failed"
	exit 1
}
cc -O2 -o "$VM/bin/comedi-peek" tests/vm/comedi_peek.c -lcomedi ||
	prep_fail "cannot build tests/vm/comedi_peek.c"
t0=$(date +%s.%N)
vm_prepare flexrig flexrigd config/paper.yaml "$VM/bin/comedi-peek" tests/vm/guest/*.sh ||
	prep_fail "kernel or initramfs (see messages above)"
t1=$(date +%s.%N)
vm_boot "$log" 600 "flexrig.run=$guests"
code=$?
t2=$(date +%s.%N)

pass=$(grep -c '^VMTEST ok ' "$log")
fail=$(grep -c '^VMTEST FAIL ' "$log")
tr -d '\r' <"$log" | awk '
	/^VMTEST ok /   { print "ok   vm/" $3; next }
	/^VMTEST FAIL / { sub(/^VMTEST FAIL /, ""); print "FAIL vm/" $0; show = 1; next }
	/^VMTEST /      { show = 0; next }
	show            { print }'
if ! grep -q '^VMTEST DONE' "$log"; then
	echo "FAIL vm/boot: no DONE line (QEMU exit $code); the console's last lines:"
	tail -25 "$log" | sed 's/^/    /'
	fail=$((fail + 1))
fi
# boot time: QEMU's wall time less what the guest spent after /init started
up0=$(tr -d '\r' <"$log" | sed -n 's/.*VMTEST BOOT \([0-9.]*\).*/\1/p')
up1=$(tr -d '\r' <"$log" | sed -n 's/.*VMTEST DONE \([0-9.]*\).*/\1/p')
awk -v a="$t0" -v b="$t1" -v c="$t2" -v u0="$up0" -v u1="$up1" 'BEGIN {
	printf "vm: prepared in %.1f s; QEMU ran %.1f s", b - a, c - b
	if (u0 != "" && u1 != "")
		printf ": boot to /init and power-off %.1f s, tests %.1f s", (c - b) - (u1 - u0), u1 - u0
	printf "\n" }'
echo "vm: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
