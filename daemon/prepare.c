/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * prepare.c - an experiment made ready before the RT thread takes it, and
 * undone after it hands it back: exp_prepare builds everything a tick
 * will touch (the observer, the profiles, the Kalman filter's and the
 * LQR's designs, the servos, the record ring, the run directory and its
 * writer), exp_finish drains the run log and frees it all; exp_check and
 * exp_print_design run the same designs for `flexrig check`.  All of it
 * is init-time (Context: init, non-RT): a tick never calls in here.
 */
#include <errno.h>
#include <math.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "config/errmsg.h"
#include "config/outfile.h"
#include "daemon/loop.h"
#include "model/shaping.h"

int exp_absolute_output_dir(struct cfg *c, char *err, size_t errlen)
{
	char cwd[CFG_PATH_MAX], abs[sizeof(c->output.dir)];

	if (c->output.dir[0] == '/')
		return 0;
	if (!getcwd(cwd, sizeof(cwd))) {
		errmsg(err, errlen, "output.dir %s: the working directory: %s", c->output.dir,
		       strerror(errno));
		return -errno;
	}
	if (snprintf(abs, sizeof(abs), "%s/%s", cwd, c->output.dir) >= (int)sizeof(abs)) {
		errmsg(err, errlen, "output.dir %s/%s: path too long", cwd, c->output.dir);
		return -ENAMETOOLONG;
	}
	memcpy(c->output.dir, abs, sizeof(abs));
	return 0;
}

int exp_default_dir(const char *parent, const char *name, char *out, size_t len, char *err,
		    size_t errlen)
{
	time_t now = time(NULL);
	struct tm tm;
	char stamp[32], base[CFG_NAME_MAX + 32];

	gmtime_r(&now, &tm);
	strftime(stamp, sizeof(stamp), "%Y%m%d-%H%M%S", &tm);
	snprintf(base, sizeof(base), "%s-%s", name, stamp);
	/* made here, by mkdir: two experiments started at once never share one */
	return outfile_mkdir_new(parent, base, out, len, err, errlen);
}

/*
 * The Kalman filter and the LQR of @e's config, on the design model
 * (the observer's, with control.lqr.payload_margin taken off the
 * payload); the LQR is checked on the observer itself.  Context: init.
 */
static int exp_design(struct exp *e, double period_s, char *err, size_t errlen)
{
	const struct cfg *c = &e->cfg;
	struct model *dm;
	int ret;

	e->kalman = c->estimator.type == CFG_ESTIMATOR_KALMAN;
	e->lqr = c->control.type == CFG_CONTROL_LQR;
	e->plugin = c->control.type == CFG_CONTROL_PLUGIN;
	if (!e->kalman)
		return 0;
	dm = malloc(sizeof(*dm));
	if (!dm) {
		errmsg(err, errlen, "out of memory for the design model");
		return -ENOMEM;
	}
	ret = lqg_design_model_init(dm, c, period_s, err, errlen);
	if (!ret)
		ret = estimator_init(&e->est, dm, c, period_s, err, errlen);
	if (!ret && e->lqr)
		ret = lqr_init(&e->lqr_ctl, &e->est.k, dm, &e->obs, c, err, errlen);
	if (!ret && e->plugin) {
		char why[CFG_ERR_MAX];

		/* the LQR a plugin may use: one the design refuses is just not there */
		ret = lqr_init(&e->lqr_ctl, &e->est.k, dm, &e->obs, c, why, sizeof(why));
		e->plugin_lqr = !ret;
		if (ret != -ENOMEM)
			ret = 0;
		else
			errmsg(err, errlen, "%s", why);
	}
	free(dm);
	/* a design refused is the config's problem */
	return ret == -EDOM ? -EINVAL : ret;
}

/* The designs of @c in a scratch experiment @*ep (freed by the caller), at the config's period. */
static int scratch_design(const struct cfg *c, struct exp **ep, const char **key, char *msg,
			  size_t len)
{
	struct exp *e;
	int ret;

	*ep = e = calloc(1, sizeof(*e));
	if (!e) {
		errmsg(msg, len, "out of memory");
		*key = "estimator";
		return -ENOMEM;
	}
	e->cfg = *c;
	ret = model_init(&e->obs, &e->cfg.rig, &e->cfg.model, c->loop.period_ms * 1e-3, msg, len);
	if (ret) {
		*key = "model";
	} else {
		ret = exp_design(e, c->loop.period_ms * 1e-3, msg, len);
		if (ret)
			*key = c->control.type == CFG_CONTROL_LQR ? "control.lqr" : "estimator";
	}
	*ep = e;
	return ret;
}

