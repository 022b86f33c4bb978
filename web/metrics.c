/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * metrics.c - /metrics of `flexrig web`: the daemon's status reply as
 * Prometheus metrics.  Every value is one the daemon measured or counted;
 * a series with no value now (the observer error with no experiment
 * running, anything of a daemon not connected) is left out, never 0.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "version.h"
#include "web/metrics.h"

struct mw {
	FILE *f;
	bool om; /* OpenMetrics 1.0: counter families without _total, info type, # EOF */
};

/* @s begins with @prefix */
static bool begins(const char *s, const char *prefix)
{
	return !strncmp(s, prefix, strlen(prefix));
}

/*
 * The trip reasons the daemon gives (daemon/supervise.c, daemon/loop.c),
 * told apart by their words, never their numbers or joints: every trip
 * of one kind is the same series.
 */
const char *metrics_trip_code(const char *reason)
{
	const char *r = reason + strlen("supervisor: ");

	if (begins(reason, "read: "))
		return "read_fault";
	if (begins(reason, "write: "))
		return "write_fault";
	if (begins(reason, "observer: "))
		return "observer_diverged";
	if (!begins(reason, "supervisor: "))
		return "other";
	if (strstr(r, " has not changed for "))
		return "sensor_frozen";
	if (begins(r, "hub "))
		return strstr(r, " turns at ") ? "rate_limit" : "angle_limit";
	if (begins(r, "link ") && strstr(r, " deflects "))
		return "deflection_limit";
	if (begins(r, "joint ") && strstr(r, " commanded "))
		return "command_limit";
	if (begins(r, "encoder ") && strstr(r, " jumped "))
		return "encoder_jump";
	if (begins(r, "the estimate diverged"))
		return "estimator_diverged";
	if (strstr(r, " overran "))
		return "overruns";
	return "other";
}

bool metrics_wants_openmetrics(const char *accept)
{
	const char *om, *text;

	if (!accept)
		return false;
	om = strstr(accept, "application/openmetrics-text");
	text = strstr(accept, "text/plain");
	/* Prometheus asks for both, OpenMetrics first and weighted higher */
	return om && (!text || om < text);
}

/* @v as a label value: backslash, double quote and newline escaped */
static void label_value(FILE *f, const char *v)
{
	for (; *v; v++) {
		if (*v == '\\' || *v == '"')
			fputc('\\', f);
		if (*v == '\n') {
			fputs("\\n", f);
			continue;
		}
		fputc(*v, f);
	}
}

/* HELP and TYPE of family @base; @type "counter", "gauge", "summary" or "info" */
static void family(struct mw *m, const char *base, const char *type, const char *help)
{
	const char *suffix = "";

	if (!m->om && !strcmp(type, "counter"))
		suffix = "_total";
	if (!m->om && !strcmp(type, "info")) {
		suffix = "_info";
		type = "gauge";
	}
	fprintf(m->f, "# HELP %s%s %s\n# TYPE %s%s %s\n", base, suffix, help, base, suffix, type);
}

/* One sample: NAME{LABEL="VALUE"} V; @label NULL for none. */
static void sample(struct mw *m, const char *name, const char *label, const char *value, double v)
{
	fputs(name, m->f);
	if (label) {
		fprintf(m->f, "{%s=\"", label);
		label_value(m->f, value);
		fputs("\"}", m->f);
	}
	/* integers (counters, ticks, bytes) exactly, the rest to 10 digits */
	if (v == (double)(long long)v && v < 9.007199254740992e15 && v > -9.007199254740992e15)
		fprintf(m->f, " %lld\n", (long long)v);
	else
		fprintf(m->f, " %.10g\n", v);
}

/* The number at @path ("a.b.c", or "a.b[1]") of @o; false if it is not there. */
static bool num(const json_t *o, const char *path, double *out)
{
	char buf[128], *p, *save = NULL;

	snprintf(buf, sizeof(buf), "%s", path);
	for (p = strtok_r(buf, ".", &save); p && o; p = strtok_r(NULL, ".", &save)) {
		char *br = strchr(p, '[');
		if (br) {
			*br = '\0';
			o = json_array_get(json_object_get(o, p), (size_t)atoi(br + 1));
		} else {
			o = json_object_get(o, p);
		}
	}
	if (!json_is_number(o))
		return false;
	*out = json_number_value(o);
	return true;
}

static void gauge(struct mw *m, const json_t *o, const char *name, const char *path, double scale,
		  const char *help)
{
	double v;

	if (!num(o, path, &v))
		return;
	family(m, name, "gauge", help);
	sample(m, name, NULL, NULL, v * scale);
}

static void counter(struct mw *m, const json_t *o, const char *base, const char *path,
		    const char *help)
{
	char name[128];
	double v;

	if (!num(o, path, &v))
		return;
	family(m, base, "counter", help);
	snprintf(name, sizeof(name), "%s_total", base);
	sample(m, name, NULL, NULL, v);
}

