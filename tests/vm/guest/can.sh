# SPDX-License-Identifier: GPL-3.0-or-later
# guest/can.sh - the CAN backend against the real can, can-raw and vcan
# drivers (busybox sh, in the VM): `flexrig can-rig` serves the simulated
# rig on vcan0, flexrigd drives it through hal/can.c.
. tests/vm/guest/lib.sh
# timing under QEMU is coarse (wake-ups up to 3 ms late at a 10 ms period;
# docs/hal.md, "What the VM relies on"): no trips on overruns here
K="--set backend.type=can --set backend.can.interface=vcan0 --set backend.can.rx_timeout_ms=500
--set safety.max_consecutive_overruns=0"
# a small constant command (the sim's arm accelerates under it; 2 s stay within the bridges)
HOLD="--set profile.joints.0.type=segments --set profile.joints.0.points=[[0,0.02],[100,0.02]]
--set profile.joints.1.type=segments --set profile.joints.1.points=[[0,-0.01],[100,-0.01]]"

if ip link add dev vcan0 type vcan && ip link set vcan0 up; then
	ok can-vcan
else
	bad can-vcan "ip link add dev vcan0 type vcan"
fi

# rig_start ARGS...: can-rig in the background, output in /tmp/rig; waits until it listens
rig_start() {
	./flexrig can-rig config/paper.yaml $K "$@" >/tmp/rig 2>&1 &
	rig=$!
	wait_for /tmp/rig 'serving the simulated rig' 10
}
# rig_stop: SIGTERM, wait; its last line says what its DACs hold
rig_stop() {
	kill -TERM $rig
	wait $rig
}
dacs_zero() { grep -q 'DACs at 0.0000 V, 0.0000 V' /tmp/rig; }

# the paper experiment over CAN, against the same experiment on the sim backend
./flexrigd --once config/paper.yaml --out /tmp/s1 --quiet >/dev/null 2>&1
rig_start
./flexrigd --once config/paper.yaml $K --out /tmp/k1 --quiet >/tmp/out 2>&1
rc=$?
rig_stop
cat /tmp/rig >>/tmp/out
ss=$(tr -d '\n ' </tmp/k1/summary.json | sed -n 's/.*"steady_state_rad":\([-0-9.e]*\).*"steady_state_rad":\([-0-9.e]*\).*/\1 \2/p')
ref=$(tr -d '\n ' </tmp/s1/summary.json | sed -n 's/.*"steady_state_rad":\([-0-9.e]*\).*"steady_state_rad":\([-0-9.e]*\).*/\1 \2/p')
if [ $rc -eq 0 ] && [ "$(json /tmp/k1/summary.json end_reason)" = completed ] &&
	[ "$(json /tmp/k1/summary.json ticks)" = 500 ] &&
	echo "$ss $ref" | awk '{ d1 = $1 - $3; d2 = $2 - $4; if (d1 < 0) d1 = -d1; if (d2 < 0) d2 = -d2
		exit !(NF == 4 && d1 < 0.005 && d2 < 0.005) }'; then
	ok can-experiment
else
	bad can-experiment "exit $rc, steady states over CAN '$ss', on the sim '$ref'"
fi
dacs_zero && grep -Eq '50[0-9] ticks served' /tmp/rig && ok can-end-at-0V ||
	bad can-end-at-0V "$(tail -1 /tmp/rig)"

# without SYNC: the rig sends its sensor frames every period on its own clock.
# Two clocks under emulation drift and stall (tens of ms seen): a wide deadline
rig_start --set backend.can.sync_id=-1
./flexrigd --once config/paper.yaml $K --set backend.can.sync_id=-1 --clock real \
	--set loop.duration_s=2 --set backend.can.rx_timeout_ms=250 --out /tmp/k5 --quiet >/tmp/out 2>&1
rc=$?
rig_stop
if [ $rc -eq 0 ] && [ "$(json /tmp/k5/summary.json end_reason)" = completed ] && dacs_zero &&
	grep -q '(cyclic, no SYNC)' /tmp/rig; then
	ok can-cyclic-no-sync
else
	bad can-cyclic-no-sync "exit $rc; rig: $(tail -1 /tmp/rig)"
fi

# a peer that falls silent: the receive deadline trips the run, outputs to 0 V
rig_start --fault silent --after 100
./flexrigd --once config/paper.yaml $K --set backend.can.rx_timeout_ms=300 --out /tmp/k2 \
	--quiet >/tmp/out 2>&1
rc=$?
rig_stop
if [ $rc -eq 1 ] && grep -q 'fault at tick 100.*timed out' /tmp/out && dacs_zero; then
	ok can-silent-peer
else
	bad can-silent-peer "exit $rc; rig: $(tail -1 /tmp/rig)"
fi

# garbage frames (random bytes, too short): a fault, outputs to 0 V
rig_start --fault garbage --after 100
./flexrigd --once config/paper.yaml $K --out /tmp/k3 --quiet >/tmp/out 2>&1
rc=$?
rig_stop
if [ $rc -eq 1 ] && grep -q 'fault at tick 100.*device error' /tmp/out && dacs_zero; then
	ok can-garbage
else
	bad can-garbage "exit $rc; rig: $(tail -1 /tmp/rig)"
fi

# kill -9 of flexrigd while it commands 20 mV / -10 mV: flexrig safe sends zero-volt frames
rig_start
./flexrigd --once config/paper.yaml $K $HOLD --clock real --set loop.duration_s=30 \
	--out /tmp/k4 --quiet >/tmp/out 2>&1 &
pid=$!
sleep 2
alive=0
kill -0 $pid 2>/dev/null && alive=1
kill -9 $pid
wait $pid 2>/dev/null
./flexrig safe config/paper.yaml $K >/tmp/out 2>&1
rc=$?
rig_stop
if [ $alive = 1 ] && [ $rc -eq 0 ] && grep -q 'zero-volt command frame 513 sent' /tmp/out &&
	dacs_zero; then
	ok can-kill9-safe
else
	bad can-kill9-safe "flexrigd alive at the kill: $alive; safe exit $rc; rig: $(tail -1 /tmp/rig)"
fi
