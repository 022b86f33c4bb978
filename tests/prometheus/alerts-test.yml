# alerts-test.yml - `promtool test rules` for docs/service.md's three
# alerts (tests/service/prometheus.sh extracts them into flexrig-alerts.yml
# beside this file): made-up series for two stations, one healthy, and
# each alert fires on the other when it should and not before.
rule_files:
  - flexrig-alerts.yml
evaluation_interval: 1m
tests:
  # rig2's daemon goes away at 3m; its flexrig web at 6m: both are "down"
  - interval: 1m
    input_series:
      - series: 'up{job="flexrig", instance="rig1:8080"}'
        values: '1x10'
      - series: 'flexrig_up{job="flexrig", instance="rig1:8080"}'
        values: '1x10'
      - series: 'up{job="flexrig", instance="rig2:8080"}'
        values: '1 1 1 1 1 1 0 0 0 0 0'
      - series: 'flexrig_up{job="flexrig", instance="rig2:8080"}'
        values: '1 1 1 0 0 0 _ _ _ _ _'
    alert_rule_test:
      - eval_time: 3m
        alertname: FlexrigDaemonDown
        exp_alerts: []
      - eval_time: 5m
        alertname: FlexrigDaemonDown
        exp_alerts:
          - exp_labels: {severity: critical, job: flexrig, instance: "rig2:8080"}
            exp_annotations:
              summary: "flexrig on rig2:8080 is down"
              description: "No status from flexrigd on rig2:8080 for 1 minute: the daemon or flexrig-web.service is not running."
      - eval_time: 8m
        alertname: FlexrigDaemonDown
        exp_alerts:
          - exp_labels: {severity: critical, job: flexrig, instance: "rig2:8080"}
            exp_annotations:
              summary: "flexrig on rig2:8080 is down"
              description: "No status from flexrigd on rig2:8080 for 1 minute: the daemon or flexrig-web.service is not running."
  # rig2 trips at 2m and is reset at 5m
  - interval: 1m
    input_series:
      - series: 'flexrig_daemon_state{job="flexrig", instance="rig1:8080", state="tripped"}'
        values: '0x8'
      - series: 'flexrig_daemon_state{job="flexrig", instance="rig2:8080", state="tripped"}'
        values: '0 0 1 1 1 0 0 0 0'
      - series: 'flexrig_last_trip_info{job="flexrig", instance="rig2:8080", code="angle_limit"}'
        values: '_ _ 1x6'
    alert_rule_test:
      - eval_time: 1m
        alertname: FlexrigTripped
        exp_alerts: []
      - eval_time: 3m
        alertname: FlexrigTripped
        exp_alerts:
          - exp_labels: {severity: warning, job: flexrig, instance: "rig2:8080", state: tripped,
                         code: angle_limit}
            exp_annotations:
              summary: "the rig on rig2:8080 tripped"
              description: "rig2:8080: angle_limit (`flexrig status` there says why). Outputs are at 0 V until `flexrig reset`."
      - eval_time: 6m
        alertname: FlexrigTripped
        exp_alerts: []
  # rig2 overruns 2 a minute from 0m: > 5 in 10 minutes from the first
  # full window on, then 10 more minutes before it fires
  - interval: 1m
    input_series:
      - series: 'flexrig_loop_overruns_total{job="flexrig", instance="rig1:8080"}'
        values: '3x40'
      - series: 'flexrig_loop_overruns_total{job="flexrig", instance="rig2:8080"}'
        values: '0+2x40'
    alert_rule_test:
      - eval_time: 10m
        alertname: FlexrigOverrunsRising
        exp_alerts: []
      - eval_time: 25m
        alertname: FlexrigOverrunsRising
        exp_alerts:
          - exp_labels: {severity: warning, job: flexrig, instance: "rig2:8080"}
            exp_annotations:
              summary: "the loop on rig2:8080 keeps overrunning"
              description: "rig2:8080: 20 overruns in 10 minutes; see docs/performance.md for tuning the PC."
