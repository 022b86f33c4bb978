/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * runmetrics.c - one run's characterisation from its run.csv columns.
 * Step metrics, peak deflection and the observer's RMS and max are the
 * calls daemon/summary.c makes for summary.json, on the same columns, so the two
 * files agree to the last digit; the resonances come from model/spectrum.c.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "analysis/runmetrics.h"
#include "config/errmsg.h"
#include "config/jbuild.h"

static const char *const err_names[RM_ERRS] = {
    "err_theta1_rad",
    "err_theta2_rad",
    "err_defl1_m",
    "err_defl2_m",
};

/* Column @name as a new array, or NULL if absent (or no memory: *oom set). */
static double *column(const struct runcsv *csv, const char *name, bool *oom)
{
	int c = runcsv_col(csv, name);
	double *y;

	if (c < 0)
		return NULL;
	y = malloc(csv->rows * sizeof(*y));
	if (!y) {
		*oom = true;
		return NULL;
	}
	for (size_t i = 0; i < csv->rows; i++)
		y[i] = runcsv_get(csv, i, c);
	return y;
}

static int cmp_double(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;

	return (x > y) - (x < y);
}

/*
 * The median sample interval into *@dt: robust to a missing row.
 * Return: 0, or -ENOMEM (not the first interval instead: it may be the
 * missing row's).
 */
static int median_dt(const double *t, size_t n, double *dt)
{
	double *d = malloc((n - 1) * sizeof(*d));

	if (!d)
		return -ENOMEM;
	for (size_t i = 0; i + 1 < n; i++)
		d[i] = t[i + 1] - t[i];
	qsort(d, n - 1, sizeof(*d), cmp_double);
	*dt = d[(n - 1) / 2];
	free(d);
	return 0;
}

/*
 * The spectrum's segment.  After the last change of either command the
 * arm is free (or under a constant input) and the gauges ring down at the
 * system's resonances: a rectangular window suits a decay that ends
 * inside the record, and the commanded motion, whose harmonics dominate
 * a whole-record spectrum of a bang-bang move, is left out.  Without
 * command columns, or when that segment is too short, the whole record is
 * used with a Hann window.
 */
static void choose_segment(const struct runcsv *csv, const double *t, struct runmetrics *m)
{
	int c1 = runcsv_col(csv, "cmd1_V"), c2 = runcsv_col(csv, "cmd2_V");
	size_t i0 = 0, n = csv->rows;

	m->sopts = spectrum_default_opts();
	if (c1 >= 0 && c2 >= 0) {
		for (size_t i = n; i-- > 1;) {
			if (runcsv_get(csv, i, c1) != runcsv_get(csv, i - 1, c1) ||
			    runcsv_get(csv, i, c2) != runcsv_get(csv, i - 1, c2)) {
				i0 = i;
				break;
			}
		}
		if (t[n - 1] - t[i0] + m->dt_s >= RUNMETRICS_FREE_MIN_S && n - i0 >= 64) {
			m->free_decay = true;
			m->seg_i0 = i0;
			m->seg_n = n - i0;
			m->seg_t0_s = t[i0];
			return;
		}
	}
	m->free_decay = false;
	m->sopts.window = SPECTRUM_HANN;
	m->seg_i0 = 0;
	m->seg_n = n;
	m->seg_t0_s = t[0];
}

/* One side's (rig or model) metrics of link @j (0-based). */
static int link_metrics(const struct runcsv *csv, const double *t, const char *prefix, int j,
			struct runmetrics *m, struct runmetrics_link *lk)
{
	char th[64], de[64];
	bool oom = false;
	double *y, *d;
	int ret = 0;

