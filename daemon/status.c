/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * status.c - what the socket thread reports of the loop and of itself:
 * the status reply, and the journal's lines on trips, resets and idle
 * overruns.  Reads only what the RT thread published.
 */
#include <inttypes.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "daemon/socket_internal.h"
#include "hal/clock.h"
#include "version.h"

/* Resident set size from /proc/self/statm (its second field, in pages); -1 if unknown. */
static int64_t rss_bytes(const struct sock *c)
{
	char buf[128];
	unsigned long long size, resident;
	ssize_t n = c->statm_fd >= 0 ? pread(c->statm_fd, buf, sizeof(buf) - 1, 0) : -1;

	if (n <= 0)
		return -1;
	buf[n] = '\0';
	if (sscanf(buf, "%llu %llu", &size, &resident) != 2)
		return -1;
	return (int64_t)resident * sysconf(_SC_PAGESIZE);
}

/* The loop's published status into @s, a start not yet taken counted as running. */
static void status_snapshot(struct sock *c, struct loop_status *s)
{
	struct exp *p;

	status_read(&c->loop->status, s);
	/*
	 * Started but not yet taken by the RT thread (at its next tick): it
	 * runs from the client's point of view.  @p stays valid while read:
	 * only this thread frees an experiment (sock_collect).
	 */
	p = atomic_load(&c->loop->pending);
	if (s->state == LOOP_IDLE && p) {
		s->state = LOOP_RUNNING;
		snprintf(s->exp_name, sizeof(s->exp_name), "%s", p->cfg.name);
		snprintf(s->exp_dir, sizeof(s->exp_dir), "%s", p->log.dir);
		s->exp_tick = 0;
		s->exp_ticks = p->n_ticks;
		memset(s->err_rms, 0, sizeof(s->err_rms));
		memset(s->err_max, 0, sizeof(s->err_max));
	}
}

/* The loop's own figures: state, timing, the last record, version and backend. */
static json_t *loop_json(struct sock *c, const struct loop_status *s)
{
	json_t *o;

	o = json_pack("{s:b, s:s, s:I, s:f, s:I, s:{s:I, s:I, s:I}, s:o}", "ok", 1, "state",
		      loop_state_name(s->state), "loop_tick", (json_int_t)s->loop_tick, "period_s",
		      (double)c->loop->period_ns * 1e-9, "overruns", (json_int_t)s->overruns,
		      "latency_ns", "p50", (json_int_t)s->latency_p50_ns, "p99",
		      (json_int_t)s->latency_p99_ns, "max", (json_int_t)s->latency_max_ns, "last",
		      proto_record(&s->last));
	json_object_set_new(o, "version", json_string(FLEXRIG_VERSION));
	json_object_set_new(o, "backend", json_string(c->loop->hal.ops->name));
	/* the tick's work (read, profile, write, observer), as latency_ns is its wake-up */
	json_object_set_new(o, "compute_ns",
			    json_pack("{s:I, s:I, s:I}", "p50", (json_int_t)s->compute_p50_ns,
				      "p99", (json_int_t)s->compute_p99_ns, "max",
				      (json_int_t)s->compute_max_ns));
	/* sums over the loop's life, for rates and means (Prometheus summaries) */
	json_object_set_new(o, "histograms",
			    json_pack("{s:I, s:I, s:I}", "count", (json_int_t)s->hist_count,
				      "latency_sum_ns", (json_int_t)s->latency_sum_ns,
				      "compute_sum_ns", (json_int_t)s->compute_sum_ns));
	return o;
}

/*
 * The running experiment, if one runs.  Return: the records the run logs
 * missed, the collected experiments' and this one's.
 */
static uint64_t add_experiment(json_t *o, struct sock *c, const struct loop_status *s)
{
	uint64_t runlog_dropped = c->runlog_dropped;

	if (s->state != LOOP_RUNNING && s->state != LOOP_STOPPING)
		return runlog_dropped;
	json_object_set_new(o, "experiment",
			    json_pack("{s:s, s:s, s:I, s:I, s:[f,f], s:[f,f], s:[f,f], "
				      "s:[f,f], s:I}",
				      "name", s->exp_name, "dir", s->exp_dir, "tick",
				      (json_int_t)s->exp_tick, "ticks", (json_int_t)s->exp_ticks,
				      "rms_angle_error_rad", s->err_rms[0], s->err_rms[1],
				      "max_angle_error_rad", s->err_max[0], s->err_max[1],
				      "rms_deflection_error_m", s->err_rms[2], s->err_rms[3],
				      "max_deflection_error_m", s->err_max[2], s->err_max[3],
				      "dropped_records", (json_int_t)s->exp_dropped));
	/* not yet collected (a collected one is already in runlog_dropped) */
	if (!c->experiments || strcmp(s->exp_dir, c->last_dir))
		runlog_dropped += s->exp_dropped;
	return runlog_dropped;
}

