/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * summary.c - summary.json, the JSON report of a run computed after it
 * from run.csv as read back (runcsv_load) and the loop's own figures:
 * the step metrics of rig and model, the observer's and the estimator's
 * errors, the shaper, and how the loop kept time.  Written whole or not
 * at all (config/jbuild.c, outfile_write); without the loop's figures (a
 * NULL run_stats) the timing comes from run.csv's columns.
 */
#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "config/errmsg.h"
#include "config/jbuild.h"
#include "config/outfile.h"
#include "daemon/runlog_internal.h"
#include "model/lqgdesign.h"
#include "model/metrics.h"
#include "model/shaping.h"
#include "version.h"

/* Column @name as a new array; NULL if it is absent or empty (or no memory). */
static double *column(const struct runcsv *csv, const char *name)
{
	int c = runcsv_col(csv, name);
	double *y;

	if (c < 0 || csv->rows == 0)
		return NULL;
	y = malloc(csv->rows * sizeof(*y));
	if (!y)
		return NULL;
	for (size_t i = 0; i < csv->rows; i++)
		y[i] = runcsv_get(csv, i, c);
	return y;
}

/* {"steady_state_rad", "settling_time_s", "overshoot_pct", "max_deflection_mm", "settled"} */
static json_t *link_json(struct jb *b, const struct runcsv *csv, const double *t,
			 const char *theta_col, const char *defl_col)
{
	json_t *o = json_object();
	double *y = column(csv, theta_col), *d = column(csv, defl_col);
	struct step_metrics m;

	if (t && y && metrics_step(t, y, csv->rows, &m) == 0) {
		jb_set(b, o, "steady_state_rad", jnum(m.steady_state));
		jb_set(b, o, "settling_time_s", jnum(m.settling_time_s));
		jb_set(b, o, "overshoot_pct", jnum(m.overshoot_pct));
		jb_set(b, o, "settled", json_boolean(m.settled));
	} else {
		jb_set(b, o, "steady_state_rad", json_null());
		jb_set(b, o, "settling_time_s", json_null());
		jb_set(b, o, "overshoot_pct", json_null());
		jb_set(b, o, "settled", json_null());
	}
	jb_set(b, o, "max_deflection_mm",
	       d ? jnum(1e3 * metrics_max_abs(d, csv->rows)) : json_null());
	free(y);
	free(d);
	return o;
}

/* {"links": [link 1, link 2]} for the rig (prefix "") or the model ("model_"). */
static json_t *side_json(struct jb *b, const struct runcsv *csv, const double *t,
			 const char *prefix)
{
	json_t *o = json_object(), *links = json_array();

	for (int j = 1; j <= 2; j++) {
		char th[64], de[64];

		snprintf(th, sizeof(th), "%stheta%d_rad", prefix, j);
		snprintf(de, sizeof(de), "%sdefl%d_m", prefix, j);
		jb_push(b, links, link_json(b, csv, t, th, de));
	}
	jb_set(b, o, "links", links);
	return o;
}

/* rms / max of the observer's errors, [joint 1, joint 2]; deflections in mm. */
static json_t *observer_json(struct jb *b, const struct runcsv *csv)
{
	json_t *o = json_object();
	json_t *rms_a = json_array(), *max_a = json_array();
	json_t *rms_d = json_array(), *max_d = json_array();

	for (int j = 1; j <= 2; j++) {
		char name[64];
		double *ea, *ed;

		snprintf(name, sizeof(name), "err_theta%d_rad", j);
		ea = column(csv, name);
		snprintf(name, sizeof(name), "err_defl%d_m", j);
		ed = column(csv, name);
		jb_push(b, rms_a, ea ? jnum(metrics_rms(ea, csv->rows)) : json_null());
		jb_push(b, max_a, ea ? jnum(metrics_max_abs(ea, csv->rows)) : json_null());
		jb_push(b, rms_d, ed ? jnum(1e3 * metrics_rms(ed, csv->rows)) : json_null());
		jb_push(b, max_d, ed ? jnum(1e3 * metrics_max_abs(ed, csv->rows)) : json_null());
		free(ea);
		free(ed);
	}
	jb_set(b, o, "rms_angle_error_rad", rms_a);
	jb_set(b, o, "max_angle_error_rad", max_a);
	jb_set(b, o, "rms_deflection_error_mm", rms_d);
	jb_set(b, o, "max_deflection_error_mm", max_d);
	return o;
}