	snprintf(th, sizeof(th), "%stheta%d_rad", prefix, j + 1);
	snprintf(de, sizeof(de), "%sdefl%d_m", prefix, j + 1);
	y = column(csv, th, &oom);
	d = column(csv, de, &oom);
	if (oom) {
		ret = -ENOMEM;
		goto out;
	}
	lk->step_ok = y && metrics_step(t, y, csv->rows, &lk->step) == 0;
	if (!lk->step_ok) {
		lk->step.steady_state = lk->step.settling_time_s = lk->step.overshoot_pct = NAN;
		lk->step.settled = false;
	}
	lk->max_deflection_mm = d ? 1e3 * metrics_max_abs(d, csv->rows) : NAN;
	for (int k = 0; k < RUNMETRICS_RES_MAX; k++)
		lk->resonance_hz[k] = lk->resonance_amp_mm[k] = NAN;
	if (d) {
		struct spectrum_peak pk[RUNMETRICS_RES_MAX];
		int n;

		ret = spectrum_compute(d + m->seg_i0, m->seg_n, m->dt_s, &m->sopts, &lk->spec);
		if (ret)
			goto out;
		n = spectrum_peaks(&lk->spec, &m->sopts, pk, RUNMETRICS_RES_MAX);
		if (n < 0) {
			ret = n;
			goto out;
		}
		lk->n_res = n;
		for (int k = 0; k < n; k++) {
			lk->resonance_hz[k] = pk[k].hz;
			lk->resonance_amp_mm[k] = 1e3 * pk[k].amp;
		}
	}
out:
	free(y);
	free(d);
	return ret;
}

static int observer_metrics(const struct runcsv *csv, const double *t, struct runmetrics *m)
{
	size_t n = csv->rows;
	int nw;

	m->window_s = RUNMETRICS_ERR_WINDOW_S;
	nw = (int)ceil((t[n - 1] - t[0] + m->dt_s) / m->window_s - 1e-9);
	if (nw < 1)
		nw = 1;
	if (nw > RUNMETRICS_WINDOWS_MAX)
		nw = RUNMETRICS_WINDOWS_MAX;
	m->n_windows = nw;
	m->win_t_s = calloc((size_t)nw, sizeof(double));
	if (!m->win_t_s)
		return -ENOMEM;
	for (int w = 0; w < nw; w++)
		m->win_t_s[w] = t[0] + (w + 0.5) * m->window_s;
	for (int k = 0; k < RM_ERRS; k++) {
		bool oom = false;
		double *e = column(csv, err_names[k], &oom);
		double *sum;
		size_t *cnt;

		if (oom)
			return -ENOMEM;
		m->err_ok[k] = e != NULL;
		m->err_rms[k] = e ? metrics_rms(e, n) : NAN;
		m->err_max[k] = e ? metrics_max_abs(e, n) : NAN;
		m->win_rms[k] = calloc((size_t)nw, sizeof(double));
		sum = calloc((size_t)nw, sizeof(double));
		cnt = calloc((size_t)nw, sizeof(size_t));
		if (!m->win_rms[k] || !sum || !cnt) {
			free(e);
			free(sum);
			free(cnt);
			return -ENOMEM;
		}
		for (size_t i = 0; e && i < n; i++) {
			int w = (int)floor((t[i] - t[0]) / m->window_s + 1e-9);

			if (w >= nw)
				w = nw - 1;
			sum[w] += e[i] * e[i];
			cnt[w]++;
		}
		for (int w = 0; w < nw; w++)
			m->win_rms[k][w] = e && cnt[w] ? sqrt(sum[w] / (double)cnt[w]) : NAN;
		free(e);
		free(sum);
		free(cnt);
	}
	return 0;
}

