# SPDX-License-Identifier: GPL-3.0-or-later
# flexrig web's /metrics through the real thing: Debian's prometheus
# server on a scratch port of 127.0.0.1 (storage in the test's temp dir,
# 1 s scrapes, killed at the end and bounded by timeout) scrapes a
# `flexrig web` for flexrigd on the sim backend while an experiment runs.
# Asked through Prometheus's HTTP query API, the tick counter advances at
# the loop's rate; the experiment's tick offset in the loop is the one
# `flexrig status` shows; the observer error Prometheus stored equals the
# RMS of the run's own run.csv over the same ticks; the observer series
# are gone (not 0) once the experiment has ended, the completed counter
# has moved; a daemon with a tight deflection limit trips, and the trip's
# kind reaches FlexrigTripped's labels as a fixed code (a second trip of
# the kind is the same series); flexrig_up turns 0 when flexrigd
# shuts down.  promtool
# accepts the exposition (idle and running), docs/service.md's scrape
# config and alert rules, and the rules pass tests/prometheus/alerts-test.yml.
. tests/lib.sh

command -v prometheus >/dev/null && command -v promtool >/dev/null ||
	fail "no prometheus/promtool (tools/apt-packages.txt: prometheus)"
./flexrig web --help >/dev/null 2>&1 ||
	fail "flexrig web is not in this build (libmicrohttpd-dev and npm: tools/apt-packages.txt)"

# docs/service.md's two yaml blocks, by their first line
awk -v dir="$T" '
	/^```yaml$/ { getline l
		if (l == "# flexrig-alerts.yml") f = dir "/flexrig-alerts.yml"
		else if (l == "# prometheus.yml (excerpt)") f = dir "/prometheus-docs.yml"
		else next
		print l >f; next }
	/^```$/ { f = "" }
	f != "" { print >f }' docs/service.md
[ -s "$T/flexrig-alerts.yml" ] && [ -s "$T/prometheus-docs.yml" ] ||
	fail "docs/service.md lost its '# flexrig-alerts.yml' or '# prometheus.yml (excerpt)' block"
expect_exit 0 promtool check rules "$T/flexrig-alerts.yml"
expect_out 'SUCCESS: 3 rules found'
expect_exit 0 promtool check config "$T/prometheus-docs.yml"
cp tests/prometheus/alerts-test.yml "$T/"
expect_exit 0 promtool test rules "$T/alerts-test.yml"

S=$T/flexrigd.sock
wpid=""
ppid=""
trap 'kill $dpid $wpid $ppid 2>/dev/null; wait 2>/dev/null; rm -rf "$T"' EXIT
start_daemon config/paper.yaml --set loop.priority=80 --set safety.max_consecutive_overruns=0
./flexrig web --socket "$S" --listen 127.0.0.1:0 >"$T/web.log" 2>&1 &
wpid=$!
wait_until 5 grep -q '^flexrig web: http://' "$T/web.log"
W=$(sed -n 's|^flexrig web: http://\([^/]*\)/.*|\1|p' "$T/web.log")
[ -n "$W" ] || fail "flexrig web did not start: $(cat "$T/web.log")"

# the exposition as curl and promtool see it (the text format)
check_metrics() {
	curl -sfS -D "$T/headers" "http://$W/metrics" >"$T/metrics.txt" || fail "GET /metrics failed"
	grep -qi '^content-type: text/plain; version=0.0.4' "$T/headers" ||
		fail "/metrics content type: $(grep -i '^content-type' "$T/headers")"
	promtool check metrics <"$T/metrics.txt" >"$T/out" 2>&1 ||
		fail "promtool check metrics ($1): $(cat "$T/out")"
	[ ! -s "$T/out" ] || fail "promtool check metrics warns ($1): $(cat "$T/out")"
}
# up: flexrig web has reached flexrigd
up() { curl -sf "http://$W/metrics" | grep -q '^flexrig_up 1$'; }
wait_until 5 up
check_metrics idle
grep -q '^flexrig_daemon_state{state="idle"} 1$' "$T/metrics.txt" || fail "idle state: $(cat "$T/metrics.txt")"
grep -q '^flexrig_observer_' "$T/metrics.txt" && fail "observer error while idle: $(grep '^flexrig_observer_' "$T/metrics.txt")"
# read-only: nothing but GET and HEAD
code=$(curl -s -o /dev/null -w '%{http_code}' -X POST "http://$W/metrics")
[ "$code" = 404 ] || fail "POST /metrics answered $code"
# OpenMetrics when asked for, as Prometheus does
curl -sf -H 'Accept: application/openmetrics-text;version=1.0.0,text/plain;version=0.0.4;q=0.5' \
	"http://$W/metrics" >"$T/om.txt" || fail "GET /metrics (OpenMetrics) failed"
[ "$(tail -1 "$T/om.txt")" = "# EOF" ] && grep -q '^# TYPE flexrig_loop_ticks counter$' "$T/om.txt" ||
	fail "not OpenMetrics: $(head -5 "$T/om.txt") ... $(tail -1 "$T/om.txt")"