int exp_check(const struct cfg *c, const char **key, char *msg, size_t len)
{
	struct exp *e = NULL;
	int ret = shaping_check(c, key, msg, len);

	if (ret || c->estimator.type != CFG_ESTIMATOR_KALMAN)
		return ret;
	ret = scratch_design(c, &e, key, msg, len);
	free(e);
	return ret;
}

/*
 * The plugin of experiment @e loaded from @dirs (only from there with
 * @trusted_only) and initialised.  Context: init.
 */
static int exp_plugin(struct exp *e, const char *dirs, bool trusted_only, bool dry_run, char *err,
		      size_t errlen)
{
	int ret = plugin_open(&e->plug, &e->cfg, dirs, trusted_only, err, errlen);

	if (ret)
		return ret;
	e->plugin_open = true;
	return plugin_init(&e->plug, &e->cfg, &e->obs, e->kalman ? e->est.k.m : NULL,
			   e->plugin_lqr ? &e->lqr_ctl.g : NULL, dry_run, err, errlen);
}

int exp_check_plugin(const struct cfg *c, FILE *f, char *err, size_t errlen)
{
	struct exp *e = NULL;
	const char *key;
	int ret;

	if (c->control.type != CFG_CONTROL_PLUGIN)
		return 0;
	ret = scratch_design(c, &e, &key, err, errlen);
	if (!ret)
		ret = exp_plugin(e, c->daemon.plugin_dirs, false, true, err, errlen);
	if (!ret)
		plugin_print(&e->plug, f);
	if (e && e->plugin_open)
		plugin_close(&e->plug);
	free(e);
	return ret == -ENOMEM ? ret : ret ? -EINVAL : 0;
}

int exp_print_design(const struct cfg *c, FILE *f)
{
	struct exp *e = NULL;
	const char *key;
	char msg[CFG_ERR_MAX];
	int ret;

	if (c->estimator.type != CFG_ESTIMATOR_KALMAN)
		return 0;
	ret = scratch_design(c, &e, &key, msg, sizeof(msg));
	if (!ret) {
		lqg_est_print(&e->est.k, f);
		if (e->lqr)
			lqg_ctl_print(&e->lqr_ctl.g, f);
	}
	free(e);
	return ret;
}

/* ---- a start only from rest ---- */

#define REST_WINDOW_NS 500000000LL /* the span over which the hubs must keep still */
#define REST_POLL_NS   5000000LL   /* how often the published status is sampled */

/* What keeps a window from being at rest, from its first status @a to @b; "" if nothing. */
static void rest_why(const struct cfg *c, const struct loop_status *a, const struct loop_status *b,
		     char *why, size_t len)
{
	double span_s = (double)(b->heartbeat_ns - a->heartbeat_ns) * 1e-9;
	double most = c->loop.rest_rate_rad_per_s * (double)REST_WINDOW_NS * 1e-9;

	why[0] = '\0';
	for (int j = 0; j < 2; j++) {
		double moved = b->last.theta_rad[j] - a->last.theta_rad[j];

		if (fabs(b->last.defl_m[j]) > c->loop.rest_deflection_m) {
			errmsg(why, len,
			       "link %d is deflected %.3g mm, more than "
			       "loop.rest_deflection_m = %g mm",
			       j + 1, 1e3 * b->last.defl_m[j], 1e3 * c->loop.rest_deflection_m);
			return;
		}
		if (fabs(moved) > most) {
			errmsg(why, len,
			       "hub %d turns at %.3g rad/s (at %.4g rad), faster than "
			       "loop.rest_rate_rad_per_s = %g rad/s",
			       j + 1, span_s > 0 ? moved / span_s : 0.0, b->last.theta_rad[j],
			       c->loop.rest_rate_rad_per_s);
			return;
		}
	}
}