/*
 * The Kalman filter's innovation statistics, and on a rig that knows its
 * truth (the sim) the tip-angle error of the estimate beside those of
 * the open-loop observer (metrics_estimation).  null without either.
 */
static json_t *estimator_json(struct jb *b, const struct runcsv *csv)
{
	double *cols[METRICS_EST_COLS];
	struct metrics_estimation m;
	json_t *o;

	for (int i = 0; i < METRICS_EST_COLS; i++)
		cols[i] = column(csv, metrics_estimation_columns[i]);
	metrics_estimation((const double *const *)cols, csv->rows, &m);
	for (int i = 0; i < METRICS_EST_COLS; i++)
		free(cols[i]);
	if (!m.have_estimate && !m.have_truth)
		return json_null();
	o = json_object();
	if (m.have_estimate) {
		jb_set(b, o, "innovation_rms_theta_rad",
		       jb_pair(b, m.innov_rms[0], m.innov_rms[1]));
		jb_set(b, o, "innovation_rms_defl_m", jb_pair(b, m.innov_rms[2], m.innov_rms[3]));
		jb_set(b, o, "nis_mean", jnum(m.nis_mean));
		jb_set(b, o, "nis_expected", json_integer(4));
	}
	if (m.have_truth) {
		jb_set(b, o, "tip_error_rms_rad",
		       m.have_estimate ? jb_pair(b, m.tip_rms_rad[0], m.tip_rms_rad[1])
				       : json_null());
		jb_set(b, o, "observer_tip_error_rms_rad",
		       jb_pair(b, m.obs_tip_rms_rad[0], m.obs_tip_rms_rad[1]));
		jb_set(b, o, "observer_model_tip_error_rms_rad",
		       jb_pair(b, m.own_tip_rms_rad[0], m.own_tip_rms_rad[1]));
	}
	return o;
}

static json_t *pct_json(struct jb *b, int64_t p50, int64_t p99, int64_t p999, int64_t max)
{
	json_t *o = json_object();

	jb_set(b, o, "p50", jb_int(p50));
	jb_set(b, o, "p99", jb_int(p99));
	jb_set(b, o, "p999", jb_int(p999)); /* p99.9 */
	jb_set(b, o, "max", jb_int(max));
	return o;
}

/* p50/p99/p99.9/max of a run.csv column, for a summary without run_stats. */
static json_t *pct_from_csv(struct jb *b, const struct runcsv *csv, const char *name)
{
	double *y = column(csv, name);
	json_t *o;

	if (!y)
		return pct_json(b, 0, 0, 0, 0);
	o = pct_json(b, llround(metrics_percentile(y, csv->rows, 50)),
		     llround(metrics_percentile(y, csv->rows, 99)),
		     llround(metrics_percentile(y, csv->rows, 99.9)),
		     llround(metrics_percentile(y, csv->rows, 100)));
	free(y);
	return o;
}

/* The designed shaper (it was designed the same way at start, so it succeeds). */
static json_t *shaper_json(const struct cfg *c)
{
	struct shaping sh;
	char err[CFG_ERR_MAX];

	if (shaping_design(&sh, c, NULL, err, sizeof(err)))
		return json_pack("{s:s, s:s}", "type", cfg_shaper_type_name(c->shaper.type),
				 "error", err);
	return shaping_json(&sh);
}

/*
 * The LQR's margins: those of the run's own design, else designed again
 * from @w's config (the same way as at start, so it succeeds), or null.
 */
static json_t *margins_json(const struct runlog *w)
{
	struct lqg_margins mg;
	char err[CFG_ERR_MAX];

	if (w->margins)
		return lqg_margins_json(w->margins);
	if (lqg_design_margins(w->cfg, &mg, err, sizeof(err)))
		return json_pack("{s:s}", "error", err);
	return lqg_margins_json(&mg);
}