# Prometheus on a scratch port: a few tries in case one is taken
cat >"$T/prometheus.yml" <<EOF
global:
  scrape_interval: 1s
  scrape_timeout: 900ms
  evaluation_interval: 1s
rule_files:
  - $T/flexrig-alerts.yml
scrape_configs:
  - job_name: flexrig
    static_configs:
      - targets: ['$W']
EOF
# ready_or_gone: $P set once Prometheus answers on $port, or it has exited
ready_or_gone() {
	curl -sf "http://127.0.0.1:$port/-/ready" >/dev/null 2>&1 && P=127.0.0.1:$port && return 0
	gone "$ppid"
}
P=""
for try in 1 2 3 4 5; do
	port=$((20000 + ($$ * 7 + try * 7919) % 30000))
	ss -ltn "sport = :$port" | grep -q LISTEN && continue
	timeout 120 prometheus --config.file="$T/prometheus.yml" --storage.tsdb.path="$T/tsdb" \
		--web.listen-address="127.0.0.1:$port" --log.level=warn >"$T/prometheus.log" 2>&1 &
	ppid=$!
	wait_until 20 ready_or_gone
	[ -n "$P" ] && break
	kill $ppid 2>/dev/null
	wait $ppid 2>/dev/null
	ppid=""
done
[ -n "$P" ] || fail "prometheus did not come up: $(tail -5 "$T/prometheus.log")"

# q EXPR [TIME]: the instant query's first value, "" if none
q() {
	curl -sf "http://$P/api/v1/query" --data-urlencode "query=$1" ${2:+--data-urlencode "time=$2"} |
		jq -r '.data.result[0].value[1] // empty'
}
# qt EXPR: the timestamp of that value
qt() {
	curl -sf "http://$P/api/v1/query" --data-urlencode "query=$1" |
		jq -r '.data.result[0].value[0] // empty'
}
# has EXPR: EXPR has a value; none EXPR: it has none
has() { [ -n "$(q "$1")" ]; }
none() { [ -z "$(q "$1")" ]; }
# wait_q SECONDS EXPR: until EXPR has a value
wait_q() { wait_until "$1" has "$2"; }

wait_q 20 'flexrig_loop_ticks_total' || fail "no flexrig_loop_ticks_total in Prometheus: $(tail -5 "$T/prometheus.log")"
[ "$(q 'up{job="flexrig"}')" = 1 ] || fail "the scrape target is not up"
expect_exit 0 ./flexrig start config/paper.yaml --socket "$S" --set loop.duration_s=8
# two scrapes of the running experiment
wait_q 10 'flexrig_experiment_tick > 100' || fail "no running experiment in Prometheus"
sleep 1.5
ts=$(qt 'flexrig_experiment_tick')
loop=$(q 'flexrig_loop_ticks_total' "$ts")
tick=$(q 'flexrig_experiment_tick' "$ts")
rms1=$(q 'flexrig_observer_angle_error_rms_radians{joint="1"}' "$ts")
drms1=$(q 'flexrig_observer_deflection_error_rms_meters{link="1"}' "$ts")
rate=$(q 'rate(flexrig_loop_ticks_total[3s])' "$ts")
expect_exit 0 ./flexrig status --socket "$S"
cp "$T/out" "$T/status.txt"
[ -n "$loop" ] && [ -n "$tick" ] && [ -n "$rms1" ] && [ -n "$drms1" ] && [ -n "$rate" ] ||
	fail "a series is missing at $ts: loop '$loop' tick '$tick' rms '$rms1' defl '$drms1' rate '$rate'"
# advanced, at the loop's 100 ticks a second
awk -v r="$rate" 'BEGIN { exit !(r > 70 && r < 130) }' ||
	fail "rate(flexrig_loop_ticks_total) is $rate/s, expected about 100"
# flexrig status, a moment later: further on, at the same offset of the experiment in the loop
st_tick=$(sed -n 's/^flexrigd: running paper *(tick \([0-9]*\) of .*/\1/p' "$T/status.txt")
st_loop=$(sed -n 's/^loop: .*, tick \([0-9]*\), .*/\1/p' "$T/status.txt")
[ -n "$st_tick" ] && [ -n "$st_loop" ] || fail "cannot read flexrig status: $(cat "$T/status.txt")"
[ "$st_tick" -ge "$tick" ] || fail "flexrig status at tick $st_tick, behind Prometheus's $tick"
[ $((st_loop - st_tick)) -eq $((loop - tick)) ] ||
	fail "experiment offset in the loop: status $st_loop - $st_tick, Prometheus $loop - $tick"

# the observer error Prometheus stored is the run's own, over its first $tick ticks
wait_q 15 'flexrig_experiments_ended_total{end="completed"} == 1' ||
	fail "no completed experiment in Prometheus: $(q 'flexrig_experiments_ended_total')"