/*
 * A start in service mode waits until the arm is at rest: over
 * REST_WINDOW_NS of the loop's published ticks neither hub moves more than
 * loop.rest_rate_rad_per_s would take it, and both gauges stay under
 * loop.rest_deflection_m; for loop.rest_wait_s at most.  The limits are
 * the rig's (the daemon's config), like loop.stop_ramp_s.  A loop that has
 * not ticked yet (flexrig run, flexrigd --once) starts with the backend
 * just opened: there is nothing to wait for.  Samples the status the RT
 * thread publishes; the tick does nothing for it.  Context: the preparer
 * (non-RT).  Return: 0, or -EAGAIN with @err saying what still moves (the
 * start is refused like a busy rig's, exit 1).
 */
static int wait_for_rest(const struct loop *l, char *err, size_t errlen)
{
	const struct cfg *c = l->cfg; /* the rig's: no reload replaces it while a start is made */
	struct loop_status a, b;
	int64_t t0 = loop_now_ns(), limit = (int64_t)llround(c->loop.rest_wait_s * 1e9);
	char why[160] = "";

	status_read(&l->status, &a);
	if (!a.heartbeat_ns)
		return 0;
	for (;;) {
		struct timespec pause = {0, REST_POLL_NS};

		nanosleep(&pause, NULL);
		status_read(&l->status, &b);
		if (b.state == LOOP_TRIPPED) {
			errmsg(err, errlen, "the rig tripped while the start waited for rest (%s)",
			       b.trip_reason);
			return -EAGAIN;
		}
		rest_why(c, &a, &b, why, sizeof(why));
		if (why[0])
			a = b; /* it moved: a new window from here */
		else if (b.heartbeat_ns - a.heartbeat_ns >= REST_WINDOW_NS)
			return 0;
		/* past the limit: refused if it moves; a still window may finish */
		if (why[0] && loop_now_ns() - t0 >= limit)
			break;
		if (loop_now_ns() - t0 >= limit + REST_WINDOW_NS)
			break;
	}
	errmsg(err, errlen,
	       "the arm is not at rest: %s; waited %g s (loop.rest_wait_s): let it come to "
	       "rest, or raise the limits",
	       why[0] ? why : "it has not kept still for 0.5 s", c->loop.rest_wait_s);
	return -EAGAIN;
}

struct exp *exp_prepare(const struct cfg *c, const struct loop *l, const char *dir, char *err,
			size_t errlen, int *code)
{
	struct exp_where w = {.dir = dir, .base = NULL, .dir_fd = -1, .csv_fd = {-1, -1}};

	return exp_prepare_at(c, l, &w, err, errlen, code);
}