int runmetrics_compute(const struct runcsv *csv, struct runmetrics *m, char *err, size_t errlen)
{
	static const char *const prefix[RM_SIDES] = {"", "model_"};
	bool oom = false;
	double *t;
	int ret;

	memset(m, 0, sizeof(*m));
	t = column(csv, "t_s", &oom);
	if (!t) {
		errmsg(err, errlen, oom ? "out of memory" : "run.csv has no t_s column");
		return oom ? -ENOMEM : -EINVAL;
	}
	if (csv->rows < 8) {
		free(t);
		errmsg(err, errlen, "run.csv has %zu rows; at least 8 are needed", csv->rows);
		return -EINVAL;
	}
	m->rows = csv->rows;
	m->t_s[0] = t[0];
	m->t_s[1] = t[csv->rows - 1];
	if (median_dt(t, csv->rows, &m->dt_s)) {
		free(t);
		errmsg(err, errlen, "out of memory");
		return -ENOMEM;
	}
	if (!(m->dt_s > 0)) {
		free(t);
		errmsg(err, errlen, "run.csv: t_s does not increase");
		return -EINVAL;
	}
	choose_segment(csv, t, m);
	for (int s = 0; s < RM_SIDES; s++) {
		for (int j = 0; j < 2; j++) {
			ret = link_metrics(csv, t, prefix[s], j, m, &m->link[s][j]);
			if (ret)
				goto err_free;
		}
	}
	ret = observer_metrics(csv, t, m);
	if (ret)
		goto err_free;
	free(t);
	return 0;

err_free:
	free(t);
	runmetrics_free(m);
	errmsg(err, errlen, "%s", strerror(-ret));
	return ret;
}

void runmetrics_free(struct runmetrics *m)
{
	for (int s = 0; s < RM_SIDES; s++)
		for (int j = 0; j < 2; j++)
			spectrum_free(&m->link[s][j].spec);
	free(m->win_t_s);
	for (int k = 0; k < RM_ERRS; k++)
		free(m->win_rms[k]);
	memset(m, 0, sizeof(*m));
}

/* ---------------------------------------------------------------------- */
/* metrics.json                                                           */
/* ---------------------------------------------------------------------- */

static json_t *link_json(struct jb *b, const struct runmetrics_link *lk)
{
	json_t *o = json_object(), *hz = json_array(), *amp = json_array();

	jb_set(b, o, "steady_state_rad", jnum(lk->step.steady_state));
	jb_set(b, o, "settling_time_s", jnum(lk->step.settling_time_s));
	jb_set(b, o, "settled", lk->step_ok ? json_boolean(lk->step.settled) : json_null());
	jb_set(b, o, "overshoot_pct", jnum(lk->step.overshoot_pct));
	jb_set(b, o, "max_deflection_mm", jnum(lk->max_deflection_mm));
	for (int k = 0; k < RUNMETRICS_RES_MAX; k++) {
		jb_push(b, hz, jnum(lk->resonance_hz[k]));
		jb_push(b, amp, jnum(lk->resonance_amp_mm[k]));
	}
	jb_set(b, o, "resonance_hz", hz);
	jb_set(b, o, "resonance_amplitude_mm", amp);
	return o;
}

static json_t *side_json(struct jb *b, const struct runmetrics *m, int side)
{
	json_t *o = json_object(), *links = json_array();

	for (int j = 0; j < 2; j++)
		jb_push(b, links, link_json(b, &m->link[side][j]));
	jb_set(b, o, "links", links);
	return o;
}

static json_t *observer_json(struct jb *b, const struct runmetrics *m)
{
	json_t *o = json_object(), *ot = json_object(), *ra = json_array(), *rd = json_array();

	jb_set(b, o, "sign", json_string("rig - model"));
	jb_set(b, o, "rms_angle_error_rad",
	       jb_pair(b, m->err_rms[RM_ERR_THETA1], m->err_rms[RM_ERR_THETA2]));
	jb_set(b, o, "max_angle_error_rad",
	       jb_pair(b, m->err_max[RM_ERR_THETA1], m->err_max[RM_ERR_THETA2]));
	jb_set(b, o, "rms_deflection_error_mm",
	       jb_pair(b, 1e3 * m->err_rms[RM_ERR_DEFL1], 1e3 * m->err_rms[RM_ERR_DEFL2]));
	jb_set(b, o, "max_deflection_error_mm",
	       jb_pair(b, 1e3 * m->err_max[RM_ERR_DEFL1], 1e3 * m->err_max[RM_ERR_DEFL2]));
	jb_set(b, ot, "window_s", jnum(m->window_s));
	jb_set(b, ot, "t_s", jb_vec(b, m->win_t_s, m->n_windows, 1));
	jb_push(b, ra, jb_vec(b, m->win_rms[RM_ERR_THETA1], m->n_windows, 1));
	jb_push(b, ra, jb_vec(b, m->win_rms[RM_ERR_THETA2], m->n_windows, 1));
	jb_push(b, rd, jb_vec(b, m->win_rms[RM_ERR_DEFL1], m->n_windows, 1e3));
	jb_push(b, rd, jb_vec(b, m->win_rms[RM_ERR_DEFL2], m->n_windows, 1e3));
	jb_set(b, ot, "rms_angle_error_rad", ra);
	jb_set(b, ot, "rms_deflection_error_mm", rd);
	jb_set(b, o, "over_time", ot);
	return o;
}

