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
if DEBIAN_FRONTEND=noninteractive apt-get install -y ./flexrig_*.deb ./python3-flexrig_*.deb \
	>/tmp/apt 2>&1 && dpkg-query -W -f='${Status} ${Version}' flexrig >/tmp/dpkg 2>&1 &&
	grep -q '^install ok installed ' /tmp/dpkg &&
	[ "$(dpkg-query -W -f='${Status} ${Version}' python3-flexrig 2>&1)" = "install ok installed $(dpkg-query -W -f='${Version}' flexrig)" ]; then
	ok apt-install
	echo "VMTEST NOTE installed $(cat /tmp/dpkg), python3-flexrig too"
else
	bad apt-install "apt-get install ./flexrig_*.deb ./python3-flexrig_*.deb" /tmp/apt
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

# flexrig report on DIR: metrics.json and report.html written (the image
# has no gnuplot-nox, a Recommends: the page then says it has no figures
# and the command exits 1 naming gnuplot)
report_ok() {
	flexrig report "$1" >/tmp/comm.rep 2>&1
	rc=$?
	[ -s "$1/metrics.json" ] && [ -s "$1/report.html" ] &&
		{ [ $rc -eq 0 ] || { [ $rc -eq 1 ] && grep -q 'cannot run gnuplot' /tmp/comm.rep; }; }
}
# flexrig commission on the card in real time, with the service stopped
# (it needs the rig to itself) and each experiment's supervisor armed:
# comedi_test moves no arm (no counters), so after its 30 s of excitation
# it is refused, saying so (exit 65), the outputs are at 0 V, and the
# experiments it ran are readable run directories
systemctl stop $U
t=$(now)
flexrig commission /tmp/rig.comedi.yaml --out /tmp/comm --quiet >/tmp/comm.out 2>&1
rc=$?
echo "VMTEST TIME commission on comedi_test, 30 s of excitation: $(awk -v a="$t" -v b="$(now)" 'BEGIN { printf "%.1f", b - a }') s"
[ $rc -eq 65 ] && grep -q 'the backend is not moving the arm' /tmp/comm.out && at0V &&
	grep -q '"status": *"refused"' /tmp/comm/commission.json &&
	grep -q '"clock": *"real"' /tmp/comm/excite-joint1/summary.json && report_ok /tmp/comm/excite-joint1 &&
	ok commission-comedi-refused ||
	bad commission-comedi-refused "exit $rc, AO $(ao)" /tmp/comm.out /tmp/comm.rep
systemctl start $U
wait_for 60 active || bad commission-comedi-refused "the service did not come back" /tmp/journal.txt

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
systemctl stop flexrig-web.service

# An unprivileged member of group flexrig (useradd -G flexrig, as
# docs/service.md adds one) against the service user's daemon: the
# member's files are opened by the member and passed as descriptors
# (docs/socket.md, "Files"); the daemon, user flexrig, runs what the
# member can read and writes only where the member could.  The daemon's
# rig is config/paper-lqr.yaml's (a closed loop, for the plugin below).
M=/home/member
useradd -m -s /bin/sh -G flexrig member >/tmp/useradd 2>&1 || bad member-user "useradd" /tmp/useradd
chmod 700 $M
as_member() { (cd $M && setpriv --reuid=member --regid=member --init-groups \
	env HOME=$M USER=member LOGNAME=member PATH=/usr/bin:/bin "$@"); }
SVC="--set output.dir=/var/lib/flexrig/runs --set daemon.socket_path=/run/flexrig/flexrigd.sock
--set daemon.group=flexrig --set loop.priority=80 --set safety.max_consecutive_overruns=0"
flexrig check $ETC/examples/paper-lqr.yaml $SVC >/tmp/check 2>&1 || bad member-rig "flexrig check" /tmp/check
tail -n +2 /tmp/check >$ETC/rig.yaml
systemctl restart $U
wait_for 60 active || { journal x; bad member-rig "the LQR sim rig did not come up" /tmp/journal.txt; }
cp $ETC/rig.yaml $M/mine.yaml
chown member:member $M/mine.yaml
chmod 600 $M/mine.yaml
# its own 0600 file in its 0700 home; the run where the service's runs go
as_member flexrig start --wait mine.yaml --set loop.duration_s=3 >/tmp/m 2>&1 &&
	grep -q 'completed' /tmp/m && grep -q 'into /var/lib/flexrig/runs/paper-lqr-' /tmp/m &&
	ok member-own-0600-file || bad member-own-0600-file "flexrig start --wait mine.yaml" /tmp/m
# --out into its own group-writable directory (inside the 0700 home: the
# daemon writes through the directory it was passed, not a path)
mkdir $M/shared
chown member:flexrig $M/shared
chmod 2770 $M/shared
as_member flexrig start --wait mine.yaml --set loop.duration_s=0.5 --out shared/r1 >/tmp/m 2>&1 &&
	[ "$(stat -c %U $M/shared/r1/summary.json 2>&1)" = flexrig ] &&
	grep -q '"end_reason": *"completed"' $M/shared/r1/summary.json &&
	ok member-out-own-dir || bad member-out-own-dir "--out shared/r1: $(ls -l $M/shared/r1 2>&1)" /tmp/m