/* A summary from the loop's own quantiles (ns), and its sum (ns) and count. */
static void summary(struct mw *m, const json_t *st, const char *base, const char *q_obj,
		    const char *sum_key, const char *help, const char *max_help)
{
	char path[96], name[128];
	double p50, p99, max, sum, count;

	snprintf(path, sizeof(path), "%s.p50", q_obj);
	if (!num(st, path, &p50))
		return;
	snprintf(path, sizeof(path), "%s.p99", q_obj);
	if (!num(st, path, &p99))
		return;
	snprintf(path, sizeof(path), "histograms.%s", sum_key);
	if (!num(st, path, &sum) || !num(st, "histograms.count", &count))
		return;
	family(m, base, "summary", help);
	sample(m, base, "quantile", "0.5", p50 * 1e-9);
	sample(m, base, "quantile", "0.99", p99 * 1e-9);
	snprintf(name, sizeof(name), "%s_sum", base);
	sample(m, name, NULL, NULL, sum * 1e-9);
	snprintf(name, sizeof(name), "%s_count", base);
	sample(m, name, NULL, NULL, count);
	snprintf(path, sizeof(path), "%s.max", q_obj);
	if (num(st, path, &max)) {
		/* base ends in _seconds: ..._seconds_max_seconds would read badly */
		snprintf(name, sizeof(name), "%.*s_max_seconds", (int)(strlen(base) - 8), base);
		family(m, name, "gauge", max_help);
		sample(m, name, NULL, NULL, max * 1e-9);
	}
}

/* A pair [joint 1, joint 2] as two samples labelled @label="1", "2". */
static void pair(struct mw *m, const json_t *o, const char *name, const char *key,
		 const char *label, const char *help)
{
	double v[2];
	char path[96];

	for (int j = 0; j < 2; j++) {
		snprintf(path, sizeof(path), "%s[%d]", key, j);
		if (!num(o, path, &v[j]))
			return;
	}
	family(m, name, "gauge", help);
	sample(m, name, label, "1", v[0]);
	sample(m, name, label, "2", v[1]);
}

static void daemon_metrics(struct mw *m, const json_t *st)
{
	static const char *const states[] = {"idle", "running", "stopping", "tripped"};
	static const char *const ends[] = {"completed", "stopped", "safe", "fault", "shutdown"};
	const char *state = json_string_value(json_object_get(st, "state"));
	const char *s;
	const json_t *exp = json_object_get(st, "experiment");
	double v;

	family(m, "flexrig_daemon_state", "gauge",
	       "1 for the state the daemon's loop is in (idle, running, stopping, tripped), 0 "
	       "for the others");
	for (size_t i = 0; i < sizeof(states) / sizeof(states[0]); i++)
		sample(m, "flexrig_daemon_state", "state", states[i],
		       state && !strcmp(state, states[i]));
	counter(m, st, "flexrig_loop_ticks", "loop_tick", "Loop ticks since the daemon started");
	counter(m, st, "flexrig_loop_overruns", "overruns",
		"Ticks that overran the loop period since the daemon started");
	gauge(m, st, "flexrig_loop_period_seconds", "period_s", 1, "The loop's period");
	summary(m, st, "flexrig_loop_wakeup_latency_seconds", "latency_ns", "latency_sum_ns",
		"Wake-up latency of the loop's ticks (how late each woke), over the daemon's life; "
		"quantiles from the loop's own histogram, refreshed every 50 ticks",
		"Largest wake-up latency since the daemon started");
	summary(m, st, "flexrig_loop_tick_work_seconds", "compute_ns", "compute_sum_ns",
		"Work of each tick (HAL read, profiles, write, observer), over the daemon's life; "
		"quantiles from the loop's own histogram, refreshed every 50 ticks",
		"Longest tick work since the daemon started");
	counter(m, st, "flexrig_trips", "trips",
		"Times the rig tripped (outputs to 0 V until reset)");
	s = json_string_value(json_object_get(st, "last_trip_reason"));
	if (s) {
		family(m, "flexrig_last_trip", "info",
		       "The kind of the latest trip, one of a fixed set of codes (docs/web.md); "
		       "flexrig status gives its reason in words");
		sample(m, "flexrig_last_trip_info", "code", metrics_trip_code(s), 1);
	}
	counter(m, st, "flexrig_experiments_started", "experiments_started",
		"Experiments the daemon's loop accepted");
	if (json_is_object(json_object_get(st, "experiments_ended"))) {
		family(m, "flexrig_experiments_ended", "counter",
		       "Experiments ended, by how: completed, stopped, safe, fault (the rig "
		       "tripped), shutdown");
		for (size_t i = 0; i < sizeof(ends) / sizeof(ends[0]); i++) {
			char path[64];
			snprintf(path, sizeof(path), "experiments_ended.%s", ends[i]);
			if (num(st, path, &v))
				sample(m, "flexrig_experiments_ended_total", "end", ends[i], v);
		}
	}
	if (json_is_object(json_object_get(st, "records_dropped"))) {
		family(
		    m, "flexrig_records_dropped", "counter",
		    "Tick records dropped: run_log (the run's writer fell behind; summary.json's "
		    "dropped_records), subscribers (clients that read too slowly)");
		if (num(st, "records_dropped.run_log", &v))
			sample(m, "flexrig_records_dropped_total", "where", "run_log", v);
		if (num(st, "records_dropped.subscribers", &v))
			sample(m, "flexrig_records_dropped_total", "where", "subscribers", v);
	}
	gauge(m, st, "flexrig_control_clients", "clients.connected", 1,
	      "Clients connected to the daemon's socket");
	gauge(m, st, "flexrig_control_subscribers", "clients.subscribed", 1,
	      "Control-socket clients subscribed to the tick records");
	counter(m, st, "flexrig_control_bad_requests", "bad_requests",
		"Malformed, oversized or unknown request lines on the daemon's socket");
	gauge(m, st, "flexrig_daemon_resident_memory_bytes", "rss_bytes", 1,
	      "The daemon's resident set size");
	if (!json_is_object(exp))
		return; /* no experiment: no observer error, rather than a 0 nobody measured */
	s = json_string_value(json_object_get(exp, "name"));
	if (s) {
		family(m, "flexrig_experiment", "info", "The running experiment, by name");
		sample(m, "flexrig_experiment_info", "name", s, 1);
	}
	gauge(m, exp, "flexrig_experiment_tick", "tick", 1,
	      "Ticks of the running experiment so far");
	gauge(m, exp, "flexrig_experiment_ticks_planned", "ticks", 1,
	      "Planned ticks of the running experiment");
	pair(m, exp, "flexrig_observer_angle_error_rms_radians", "rms_angle_error_rad", "joint",
	     "RMS of hub angle minus model, per joint, over the running experiment");
	pair(m, exp, "flexrig_observer_angle_error_max_radians", "max_angle_error_rad", "joint",
	     "Largest |hub angle minus model|, per joint, over the running experiment");
	pair(m, exp, "flexrig_observer_deflection_error_rms_meters", "rms_deflection_error_m",
	     "link", "RMS of gauge deflection minus model, per link, over the running experiment");
	pair(m, exp, "flexrig_observer_deflection_error_max_meters", "max_deflection_error_m",
	     "link",
	     "Largest |gauge deflection minus model|, per link, over the running experiment");
}