/* What happened over the daemon's life: the trip, the experiments, the records lost. */
static void add_history(json_t *o, struct sock *c, const struct loop_status *s,
			uint64_t runlog_dropped)
{
	json_t *ended;

	if (s->state == LOOP_TRIPPED)
		json_object_set_new(o, "trip_reason", json_string(s->trip_reason));
	if (c->experiments)
		json_object_set_new(o, "last_experiment",
				    json_pack("{s:s, s:s, s:s}", "name", c->last_name, "dir",
					      c->last_dir, "end_reason", c->last_reason));
	json_object_set_new(o, "idle_overruns", json_integer((json_int_t)s->idle_overruns));
	json_object_set_new(o, "experiments", json_integer((json_int_t)c->experiments));
	json_object_set_new(o, "experiments_started", json_integer((json_int_t)c->started));
	ended = json_object();
	for (int k = EXP_DONE; k <= EXP_SHUTDOWN; k++)
		json_object_set_new(ended, exp_end_name(k), json_integer((json_int_t)c->ended[k]));
	json_object_set_new(o, "experiments_ended", ended);
	json_object_set_new(o, "records_dropped",
			    json_pack("{s:I, s:I}", "run_log", (json_int_t)runlog_dropped,
				      "subscribers", (json_int_t)c->records_dropped));
}

/* The daemon itself: its clients, its memory, the trips it saw, the bad lines it got. */
static void add_daemon(json_t *o, struct sock *c)
{
	int clients = 0, subscribers = 0;
	int64_t rss;

	for (int i = 0; i < SOCK_CLIENTS_MAX; i++) {
		clients += c->clients[i].fd >= 0;
		subscribers += c->clients[i].fd >= 0 && c->clients[i].subscribed;
	}
	json_object_set_new(
	    o, "clients", json_pack("{s:i, s:i}", "connected", clients, "subscribed", subscribers));
	rss = rss_bytes(c);
	json_object_set_new(o, "rss_bytes", rss >= 0 ? json_integer((json_int_t)rss) : json_null());
	json_object_set_new(o, "trips", json_integer((json_int_t)c->trips));
	if (c->trips)
		json_object_set_new(o, "last_trip_reason", json_string(c->last_trip));
	json_object_set_new(o, "bad_requests", json_integer((json_int_t)c->bad_requests));
}

json_t *status_json(struct sock *c)
{
	struct loop_status s;
	json_t *o;
	uint64_t runlog_dropped;

	status_snapshot(c, &s);
	o = loop_json(c, &s);
	runlog_dropped = add_experiment(o, c, &s);
	add_history(o, c, &s, runlog_dropped);
	add_daemon(o, c);
	return o;
}

/* The journal hears of every trip and reset, with the reason. */
void status_log_state(struct sock *c)
{
	int st = atomic_load(&c->loop->state);

	if (st == c->logged_state)
		return;
	if (st == LOOP_TRIPPED) {
		struct loop_status s;
		status_read(&c->loop->status, &s);
		fprintf(stderr, "flexrigd: tripped: %s; outputs at 0 V until `flexrig reset`\n",
			s.trip_reason);
		c->trips++;
		snprintf(c->last_trip, sizeof(c->last_trip), "%s", s.trip_reason);
	} else if (c->logged_state == LOOP_TRIPPED && st == LOOP_IDLE) {
		fprintf(stderr, "flexrigd: reset: the rig is idle and may move again\n");
	}
	c->logged_state = st;
}

/*
 * Overruns with no experiment running are no trip (the outputs are at
 * 0 V) but a sign of a loaded machine: logged, at most once a minute.
 */
void status_log_idle_overruns(struct sock *c)
{
	struct loop_status s;
	int64_t now = mono_ns();

	if (c->idle_log_ns && now - c->idle_log_ns < 60 * 1000000000LL)
		return;
	status_read(&c->loop->status, &s);
	if (s.idle_overruns == c->logged_idle_overruns)
		return;
	fprintf(stderr,
		"flexrigd: %" PRIu64 " ticks overran while idle (%" PRIu64 " in all; "
		"counted, no trip: nothing is driven)\n",
		s.idle_overruns - c->logged_idle_overruns, s.idle_overruns);
	c->logged_idle_overruns = s.idle_overruns;
	c->idle_log_ns = now;
}