static json_t *summary_json(struct jb *b, const struct runlog *w, const struct run_stats *st,
			    const struct runcsv *csv)
{
	const struct cfg *c = w->cfg;
	json_t *root = json_object(), *loop = json_object();
	double *t = column(csv, "t_s");
	char hash[32];
	int io = atomic_load(&w->io_error);

	snprintf(hash, sizeof(hash), "%016" PRIx64, cfg_hash(c));
	jb_set(b, root, "name", json_string(c->name));
	jb_set(b, root, "version", json_string(FLEXRIG_VERSION));
	jb_set(b, root, "config_hash", json_string(hash));
	jb_set(b, root, "start_time", json_string(csv->start_time));
	jb_set(b, root, "ticks", jb_int(st ? (int64_t)st->ticks : (int64_t)csv->rows));
	jb_set(b, root, "overruns", st ? jb_int((int64_t)st->overruns) : json_null());
	jb_set(b, root, "dropped_records",
	       jb_int((int64_t)(st ? st->dropped_records : atomic_load(&w->ring->dropped))));
	jb_set(b, root, "rows_written", jb_int((int64_t)atomic_load(&w->rows)));
	jb_set(b, root, "rows_lost", jb_int((int64_t)atomic_load(&w->rows_lost)));
	jb_set(b, root, "io_error", io ? json_string(strerror(-io)) : json_null());
	jb_set(b, root, "end_reason",
	       json_string(st && st->end_reason ? st->end_reason : "unknown"));
	jb_set(b, root, "wall_s", st ? jnum(st->wall_s) : json_null());
	jb_set(b, root, "clock",
	       json_string(st && st->clock		     ? st->clock
			   : c->loop.clock == CFG_CLOCK_REAL ? "real"
							     : "virtual"));
	jb_set(b, root, "rig", side_json(b, csv, t, ""));
	jb_set(b, root, "model", side_json(b, csv, t, "model_"));
	jb_set(b, root, "observer", observer_json(b, csv));
	jb_set(b, root, "estimator", estimator_json(b, csv));
	jb_set(b, root, "shaper", shaper_json(c));
	jb_set(b, root, "margins", margins_json(w));
	if (st && st->plugin_name) {
		json_t *pl = json_object();

		jb_set_str(b, pl, "name", st->plugin_name);
		jb_set_str(b, pl, "version", st->plugin_version ? st->plugin_version : "");
		jb_set_str(b, pl, "path", st->plugin_path ? st->plugin_path : "");
		jb_set(b, pl, "outputs_clamped", jb_int((int64_t)st->plugin_clamped));
		jb_set(b, pl, "step_max_ns", jb_int(st->plugin_step_max_ns));
		jb_set(b, root, "plugin", pl);
	}

	jb_set(b, loop, "period_ns",
	       jb_int(st ? st->period_ns : (int64_t)llround(c->loop.period_ms * 1e6)));
	if (st) {
		jb_set(b, loop, "latency_ns",
		       pct_json(b, st->latency_p50_ns, st->latency_p99_ns, st->latency_p999_ns,
				st->latency_max_ns));
		jb_set(b, loop, "compute_ns",
		       pct_json(b, st->compute_p50_ns, st->compute_p99_ns, st->compute_p999_ns,
				st->compute_max_ns));
	} else {
		jb_set(b, loop, "latency_ns", pct_from_csv(b, csv, "latency_ns"));
		jb_set(b, loop, "compute_ns", pct_from_csv(b, csv, "compute_ns"));
	}
	jb_set(b, root, "loop", loop);
	free(t);
	return root;
}

/* see runlog_internal.h */
int summary_write(const struct runlog *w, const struct run_stats *st, const struct runcsv *csv,
		  char *err, size_t errlen)
{
	struct jb b;
	json_t *root;
	char path[CFG_PATH_MAX + 16], *text;
	size_t len;
	int ret = -ENOMEM;

	jb_begin(&b);
	root = summary_json(&b, w, st, csv);
	if (!jb_failed(&b))
		ret = jb_text(root, 12, &text, &len);
	json_decref(root);
	if (ret) {
		errmsg(err, errlen, "%s/summary.json: out of memory", w->dir);
		return -ENOMEM;
	}
	snprintf(path, sizeof(path), "%s/summary.json", w->base);
	ret = outfile_write(path, text, len, err, errlen);
	free(text);
	return ret;
}