static void web_metrics(struct mw *m, const json_t *feed)
{
	double v;

	family(m, "flexrig_web_streams", "gauge", "Browser event streams open");
	sample(m, "flexrig_web_streams", NULL, NULL,
	       (double)json_array_size(json_object_get(feed, "streams")));
	counter(m, feed, "flexrig_web_records_received", "daemon.records",
		"Tick records flexrig web received from the daemon");
	family(m, "flexrig_web_records_lost", "counter",
	       "Tick records lost: upstream (loop ticks the daemon did not send flexrig web), "
	       "streams (events slow browser streams missed)");
	if (num(feed, "daemon.upstream_lost", &v))
		sample(m, "flexrig_web_records_lost_total", "where", "upstream", v);
	if (num(feed, "streams_lost", &v))
		sample(m, "flexrig_web_records_lost_total", "where", "streams", v);
	counter(m, feed, "flexrig_web_daemon_connects", "daemon.connects",
		"Times flexrig web connected to the daemon");
}

char *metrics_render(const json_t *status, const json_t *feed, bool openmetrics, size_t *len)
{
	struct mw m = {.om = openmetrics};
	char *text = NULL;
	const char *dv = json_string_value(json_object_get(status, "version"));

	m.f = open_memstream(&text, len);
	if (!m.f)
		return NULL;
	family(&m, "flexrig_up", "gauge",
	       "1 if flexrig web is connected to flexrigd and has its status, else 0 (and no "
	       "daemon series)");
	sample(&m, "flexrig_up", NULL, NULL, status != NULL);
	family(&m, "flexrig_build", "info",
	       "Versions: of flexrig web, and of the daemon it watches");
	fputs("flexrig_build_info{component=\"web\",version=\"", m.f);
	label_value(m.f, FLEXRIG_VERSION);
	fputs("\"} 1\n", m.f);
	if (dv) {
		fputs("flexrig_build_info{component=\"flexrigd\",version=\"", m.f);
		label_value(m.f, dv);
		fputs("\"} 1\n", m.f);
	}
	web_metrics(&m, feed);
	if (status)
		daemon_metrics(&m, status);
	if (m.om)
		fputs("# EOF\n", m.f);
	if (fclose(m.f)) {
		free(text);
		return NULL;
	}
	return text;
}