d=$(ls -d "$T"/runs/paper-* | head -1)
jq -e '.dropped_records == 0' "$d/summary.json" >/dev/null || fail "the run dropped records"
awk -F, -v n="$tick" -v p="$rms1" -v pd="$drms1" '
	/^#/ { next }
	!h { for (i = 1; i <= NF; i++) c[$i] = i; h = 1; next }
	k < n { a = $c["err_theta1_rad"]; b = $c["err_defl1_m"]; s += a * a; sd += b * b; k++ }
	END {
		r = sqrt(s / n); rd = sqrt(sd / n)
		printf "run.csv over %d ticks: %.10g rad, %.10g m; Prometheus %s rad, %s m\n", n, r, rd, p, pd
		exit !(r > 0 && (r - p < 1e-6 * r && p - r < 1e-6 * r) && (rd - pd < 1e-6 * rd && pd - rd < 1e-6 * rd))
	}' "$d/run.csv" >"$T/out" || fail "observer error differs: $(cat "$T/out")"
# no experiment: the observer series are gone, not 0
wait_until 5 none 'flexrig_observer_angle_error_rms_radians' ||
	fail "observer error still reported with no experiment: $(q 'flexrig_observer_angle_error_rms_radians')"
[ "$(q 'flexrig_daemon_state{state="idle"}')" = 1 ] || fail "not idle after the experiment"
[ "$(q 'flexrig_experiments_started_total')" = 1 ] || fail "experiments started: $(q 'flexrig_experiments_started_total')"
# the rules are loaded and evaluate
curl -sf "http://$P/api/v1/rules" | jq -e '[.data.groups[].rules[] | select(.health == "ok")] | length == 3' \
	>/dev/null || fail "rules not loaded: $(curl -sf "http://$P/api/v1/rules")"

# a trip: flexrigd again (flexrig web dials it by itself), link 1 limited
# to 1 mm, which the paper's move exceeds
expect_exit 0 ./flexrig shutdown --socket "$S"
wait $dpid
start_daemon --runs "$T/runs2" --log "$T/daemon2.log" config/paper.yaml --set loop.priority=80 \
	--set safety.max_consecutive_overruns=0 --set 'safety.deflection_limit_m=[0.001, 0.05]'
expect_exit 1 ./flexrig start config/paper.yaml --socket "$S" --wait
wait_q 10 'flexrig_daemon_state{state="tripped"} == 1' || fail "no tripped state in Prometheus"
expr='(flexrig_daemon_state{job="flexrig", state="tripped"} == 1) * on(job, instance) group_left(code) flexrig_last_trip_info'
code=$(curl -sf "http://$P/api/v1/query" --data-urlencode "query=$expr" | jq -r '.data.result[0].metric.code // empty')
./flexrig status --socket "$S" >"$T/out" 2>&1
[ "$code" = deflection_limit ] && grep -q 'supervisor: link 1 deflects' "$T/out" ||
	fail "trip code in Prometheus '$code', flexrig status: $(cat "$T/out")"
[ "$(q 'flexrig_trips_total')" = 1 ] && [ "$(q 'flexrig_experiments_ended_total{end="fault"}')" = 1 ] ||
	fail "trips $(q 'flexrig_trips_total'), fault endings $(q 'flexrig_experiments_ended_total{end="fault"}')"
check_metrics tripped
# alerts JQ-FILTER: one of Prometheus's alerts passes it ($r: the trip's code)
alerts() { curl -sf "http://$P/api/v1/alerts" | jq -e --arg r "$code" ".data.alerts[] | $1" >/dev/null; }
# shellcheck disable=SC2016 # $r is jq's
wait_until 5 alerts \
	'select(.labels.alertname == "FlexrigTripped" and .labels.code == $r and .state == "firing")' ||
	fail "FlexrigTripped is not firing: $(curl -sf "http://$P/api/v1/alerts")"
# a second trip of the kind, its reason's numbers other: the same series
expect_exit 0 ./flexrig reset --socket "$S"
wait_q 10 'flexrig_daemon_state{state="idle"} == 1' || fail "not idle in Prometheus after the reset"
expect_exit 1 ./flexrig start config/paper.yaml --socket "$S" --wait --set 'profile.joints[0].amplitude_V=-0.12'
wait_q 10 'flexrig_trips_total == 2' || fail "the second trip is not in Prometheus"
n=$(q 'count(count_over_time(flexrig_last_trip_info[10m]))')
[ "$n" = 1 ] || fail "$n flexrig_last_trip_info series after two trips of one kind, not 1"

# the daemon goes: flexrig_up 0, and FlexrigDaemonDown's condition holds
expect_exit 0 ./flexrig shutdown --socket "$S"
wait $dpid
wait_q 10 'flexrig_up == 0' || fail "flexrig_up did not turn 0 after shutdown"
[ -n "$(q 'up{job="flexrig"} == 0 or flexrig_up{job="flexrig"} == 0')" ] || fail "FlexrigDaemonDown's expression is empty"
[ -z "$(q 'flexrig_loop_ticks_total')" ] || fail "loop ticks still reported without a daemon"
# pending (its for: is a minute), from the next rule evaluation on
wait_until 5 alerts 'select(.labels.alertname == "FlexrigDaemonDown")' ||
	fail "FlexrigDaemonDown is not pending: $(curl -sf "http://$P/api/v1/alerts")"
check_metrics "no daemon"