static json_t *method_json(struct jb *b, const struct runmetrics *m)
{
	json_t *o = json_object(), *sp = json_object();
	const struct spectrum *s = &m->link[RM_RIG][0].spec;

	if (!s->amp)
		s = &m->link[RM_MODEL][0].spec;
	jb_set(b, o, "settling_band_pct", json_real(100.0 * METRICS_SETTLING_BAND));
	jb_set(b, o, "steady_state", json_string("mean of the last 10 % of the record"));
	jb_set(b, o, "overshoot",
	       json_string("largest excursion beyond the steady state, % of |steady state|"));
	jb_set(b, sp, "signal", json_string("gauge deflection"));
	jb_set(b, sp, "segment",
	       json_string(m->free_decay ? "free decay after the last command change"
					 : "whole record"));
	jb_set(b, sp, "t0_s", jnum(m->seg_t0_s));
	jb_set(b, sp, "samples", json_integer((json_int_t)m->seg_n));
	jb_set(b, sp, "dt_s", jnum(m->dt_s));
	jb_set(b, sp, "window", json_string(spectrum_window_name(m->sopts.window)));
	jb_set(b, sp, "zero_padding", json_integer(m->sopts.pad_factor));
	jb_set(b, sp, "nfft", json_integer((json_int_t)s->nfft));
	jb_set(b, sp, "grid_hz", jnum(s->df_hz));
	jb_set(b, sp, "resolution_hz", jnum(s->resolution_hz));
	jb_set(b, sp, "fmin_hz", jnum(m->sopts.fmin_hz));
	jb_set(b, sp, "rel_threshold", jnum(m->sopts.rel_threshold));
	jb_set(b, sp, "min_snr", jnum(m->sopts.min_snr));
	jb_set(b, sp, "min_prominence", jnum(m->sopts.min_prominence));
	jb_set(b, sp, "interpolation",
	       json_string("Gaussian: parabola through the log amplitudes"));
	jb_set(b, o, "spectrum", sp);
	return o;
}

json_t *runmetrics_json(const struct runmetrics *m)
{
	struct jb b;
	json_t *o = json_object();

	jb_begin(&b);

	jb_set(&b, o, "rig", side_json(&b, m, RM_RIG));
	jb_set(&b, o, "model", side_json(&b, m, RM_MODEL));
	jb_set(&b, o, "observer", observer_json(&b, m));
	jb_set(&b, o, "method", method_json(&b, m));
	if (jb_failed(&b)) {
		json_decref(o);
		return NULL;
	}
	return o;
}

double runmetrics_move_end_s(const struct runcsv *csv)
{
	int ct = runcsv_col(csv, "t_s"), c1 = runcsv_col(csv, "cmd1_V"),
	    c2 = runcsv_col(csv, "cmd2_V");
	size_t n = csv->rows, i0 = 0;

	if (ct < 0 || c1 < 0 || c2 < 0 || !n)
		return NAN;
	for (size_t i = n; i-- > 1;)
		if (runcsv_get(csv, i, c1) != runcsv_get(csv, i - 1, c1) ||
		    runcsv_get(csv, i, c2) != runcsv_get(csv, i - 1, c2)) {
			i0 = i;
			break;
		}
	return runcsv_get(csv, i0, ct);
}

int runmetrics_residual(const struct runcsv *csv, const double *mode_hz, int n_modes, double t0_s,
			struct runmetrics_residual *r, char *err, size_t errlen)
{
	int ct = runcsv_col(csv, "t_s");
	double *t = NULL, *y = NULL, dt;
	bool oom = false;
	int ret = 0;

