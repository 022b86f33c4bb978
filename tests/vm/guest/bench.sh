# SPDX-License-Identifier: GPL-3.0-or-later
# guest/bench.sh - bench_hal on each backend in the same VM (busybox sh).
. tests/vm/guest/lib.sh
ip link add dev vcan0 type vcan && ip link set vcan0 up
K="backend.type=can backend.can.interface=vcan0 backend.can.rx_timeout_ms=500"
KS=$(for kv in $K; do printf -- '--set %s ' "$kv"; done)
for b in sim comedi can; do
	case $b in
	sim) set -- ;;
	comedi) set -- backend.type=comedi backend.comedi.ai.0.aref=ground \
		backend.comedi.ai.1.aref=ground backend.comedi.encoders.0.counting=none \
		backend.comedi.encoders.1.counting=none ;;
	can)
		./flexrig can-rig config/paper.yaml $KS >/tmp/rig 2>&1 &
		rig=$!
		wait_for /tmp/rig serving 10
		set -- $K ;;
	esac
	line=$(build/bench/bench_hal --ticks 2000 config/paper.yaml "$@" 2>/tmp/out)
	echo "VMBENCH $b $line"
	[ -n "$line" ] || sed 's/^/    /' /tmp/out
	[ $b = can ] && kill -TERM $rig && wait $rig
done