struct exp *exp_prepare_at(const struct cfg *c, const struct loop *l, const struct exp_where *w,
			   char *err, size_t errlen, int *code)
{
	struct exp *e;
	uint64_t most;
	size_t ring_cap;
	int ret;

	ret = wait_for_rest(l, err, errlen);
	if (ret) {
		*code = ret;
		return NULL;
	}
	e = calloc(1, sizeof(*e));
	if (!e) {
		errmsg(err, errlen, "out of memory");
		*code = -ENOMEM;
		return NULL;
	}
	e->cfg = *c;
	e->n_ticks = (uint64_t)llround(c->loop.duration_s * 1e9 / (double)l->period_ns);
	hist_reset(&e->lat);
	hist_reset(&e->comp);
	/* what fails before the run log is the config's (or memory): -EINVAL */
	ret = model_init(&e->obs, &e->cfg.rig, &e->cfg.model, (double)l->period_ns * 1e-9, err,
			 errlen);
	if (ret) {
		ret = ret == -ENOMEM ? ret : -EINVAL;
		goto err_free;
	}
	for (int j = 0; j < 2; j++) {
		ret = profile_init_fd(&e->prof[j], &e->cfg, j, w->csv_fd[j], err, errlen);
		if (ret) {
			ret = ret == -ENOMEM ? ret : -EINVAL;
			goto err_profiles;
		}
	}
	e->closed = c->control.type != CFG_CONTROL_OPEN;
	e->tip_feedback = c->control.feedback == CFG_FEEDBACK_TIP;
	ret = exp_design(e, (double)l->period_ns * 1e-9, err, errlen);
	if (ret)
		goto err_profiles;
	for (int j = 0; j < 2; j++) {
		servo_init(&e->servo[j], &e->cfg, j, (double)l->period_ns * 1e-9);
		e->inv_len_per_m[j] = 1.0 / c->rig.links[j].length_m;
	}
	if (e->plugin) {
		ret = exp_plugin(e, l->plugin_dirs ? l->plugin_dirs : c->daemon.plugin_dirs,
				 l->plugin_dirs != NULL, false, err, errlen);
		if (ret)
			goto err_plugin;
	}
	/* no more slots than the experiment can push (its ticks and a stop
	 * ramp): a short run does not allocate and prefault a long one's ring */
	most = e->n_ticks + (uint64_t)ceil(c->loop.stop_ramp_s * 1e9 / (double)l->period_ns) + 2;
	ring_cap =
	    most < (uint64_t)c->loop.ring_records ? (size_t)most : (size_t)c->loop.ring_records;
	ret = ring_init(&e->ring, ring_cap);
	if (ret) {
		errmsg(err, errlen, "out of memory for a ring of %zu records", ring_cap);
		ret = -ENOMEM;
		goto err_plugin;
	}
	ret = w->base ? runlog_open_at(&e->log, &e->cfg, w->dir, w->base, w->dir_fd, &e->ring,
				       loop_other_cpus(l), err, errlen)
		      : runlog_open(&e->log, &e->cfg, w->dir, &e->ring, loop_other_cpus(l), err,
				    errlen);
	if (ret)
		goto err_ring;
	e->log_open = true;
	/* summary.json's margins are the design's: not designed once more at the
	 * run's end, on the socket thread (seconds on a slow machine) */
	if (e->lqr)
		e->log.margins = &e->lqr_ctl.g.margins;
	return e;

err_ring:
	ring_free(&e->ring);
err_plugin:
	if (e->plugin_open)
		plugin_close(&e->plug);
err_profiles:
	for (int j = 0; j < 2; j++)
		profile_free(&e->prof[j]);
err_free:
	free(e);
	*code = ret;
	return NULL;
}

int exp_finish(struct exp *e, const struct loop *l, struct run_stats *st, char *reason,
	       size_t reasonlen, char *err, size_t errlen)
{
	int ret = 0;

	memset(st, 0, sizeof(*st));
	st->ticks = e->tick;
	st->overruns = e->overruns;
	st->dropped_records = atomic_load(&e->ring.dropped);
	st->period_ns = l->period_ns;
	st->latency_p50_ns = hist_quantile(&e->lat, 0.5);
	st->latency_p99_ns = hist_quantile(&e->lat, 0.99);
	st->latency_p999_ns = hist_quantile(&e->lat, 0.999);
	st->latency_max_ns = e->lat.max_ns;
	st->compute_p50_ns = hist_quantile(&e->comp, 0.5);
	st->compute_p99_ns = hist_quantile(&e->comp, 0.99);
	st->compute_p999_ns = hist_quantile(&e->comp, 0.999);
	st->compute_max_ns = e->comp.max_ns;
	st->wall_s = (double)(e->wall_end_ns - e->wall_start_ns) * 1e-9;
	st->clock = l->virtual_clock ? "virtual" : "real";
	if (e->end == EXP_FAULT) {
		snprintf(reason, reasonlen, "fault at tick %llu: %s: %s",
			 (unsigned long long)e->tick, e->fault_where ? e->fault_where : "?",
			 e->fault_msg);
	} else if (e->end == EXP_DONE) {
		snprintf(reason, reasonlen, "completed");
	} else {
		snprintf(reason, reasonlen, "%s at tick %llu", exp_end_name(e->end),
			 (unsigned long long)e->tick);
	}
	st->end_reason = reason;
	if (e->plugin_open) {
		st->plugin_name = e->plug.d->name ? e->plug.d->name : "?";
		st->plugin_version = e->plug.d->version;
		st->plugin_path = e->plug.path;
		st->plugin_clamped = e->plug.bad_total;
		st->plugin_step_max_ns = e->plug.step_max_ns;
	}
	if (e->log_open)
		ret = runlog_close(&e->log, st, err, errlen);
	ring_free(&e->ring);
	if (e->plugin_open)
		plugin_close(&e->plug);
	for (int j = 0; j < 2; j++)
		profile_free(&e->prof[j]);
	free(e);
	return ret;
}