	memset(r, 0, sizeof(*r));
	if (n_modes > RUNMETRICS_MODES_MAX)
		n_modes = RUNMETRICS_MODES_MAX;
	if (ct < 0 || csv->rows < 16) {
		errmsg(err, errlen, "no t_s column, or fewer than 16 rows");
		return -EINVAL;
	}
	if (isnan(t0_s))
		t0_s = runmetrics_move_end_s(csv);
	if (isnan(t0_s))
		t0_s = runcsv_get(csv, 0, ct);
	t = column(csv, "t_s", &oom);
	if (!t) {
		errmsg(err, errlen, "out of memory");
		return -ENOMEM;
	}
	while (r->i0 < csv->rows && t[r->i0] < t0_s - 1e-9)
		r->i0++;
	r->n = csv->rows - r->i0;
	if (r->n < 16) {
		errmsg(err, errlen, "fewer than 16 rows after the move's end at %.3f s", t0_s);
		ret = -EINVAL;
		goto out;
	}
	r->t0_s = t[r->i0];
	r->t1_s = t[csv->rows - 1];
	if (median_dt(t + r->i0, r->n, &dt)) {
		errmsg(err, errlen, "out of memory");
		ret = -ENOMEM;
		goto out;
	}
	r->n_modes = n_modes;
	for (int k = 0; k < n_modes; k++) {
		double f = mode_hz[k], lo = f * RUNMETRICS_BAND_REL, hi = lo;

		r->mode_hz[k] = f;
		if (k > 0)
			lo = fmin(lo, 0.5 * (f - mode_hz[k - 1]));
		if (k + 1 < n_modes)
			hi = fmin(hi, 0.5 * (mode_hz[k + 1] - f));
		r->band_hz[k][0] = f - lo;
		r->band_hz[k][1] = f + hi;
	}
	for (int j = 0; j < 2; j++) {
		char name[16];

		snprintf(name, sizeof(name), "defl%d_m", j + 1);
		free(y);
		y = column(csv, name, &oom);
		if (!y) {
			errmsg(err, errlen, oom ? "out of memory" : "no %s column", name);
			ret = oom ? -ENOMEM : -EINVAL;
			goto out;
		}
		ret = spectrum_band_rms(y + r->i0, r->n, dt, (const double(*)[2])r->band_hz,
					n_modes, &r->rms_m[j], r->mode_rms_m[j]);
		if (ret) {
			errmsg(err, errlen, "residual of %s: %s", name, strerror(-ret));
			goto out;
		}
	}
	r->ok = true;
out:
	free(y);
	free(t);
	return ret;
}

json_t *runmetrics_residual_json(const struct runmetrics_residual *r)
{
	struct jb b;
	json_t *o, *modes, *bands, *gauges;

	if (!r->ok)
		return json_null();
	jb_begin(&b);
	o = json_object();
	modes = json_array();
	bands = json_array();
	gauges = json_array();
	for (int k = 0; k < r->n_modes; k++) {
		jb_push(&b, modes, jnum(r->mode_hz[k]));
		jb_push(&b, bands, jb_pair(&b, r->band_hz[k][0], r->band_hz[k][1]));
	}
	for (int j = 0; j < 2; j++) {
		json_t *g = json_object();

		jb_set(&b, g, "rms_m", jnum(r->rms_m[j]));
		jb_set(&b, g, "mode_rms_m", jb_vec(&b, r->mode_rms_m[j], r->n_modes, 1));
		jb_push(&b, gauges, g);
	}
	jb_set(&b, o, "t0_s", jnum(r->t0_s));
	jb_set(&b, o, "t1_s", jnum(r->t1_s));
	jb_set(&b, o, "mode_hz", modes);
	jb_set(&b, o, "band_hz", bands);
	jb_set(&b, o, "gauges", gauges);
	if (jb_failed(&b)) {
		json_decref(o);
		return NULL;
	}
	return o;
}
