#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# commission.sh - make bench's commissioning part: the wall time of
# `flexrig commission config/paper-lqr.yaml` on the sim's virtual clock
# (a hidden 0.05 kg payload), the whole command: four excitation runs, the
# identification, the validation, commissioned.yaml, the confirming step
# and the page; and the identification's own share from commission.json.
# The budget is 30 s on a 2-core machine (docs/commission.md).  A
# benchmark: it prints, it asserts nothing.
# Usage: tests/bench/commission.sh [BUILD_DIR]
#   BENCH_COMMISSION_RUNS  how many commissionings (default 3)
set -u
N=${BENCH_COMMISSION_RUNS:-3}
T=$(mktemp -d /tmp/flexrig-bench-commission-XXXXXX)
trap 'rm -rf "$T"' EXIT
i=0
while [ $i -lt "$N" ]; do
	a=$(date +%s.%N)
	./flexrig commission config/paper-lqr.yaml --out "$T/$i" --quiet \
		--set backend.sim.payload_mass_kg=0.05 --set backend.sim.payload_inertia_kgm2=2.5e-4 \
		>/dev/null 2>&1
	st=$?
	b=$(date +%s.%N)
	fit=$(jq -r '.identification.wall_s // "nan"' "$T/$i/commission.json" 2>/dev/null)
	rig=$(jq -r '.rig_time_s // "nan"' "$T/$i/commission.json" 2>/dev/null)
	awk -v a="$a" -v b="$b" -v f="$fit" -v r="$rig" -v s="$st" 'BEGIN {
		printf "commission: %.2f s wall (identification %.2f s), %g s of rig time, exit %d\n",
			b - a, f, r, s }'
	i=$((i + 1))
done
