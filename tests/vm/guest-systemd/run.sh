# SPDX-License-Identifier: GPL-3.0-or-later
# run.sh - inside the systemd guest of tests/vm/systemd.sh (as root, from
# flexrig-vmtest.service, once multi-user.target is up): the Debian
# package installed with apt, flexrigd.service from its first start to the
# watchdog, flexrig-web.service's metrics, then remove and purge.  One "VMTEST ok NAME" or
# "VMTEST FAIL NAME: why" line per check on the console, then DONE; the
# unit's SuccessAction powers the machine off.
PEEK=/flexrig-test/comedi-peek
ETC=/etc/flexrig
U=flexrigd.service
ok() { echo "VMTEST ok $1"; }
bad() {
	echo "VMTEST FAIL $1: $2"
	shift 2
	for f in "$@"; do sed 's/^/  /' "$f"; done
}
now() { cut -d' ' -f1 /proc/uptime; }
prop() { systemctl show -p "$1" --value $U; }
# wait_for SECONDS CMD...: until CMD succeeds; false on time-out
wait_for() {
	n=$(($1 * 10))
	shift
	while [ $n -gt 0 ]; do
		"$@" && return 0
		sleep 0.1
		n=$((n - 1))
	done
	return 1
}
active() { [ "$(prop ActiveState)" = active ]; }
substate() { [ "$(prop SubState)" = "$1" ]; }
journal() { journalctl -b -q -o cat -u $U >/tmp/journal.txt 2>&1; grep -q "$1" /tmp/journal.txt; }
# comedi_test loops AO back to AI on the same channel: volts on AO 0 and 1
ao() { $PEEK /dev/comedi0 0 1 | awk '{ printf "%s ", $3 }'; }
at0V() { $PEEK /dev/comedi0 0 1 | awk '{ v = $3 < 0 ? -$3 : $3; if (v > 0.001) bad = 1 } END { exit bad }'; }
echo "VMTEST BOOT $(now)"

# the package, as an operator installs it (no network: its Depends are in the image)
cd /flexrig-test
if DEBIAN_FRONTEND=noninteractive apt-get install -y ./flexrig_*.deb >/tmp/apt 2>&1 &&
	dpkg-query -W -f='${Status} ${Version}' flexrig >/tmp/dpkg 2>&1 &&
	grep -q '^install ok installed ' /tmp/dpkg; then
	ok apt-install
	echo "VMTEST NOTE installed $(cat /tmp/dpkg)"
else
	bad apt-install "apt-get install ./flexrig_*.deb" /tmp/apt
fi
cd /
# enabled, as Debian's packages are, but not started: rig.yaml comes first
[ "$(systemctl is-enabled $U 2>&1)" = enabled ] && [ "$(prop ActiveState)" = inactive ] &&
	ok deb-enabled-not-started ||
	bad deb-enabled-not-started "is-enabled $(systemctl is-enabled $U 2>&1), $(prop ActiveState)"
[ "$(systemctl is-enabled flexrig-web.service 2>&1)" = disabled ] && ok deb-web-not-enabled ||
	bad deb-web-not-enabled "flexrig-web.service is $(systemctl is-enabled flexrig-web.service 2>&1)"
[ "$(flexrig --version)" = "flexrig $(dpkg-query -W -f='${Version}' flexrig)" ] &&
	[ "$(flexrigd --version)" = "flexrigd $(dpkg-query -W -f='${Version}' flexrig)" ] &&
	ok deb-version || bad deb-version "$(flexrig --version), $(flexrigd --version), package $(cat /tmp/dpkg)"
systemctl start $U

# what the package + start made: the user, the device group, the unit, READY
id flexrig >/tmp/id 2>&1 && ok sysusers-user || bad sysusers-user "no user flexrig" /tmp/id
# the postinst's udev trigger is handled asynchronously
comedi_group() { [ "$(stat -c %G /dev/comedi0 2>&1)" = flexrig ]; }
wait_for 10 comedi_group && ok udev-comedi-group ||
	bad udev-comedi-group "/dev/comedi0 is $(stat -c '%a %U:%G' /dev/comedi0 2>&1)"
[ "$(stat -c '%a %G' /var/lib/flexrig/experiments 2>&1)" = "2775 flexrig" ] && ok tmpfiles-experiments ||
	bad tmpfiles-experiments "$(stat -c '%a %U:%G' /var/lib/flexrig/experiments 2>&1)"
systemd-analyze verify --man=no /lib/systemd/system/$U >/tmp/verify 2>&1 && [ ! -s /tmp/verify ] &&
	ok unit-verify || bad unit-verify "systemd-analyze verify" /tmp/verify
if wait_for 60 active; then
	ok service-ready
else
	bad service-ready "$(prop ActiveState)/$(prop SubState)" /tmp/journal.txt
