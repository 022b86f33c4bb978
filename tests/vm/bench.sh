#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# bench.sh - `make bench`'s HAL part in the VM: one tick's read + write on
# the sim, Comedi (comedi_test) and CAN (vcan + flexrig can-rig)
# backends, measured in the same VM and given as ratios to the sim.  The
# VM runs under software emulation: only the ratios mean much.
# Usage: tests/vm/bench.sh BUILD_DIR
B=${1:-build}
. tests/vm/lib.sh
log="$VM/bench.log"
[ -x "$B/bench/bench_hal" ] || { echo "bench: no $B/bench/bench_hal (make bench builds it)"; exit 1; }
t0=$(date +%s.%N)
vm_prepare flexrig flexrigd config/paper.yaml "$B/bench/bench_hal" tests/vm/guest/*.sh ||
	{ echo "bench: cannot prepare the VM"; exit 1; }
t1=$(date +%s.%N)
vm_boot "$log" 300 "flexrig.run=tests/vm/guest/bench.sh"
t2=$(date +%s.%N)
tr -d '\r' <"$log" | awk -v a="$t1" -v b="$t2" '
	/VMTEST BOOT/ { sub(/.*VMTEST BOOT /, ""); u0 = $1 }
	/VMTEST DONE/ { sub(/.*VMTEST DONE /, ""); u1 = $1 }
	/^VMBENCH / {
		name = $2; sub(/^VMBENCH [a-z]* /, ""); line[name] = $0
		for (i = 1; i <= NF; i++) if ($i == "median") med[name] = $(i + 1)
		order[++n] = name }
	/^    / { print }
	END {
		for (i = 1; i <= n; i++) {
			r = (med["sim"] > 0) ? sprintf("%.2fx sim", med[order[i]] / med["sim"]) : "?"
			printf "vm %s   (%s)\n", line[order[i]], r
		}
		if (!n) print "bench: the VM printed no results"
		printf "vm boot: %.1f s to /init and power-off (QEMU %.1f s in all, TCG)\n",
			(b - a) - (u1 - u0), b - a
	}'
grep -q '^VMBENCH can bench' "$log" && grep -q '^VMBENCH comedi bench' "$log"
