# SPDX-License-Identifier: GPL-3.0-or-later
# guest/comedi.sh - the Comedi backend against the real comedi and
# comedi_test drivers (busybox sh, in the VM).  comedi_test loops AO
# channel N back to AI channel N as raw codes and has no counters, so the
# encoders are configured absent (counting: none); see docs/hal.md.
. tests/vm/guest/lib.sh
PEEK=build/vm/bin/comedi-peek
# comedi_test's AI is single-ended only: aref ground (the PCI-6221 default is diff)
# comedi_test loops AO back to AI and has no counters: nothing moves, so
# the supervisor's staleness checks cannot apply, and timing under QEMU is
# coarse (wake-ups up to 3 ms late at a 10 ms period; docs/hal.md, "What
# the VM relies on"), so overrun trips are off too.
A="--set backend.comedi.ai.0.aref=ground --set backend.comedi.ai.1.aref=ground
--set safety.stale_s=0 --set safety.max_consecutive_overruns=0"
C="--set backend.type=comedi $A --set backend.comedi.encoders.0.counting=none
--set backend.comedi.encoders.1.counting=none"
# a constant 2 V / -1 V command, for the hold-and-safe checks
HOLD="--set profile.joints.0.type=segments --set profile.joints.0.points=[[0,2],[100,2]]
--set profile.joints.1.type=segments --set profile.joints.1.points=[[0,-1],[100,-1]]"

[ -c /dev/comedi0 ] && ok comedi-device || bad comedi-device "no /dev/comedi0 after insmod comedi_test"

# probe: the board, and a starting config without counters
if ./flexrig probe /dev/comedi0 >/tmp/out 2>&1 && grep -q 'board comedi_test' /tmp/out &&
	grep -q 'counting: none' /tmp/out && grep -q 'ranges:.*\[-10, 10\]V' /tmp/out; then
	ok comedi-probe
else
	bad comedi-probe "flexrig probe output"
fi

# the paper experiment through AO -> AI: each tick's bridge volts are the
# previous tick's commands, read back through the (fallback) calibration
./flexrigd --once config/paper.yaml $C --out /tmp/c1 --quiet >/tmp/out 2>&1
rc=$?
if [ $rc -eq 0 ] && [ "$(json /tmp/c1/summary.json end_reason)" = completed ] &&
	[ "$(json /tmp/c1/summary.json ticks)" = 500 ]; then
	ok comedi-experiment
else
	bad comedi-experiment "exit $rc, end_reason '$(json /tmp/c1/summary.json end_reason)'"
fi
grep -q 'warning: comedi: .*no software calibration.*linear conversion' /tmp/out &&
	ok comedi-softcal-fallback || bad comedi-softcal-fallback "no calibration warning"
f=/tmp/c1/run.csv
c1=$(col $f cmd1_V) c2=$(col $f cmd2_V) b1=$(col $f bridge1_V) b2=$(col $f bridge2_V)
res=$(grep -v '^#' $f | awk -F, -v c1="$c1" -v c2="$c2" -v b1="$b1" -v b2="$b2" '
	NR > 2 { n++; d1 = $b1 - p1; d2 = $b2 - p2; if (d1 < 0) d1 = -d1; if (d2 < 0) d2 = -d2
		 if (d1 > m) m = d1; if (d2 > m) m = d2; if (p1 != 0) nz++ }
	NR > 1 { p1 = $c1; p2 = $c2 }
	END { printf "%d %d %.6f", n, nz, m }')
set -- $res
# 16 bits over 20 V: half a code is 0.15 mV
if [ "$1" -ge 498 ] && [ "$2" -gt 50 ] && awk -v m="$3" 'BEGIN { exit !(m < 0.0005) }'; then
	ok comedi-loopback
else
	bad comedi-loopback "rows $1, non-zero commands $2, max |bridge - previous command| $3 V"
fi

# a card without counters: encoders configured x4 must fail clearly, outputs at 0 V
./flexrigd --once config/paper.yaml --set backend.type=comedi $A --out /tmp/c2 --quiet >/tmp/out 2>&1
rc=$?
if [ $rc -eq 1 ] && grep -q 'has no counter subdevice for encoder 1' /tmp/out &&
	grep -q 'counting: none' /tmp/out; then
	ok comedi-no-counters
else
	bad comedi-no-counters "exit $rc"
fi

# a full-scale command saturates the ADC on the read-back: a fault, outputs at 0 V
./flexrigd --once config/paper.yaml $C --set profile.joints.0.amplitude_V=10 --out /tmp/c3 \
	--quiet >/tmp/out 2>&1
rc=$?
$PEEK /dev/comedi0 0 1 >/tmp/peek
if [ $rc -eq 1 ] && grep -q 'bridge ADC saturated' /tmp/out &&
	awk '{ v = $3 < 0 ? -$3 : $3; if (v > 0.001) bad = 1 } END { exit bad }' /tmp/peek; then
	ok comedi-adc-saturation
else
	bad comedi-adc-saturation "exit $rc, AO read back: $(cat /tmp/peek | tr '\n' ' ')"
fi

# kill -9 mid-experiment: the card holds 2 V / -1 V; flexrig safe brings both to 0 V
./flexrigd --once config/paper.yaml $C $HOLD --clock real --set loop.duration_s=30 \
	--out /tmp/c4 --quiet >/tmp/out 2>&1 &
pid=$!
sleep 2
alive=0
kill -0 $pid 2>/dev/null && alive=1
kill -9 $pid
wait $pid 2>/dev/null
$PEEK /dev/comedi0 0 1 >/tmp/held
./flexrig safe config/paper.yaml $C >/tmp/out 2>&1
rc=$?
$PEEK /dev/comedi0 0 1 >/tmp/after
held=$(awk '$1 == 0 && $3 > 1.99 && $3 < 2.01 { a = 1 } $1 == 1 && $3 < -0.99 && $3 > -1.01 { b = 1 }
	END { print a + b }' /tmp/held)
zero=$(awk '{ v = $3 < 0 ? -$3 : $3; if (v < 0.001) n++ } END { print n + 0 }' /tmp/after)
if [ $alive = 1 ] && [ "$held" = 2 ] && [ $rc -eq 0 ] && [ "$zero" = 2 ]; then
	ok comedi-kill9-safe
else
	bad comedi-kill9-safe "held after kill -9: $(tr '\n' ' ' </tmp/held); safe exit $rc; after: $(tr '\n' ' ' </tmp/after)"
fi
# the sim backend has nothing to make safe
./flexrig safe config/paper.yaml >/tmp/out 2>&1 && grep -q 'nothing to do' /tmp/out &&
	ok safe-sim || bad safe-sim "flexrig safe on the sim backend"