fi
# under emulation the guest's ticks may overrun at boot, and the installed
# rig.yaml's supervisor then trips the idle loop (0 V) on overruns: that
# STATUS is right too (timing in an emulated guest is coarse: wake-ups up
# to 3 ms late at a 10 ms period; docs/hal.md, "What the VM relies on")
case "$(prop StatusText)" in
"idle, outputs at 0 V: loop tick"*) ok service-status-idle ;;
"tripped: supervisor: "*" ticks in a row overran the 10 ms period (outputs at 0 V; "*)
	echo "VMTEST NOTE the idle loop tripped on overruns under emulation: $(prop StatusText)"
	ok service-status-idle ;;
*) bad service-status-idle "StatusText '$(prop StatusText)'" ;;
esac
[ "$(stat -c '%a %U %G' /run/flexrig/flexrigd.sock 2>&1)" = "660 flexrig flexrig" ] && ok socket-0660-flexrig ||
	bad socket-0660-flexrig "$(stat -c '%a %U %G' /run/flexrig/flexrigd.sock 2>&1)"
# the RT thread alone at SCHED_FIFO 80, the rest of the threads normal
pid=$(prop MainPID)
pol=$(for t in /proc/$pid/task/*; do awk '{ print $41 "/" $40 }' $t/stat; done | sort | uniq -c | tr '\n' ' ')
# policy 1 = SCHED_FIFO, rt_priority 80; the main thread is the RT thread
[ "$(awk '{ print $41 "/" $40 }' /proc/$pid/stat)" = "1/80" ] && ok rt-thread-fifo80 ||
	bad rt-thread-fifo80 "policy/priority per thread: $pol"

# the comedi_test rig: the installed rig.yaml with the card's backend
# (single-ended AI, no counters; nothing moves, so no staleness or overrun trips)
S="--set backend.type=comedi --set backend.comedi.ai.0.aref=ground --set backend.comedi.ai.1.aref=ground
--set backend.comedi.encoders.0.counting=none --set backend.comedi.encoders.1.counting=none"
flexrig check --schema | grep -q 'safety.stale_s' &&
	S="$S --set safety.stale_s=0 --set safety.max_consecutive_overruns=0"
# comedi_test's AI is a waveform, not a gauge at rest: no start would find
# the arm still (loop.rest_*)
flexrig check --schema | grep -q 'loop.rest_deflection_m' &&
	S="$S --set loop.rest_deflection_m=10 --set loop.rest_rate_rad_per_s=1e4"
cp $ETC/rig.yaml /tmp/rig.sim.yaml
flexrig check $ETC/rig.yaml $S >/tmp/check 2>&1 || bad comedi-rig "flexrig check" /tmp/check
tail -n +2 /tmp/check >/tmp/rig.comedi.yaml
cp /tmp/rig.comedi.yaml $ETC/rig.yaml
t=$(now)
systemctl restart $U
if wait_for 60 active; then
	ok comedi-ready
	echo "VMTEST TIME restart to READY on comedi_test $(awk -v a="$t" -v b="$(now)" 'BEGIN { printf "%.1f", b - a }') s"
else
	journal x
	bad comedi-ready "$(prop ActiveState)/$(prop SubState)" /tmp/journal.txt
fi

# an experiment, as a member of group flexrig would start it
X=/var/lib/flexrig/experiments
cp /tmp/rig.comedi.yaml $X/paper.yaml
flexrig start --wait $X/paper.yaml >/tmp/start 2>&1 && grep -q 'paper: completed, 500 ticks' /tmp/start &&
	ok experiment-completed || bad experiment-completed "flexrig start --wait" /tmp/start
d=$(ls -d /var/lib/flexrig/runs/paper-* 2>/dev/null | head -1)
[ -n "$d" ] && grep -q '"end_reason": *"completed"' "$d/summary.json" && [ "$(stat -c %U "$d")" = flexrig ] &&
	ok experiment-run-dir || bad experiment-run-dir "no completed run in /var/lib/flexrig/runs ($d)"

# kill -9 while the card holds 2 V / -1 V: ExecStopPost puts AO at 0 V
# before the restart (RestartSec=2s), then the unit is back
H="--set profile.joints.0.type=segments --set profile.joints.0.points=[[0,2],[100,2]]
--set profile.joints.1.type=segments --set profile.joints.1.points=[[0,-1],[100,-1]]
--set loop.duration_s=60"
flexrig check $X/paper.yaml $H | tail -n +2 >$X/hold.yaml
flexrig start $X/hold.yaml >/tmp/start 2>&1 || bad kill9 "flexrig start hold" /tmp/start
sleep 1
held=$(ao)
n0=$(prop NRestarts)
pid=$(prop MainPID)
[ "${pid:-0}" -gt 0 ] && kill -9 "$pid" # MainPID 0 (not running) would be this process group
if wait_for 10 substate auto-restart; then
	after=$(ao)
	if echo "$held" | grep -Eq '^2\.0[0-9]* -(0\.99|1\.00)' && at0V; then
		ok kill9-execstoppost-0V
	else
		bad kill9-execstoppost-0V "AO held '$held' before kill -9, '$after' after ExecStopPost"
	fi
else
	bad kill9-execstoppost-0V "no auto-restart after kill -9: $(prop ActiveState)/$(prop SubState)"
fi
journal 'flexrig safe: outputs at 0 V' && journal "Failed with result 'signal'" && ok kill9-journal ||
	bad kill9-journal "no safe line or signal result" /tmp/journal.txt
if wait_for 30 active && [ "$(prop NRestarts)" = $((n0 + 1)) ] && [ "$(prop MainPID)" != "$pid" ]; then
	ok kill9-restarted
else
	bad kill9-restarted "$(prop ActiveState), NRestarts $n0 -> $(prop NRestarts)"
fi
at0V && ok restarted-idle-0V || bad restarted-idle-0V "AO $(ao)"

# a stalled RT loop (sim rig whose reads block after 3 s): no pings, a
# "stalled" STATUS, then the watchdog's SIGABRT and a restart
flexrig check /tmp/rig.sim.yaml --set backend.sim.fault_stall_after_s=3 $(flexrig check --schema |
	grep -q safety.stale_s && echo --set safety.max_consecutive_overruns=0) | tail -n +2 >$ETC/rig.yaml
systemctl restart $U
wait_for 60 active || bad watchdog "the sim rig did not come up" /tmp/journal.txt
n0=$(prop NRestarts)
t=$(now)
seen=""
if wait_for 30 journal 'Watchdog timeout'; then
	echo "VMTEST TIME stall at 3 s to watchdog kill $(awk -v a="$t" -v b="$(now)" 'BEGIN { printf "%.1f", b - a }') s after READY"
	ok watchdog-timeout
else
	bad watchdog-timeout "no watchdog timeout within 30 s" /tmp/journal.txt
fi
# after SIGABRT (and TimeoutAbortSec) and ExecStopPost
wait_for 30 journal "Failed with result 'watchdog'" && ok watchdog-result ||
	bad watchdog-result "no result 'watchdog'" /tmp/journal.txt
# the stall's STATUS, as `systemctl status` shows it, on the next round
wait_for 30 active
wait_for 10 sh -c "systemctl show -p StatusText --value $U | grep -q '^stalled: no tick for'" &&
	ok status-stalled || bad status-stalled "StatusText '$(prop StatusText)'"
[ "$(prop NRestarts)" -gt "$n0" ] 2>/dev/null && ok watchdog-restarted ||
	bad watchdog-restarted "NRestarts $n0 -> $(prop NRestarts)"
# the sim rig, without the overrun trip that emulation's timing sets off
flexrig check /tmp/rig.sim.yaml $(flexrig check --schema | grep -q safety.stale_s &&
	echo --set safety.max_consecutive_overruns=0) | tail -n +2 >$ETC/rig.yaml
systemctl restart $U
wait_for 60 active || bad web-metrics "the sim rig did not come up" /tmp/journal.txt

# flexrig-web.service: its own user in group flexrig reaches the socket and
# serves the daemon's metrics on 127.0.0.1:8080 (bash's /dev/tcp: no curl here)
metrics() {
	bash -c 'exec 3<>/dev/tcp/127.0.0.1/8080 && printf "GET /metrics HTTP/1.0\r\nHost: localhost\r\n\r\n" >&3 &&
		cat <&3' >/tmp/metrics 2>&1 && grep -q '^flexrig_up 1' /tmp/metrics
}
systemctl start flexrig-web.service
if wait_for 30 metrics && grep -Eq '^flexrig_daemon_state\{state="(idle|tripped)"\} 1' /tmp/metrics; then
	# (tripped: on overruns under emulation, as above)
	ok web-metrics
	echo "VMTEST NOTE $(grep '^flexrig_loop_ticks_total' /tmp/metrics), $(grep '^flexrig_build_info{component="flexrigd"' /tmp/metrics)"
else
	journalctl -b -q -o cat -u flexrig-web.service >/tmp/webjournal.txt 2>&1
	bad web-metrics "no flexrig_up 1 from flexrig-web.service" /tmp/metrics /tmp/webjournal.txt
fi
[ "$(systemctl show -p ActiveState --value flexrig-web.service)" = active ] && ok web-active ||
	bad web-active "flexrig-web.service $(systemctl show -p ActiveState --value flexrig-web.service)"
systemctl stop flexrig-web.service $U

# remove keeps the runs; purge removes the state, and the units are gone
DEBIAN_FRONTEND=noninteractive apt-get remove -y flexrig >/tmp/apt 2>&1 && [ ! -e /usr/bin/flexrigd ] &&
	[ -n "$(ls -d /var/lib/flexrig/runs/paper-* 2>/dev/null)" ] && ok deb-remove-keeps-runs ||
	bad deb-remove-keeps-runs "after apt-get remove: $(ls /var/lib/flexrig/runs 2>&1)" /tmp/apt
DEBIAN_FRONTEND=noninteractive apt-get purge -y flexrig >/tmp/apt 2>&1 && [ ! -e /var/lib/flexrig ] &&
	[ ! -e $ETC/rig.yaml ] && [ ! -e /lib/systemd/system/$U ] && ok deb-purge ||
	bad deb-purge "after apt-get purge: $(ls -la /var/lib/flexrig $ETC 2>&1)" /tmp/apt
echo "VMTEST DONE $(now)"