# nothing where the member may not write: root's home, the daemon's own state
as_member flexrig start mine.yaml --set loop.duration_s=0.5 --out /root/r2 >/tmp/m 2>&1
rc1=$?
as_member flexrig start mine.yaml --set loop.duration_s=0.5 --out /var/lib/flexrig/r3 >/tmp/m2 2>&1
rc2=$?
[ $rc1 -ne 0 ] && [ $rc2 -ne 0 ] && [ ! -e /root/r2 ] && [ ! -e /var/lib/flexrig/r3 ] &&
	ok member-out-refused ||
	bad member-out-refused "exit $rc1 and $rc2; $(ls -d /root/r2 /var/lib/flexrig/r3 2>&1)" /tmp/m /tmp/m2
# no byte of a file the member cannot read: a symlink to /etc/shadow, and a
# start by path from a client of its own (the daemon opens no client's path)
ln -s /etc/shadow $M/shadow.yaml
as_member flexrig start shadow.yaml >/tmp/m 2>&1
rc=$?
as_member python3 -c '
import socket
s = socket.socket(socket.AF_UNIX)
s.settimeout(10)
s.connect("/run/flexrig/flexrigd.sock")
s.sendall(b"{\"cmd\":\"start\",\"file\":\"/etc/shadow\"}\n")
print(s.recv(65536).decode())' >/tmp/m2 2>&1
[ $rc -ne 0 ] && ! grep -q 'root:' /tmp/m /tmp/m2 && grep -q '"ok": *false' /tmp/m2 &&
	grep -q descriptor /tmp/m2 && ok member-no-foreign-bytes ||
	bad member-no-foreign-bytes "start of a link to /etc/shadow exit $rc; a path-based start:" /tmp/m /tmp/m2
# docs/python.md's first snippet, as written, with the installed package
# (no PYTHONPATH) and the service's socket (no FLEXRIG_SOCKET); its
# config/paper.yaml is the member's copy of the rig the daemon drives
mkdir -p $M/snip/config
cp /flexrig-test/python-snippet.py $M/snip/
cp $ETC/rig.yaml $M/snip/config/paper.yaml
chown -R member:member $M/snip
as_member sh -c 'cd snip && python3 python-snippet.py' >/tmp/m 2>&1 &&
	as_member python3 -c 'import flexrig; print(flexrig.__file__)' >/tmp/m2 2>&1 &&
	grep -q '^/usr/lib/python3/dist-packages/flexrig/' /tmp/m2 && ok python-snippet ||
	bad python-snippet "$(cat /flexrig-test/python-snippet.where) as the member" /tmp/m /tmp/m2
# a control plugin built against the installed header (docs/controllers.md):
# refused from the member's home, run by the service once root installs it
as_member cc -shared -fPIC -O2 -Wall -I/usr/include/flexrig -o lqr_mine.so \
	/usr/share/doc/flexrig/examples/controllers/lqr.c >/tmp/m 2>&1 && ok plugin-build ||
	bad plugin-build "cc -shared -fPIC -I/usr/include/flexrig .../lqr.c" /tmp/m
P="--set control.type=plugin --set loop.duration_s=2"
as_member flexrig start mine.yaml $P --set control.plugin.path=$M/lqr_mine.so >/tmp/m 2>&1
rc=$?
[ $rc -ne 0 ] && grep -q plugin_dirs /tmp/m && ok plugin-outside-refused ||
	bad plugin-outside-refused "a plugin in the member's home: exit $rc" /tmp/m
install -m 644 $M/lqr_mine.so $ETC/controllers/lqr_mine.so
as_member flexrig start --wait mine.yaml $P --set control.plugin.path=lqr_mine.so >/tmp/m 2>&1
d=$(sed -n 's/.* into \(\/[^ ]*\).*/\1/p' /tmp/m | head -1)
grep -q 'completed' /tmp/m && grep -q '"path": *"/etc/flexrig/controllers/lqr_mine.so"' "$d/summary.json" &&
	grep -q '"outputs_clamped": *0' "$d/summary.json" && ok plugin-service-run ||
	bad plugin-service-run "flexrig start --wait with control.plugin.path=lqr_mine.so ($d)" /tmp/m
systemctl stop $U

# remove keeps the runs; purge removes the state, and the units are gone
DEBIAN_FRONTEND=noninteractive apt-get remove -y flexrig >/tmp/apt 2>&1 && [ ! -e /usr/bin/flexrigd ] &&
	[ -n "$(ls -d /var/lib/flexrig/runs/paper-* 2>/dev/null)" ] && ok deb-remove-keeps-runs ||
	bad deb-remove-keeps-runs "after apt-get remove: $(ls /var/lib/flexrig/runs 2>&1)" /tmp/apt
DEBIAN_FRONTEND=noninteractive apt-get purge -y flexrig >/tmp/apt 2>&1 && [ ! -e /var/lib/flexrig ] &&
	[ ! -e $ETC/rig.yaml ] && [ ! -e /lib/systemd/system/$U ] && ok deb-purge ||
	bad deb-purge "after apt-get purge: $(ls -la /var/lib/flexrig $ETC 2>&1)" /tmp/apt
echo "VMTEST DONE $(now)"
