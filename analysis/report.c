/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * report.c - a run directory read back and characterised: run.csv,
 * config.yaml and summary.json loaded, and what `flexrig report` derives
 * from them (the metrics, tracking, the estimator's statistics, the
 * residual vibration after the move, the observer replayed with either
 * kinematics).  metrics.json is reportjson.c's, report.html reportpage.c's.
 * Reads only what the run wrote; runs after the experiment, never in it.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "analysis/fit.h"
#include "analysis/report.h"
#include "config/errmsg.h"
#include "model/model.h"

static int residual(struct report_run *r, double t0_s);
static int kinematics(struct report_run *r);

/*
 * The estimator's and the truth's statistics from run.csv's columns (none:
 * have_* false).  Return: 0 or -ENOMEM.
 */
static int estimation(struct report_run *r)
{
	const double *cols[METRICS_EST_COLS];
	double *buf[METRICS_EST_COLS] = {0};
	int ret = 0;

	for (int i = 0; i < METRICS_EST_COLS; i++) {
		int k = runcsv_col(&r->csv, metrics_estimation_columns[i]);

		if (k >= 0 && r->csv.rows) {
			buf[i] = malloc(r->csv.rows * sizeof(double));
			if (!buf[i]) {
				ret = -ENOMEM;
				goto out;
			}
			for (size_t j = 0; j < r->csv.rows; j++)
				buf[i][j] = runcsv_get(&r->csv, j, k);
		}
		cols[i] = buf[i];
	}
	metrics_estimation(cols, r->csv.rows, &r->est);
out:
	for (int i = 0; i < METRICS_EST_COLS; i++)
		free(buf[i]);
	return ret;
}

int report_load(struct report_run *r, const char *dir, char *err, size_t errlen)
{
	char path[CFG_PATH_MAX + 32];
	int ret;

	memset(r, 0, sizeof(*r));
	if (snprintf(r->dir, sizeof(r->dir), "%s", dir) >= (int)sizeof(r->dir)) {
		errmsg(err, errlen, "%s: path too long", dir);
		return -ENAMETOOLONG;
	}
	ret = runrec_load(dir, &r->csv, &r->rec, err, errlen);
	if (ret)
		return ret;
	snprintf(path, sizeof(path), "%s/config.yaml", dir);
	ret = cfg_load(path, NULL, 0, &r->cfg, r->cfg_err, sizeof(r->cfg_err));
	if (ret == -ENOMEM) { /* a config.yaml that is there, not read: no page without it */
		errmsg(err, errlen, "%s", r->cfg_err);
		runcsv_free(&r->csv);
		return ret;
	}
	r->cfg_ok = ret == 0;
	if (r->cfg_ok)
		runrec_check_config(&r->rec, &r->csv, cfg_hash(&r->cfg));
	if (r->cfg_ok)
		r->paper = paper_match(&r->cfg);
	if (r->cfg_ok && r->cfg.control.type != CFG_CONTROL_OPEN)
		tracking_compute(&r->csv, &r->trk); /* a run.csv without the columns: no section */
	if (r->cfg_ok) { /* the design as the run made it; one refused is no section */
		char merr[CFG_ERR_MAX];
		if (lqg_design_margins(&r->cfg, &r->margins, merr, sizeof(merr)) == -ENOMEM)
			goto err_oom;
	}
	snprintf(path, sizeof(path), "%s/run.csv", dir);
	if (estimation(r))
		goto err_oom;
	ret = runmetrics_compute(&r->csv, &r->m, err, errlen);
	if (ret) {
		char msg[CFG_ERR_MAX];

		snprintf(msg, sizeof(msg), "%s", err ? err : "");
		errmsg(err, errlen, "%s/run.csv: %s", dir, msg);
		runcsv_free(&r->csv);
		return ret;
	}
	/* what the model adds: out of memory there would leave a section out unsaid */
	if (residual(r, NAN) || kinematics(r)) {
		runmetrics_free(&r->m);
		goto err_oom;
	}
	return 0;

err_oom:
	errmsg(err, errlen, "%s: out of memory", path);
	runcsv_free(&r->csv);
	return -ENOMEM;
}

/*
 * r->kin: the observer replayed as it ran and with the other kinematics,
 * each against the rig.  Anything that stops a replay (no config.yaml, a
 * record fit cannot read) leaves the section out, but for running out of
 * memory.  Return: 0 or -ENOMEM.
 */
static int kinematics(struct report_run *r)
{
	struct report_kinematics *k = &r->kin;
	struct fit *f;
	double *out;
	char err[CFG_ERR_MAX];
	size_t n;
	int ret;

	memset(k, 0, sizeof(*k));
	if (!r->cfg_ok)
		return 0;
	f = malloc(sizeof(*f));
	if (!f)
		return -ENOMEM;
	ret = fit_load(f, r->dir, NULL, 0, err, sizeof(err));
	if (ret)
		goto free_fit;
	n = f->rec.n;
	out = malloc(2 * n * FIT_SIGNALS * sizeof(double));
	if (!out) {
		ret = -ENOMEM;
		goto err_fit;
	}
	k->obs_fs = f->base.model.foreshortening == CFG_TRUE;
	k->plant_fs = f->base.backend.type != CFG_BACKEND_SIM	       ? -1
		      : f->base.backend.sim.foreshortening == CFG_TRUE ? 1
								       : 0;
	ret = fit_replay(f, NULL, out);
	if (ret)
		goto err_out;
	f->base.model.foreshortening = k->obs_fs ? CFG_FALSE : CFG_TRUE;
	ret = fit_replay(f, NULL, out + n * FIT_SIGNALS);
	if (ret)
		goto err_out;
	k->move_end_s = runmetrics_move_end_s(&r->csv);
	k->replay_ok = true;
	for (int s = 0; s < FIT_SIGNALS; s++) {
		double ss[2] = {0, 0}, dev = 0, peak = 0;

		for (size_t i = 0; i < n; i++) {
			double meas = f->rec.meas[i * FIT_SIGNALS + s],
			       a = out[i * FIT_SIGNALS + s], b = out[(n + i) * FIT_SIGNALS + s],
			       obs = f->rec.model_csv[i * FIT_SIGNALS + s];

			ss[0] += (meas - a) * (meas - a);
			ss[1] += (meas - b) * (meas - b);
			k->diff_all[s] = fmax(k->diff_all[s], fabs(a - b));
			/* the row's time, as the loop ran it */
			if ((double)i * f->rec.period_s <= k->move_end_s)
				k->diff_move[s] = fmax(k->diff_move[s], fabs(a - b));
			dev = isfinite(obs) ? fmax(dev, fabs(obs - a)) : NAN;
			peak = fmax(peak, fabs(obs));
		}
		k->rms[0][s] = sqrt(ss[0] / (double)n);
		k->rms[1][s] = sqrt(ss[1] / (double)n);
		k->replay_ok &= dev <= FIT_REPLAY_REL_TOL * peak + 1e-15;
	}
	k->ok = true;
err_out:
	free(out);
err_fit:
	fit_free(f);
free_fit:
	free(f);
	return ret == -ENOMEM ? ret : 0;
}

/*
 * The coupled modes of @c's observer model at its pose (Hz, ascending), as
 * the shaper is designed from them.  Return: the count, 0 if unknown, or
 * -ENOMEM.
 */
static int model_modes_hz(const struct cfg *c, double *hz)
{
	struct model_mode md[2 * MODEL_MODES_MAX];
	struct model *m = malloc(sizeof(*m));
	char err[CFG_ERR_MAX];
	int n = 0, ret;

	if (!m)
		return -ENOMEM;
	ret = model_init(m, &c->rig, &c->model, c->loop.period_ms * 1e-3, err, sizeof(err));
	if (!ret)
		n = model_damped_modes(m, c->model.pose_theta2_rad, md);
	for (int k = 0; k < n; k++)
		hz[k] = md[k].natural_hz;
	free(m);
	if (ret == -ENOMEM || n == -ENOMEM)
		return -ENOMEM;
	return n > 0 ? n : 0;
}

/*
 * r->res from @t0_s (NAN: the run's own move end), in the bands of r's
 * modes.  Return: 0 (r->res.ok false when there is none), or -ENOMEM.
 */
static int residual(struct report_run *r, double t0_s)
{
	double hz[2 * MODEL_MODES_MAX];
	char err[CFG_ERR_MAX];
	int n = 0, ret;

	if (r->cfg_ok) {
		n = model_modes_hz(&r->cfg, hz);
		if (n < 0)
			return n;
		ret = shaping_design(&r->shaping, &r->cfg, NULL, err, sizeof(err));
		if (ret == -ENOMEM)
			return ret;
		if (ret)
			memset(&r->shaping, 0, sizeof(r->shaping));
	}
	if (!r->target_mode)
		r->target_mode = r->shaping.type != CFG_SHAPER_NONE ? r->shaping.mode : 1;
	ret = runmetrics_residual(&r->csv, hz, n, t0_s, &r->res, err, sizeof(err));
	if (ret == -ENOMEM)
		return ret;
	if (ret)
		memset(&r->res, 0, sizeof(r->res));
	return 0;
}

int report_set_baseline(struct report_run *r, const struct report_run *b, char *err,
			size_t errlen)
{
	double t0 = fmax(runmetrics_move_end_s(&r->csv), runmetrics_move_end_s(&b->csv));
	int ret;

	r->have_base = true;
	snprintf(r->base_dir, sizeof(r->base_dir), "%s", b->dir);
	r->base_shaping = b->shaping;
	if (r->shaping.type == CFG_SHAPER_NONE && b->shaping.type != CFG_SHAPER_NONE)
		r->target_mode = b->shaping.mode;
	if (residual(r, t0)) {
		errmsg(err, errlen, "%s: out of memory", r->dir);
		return -ENOMEM;
	}
	if (!r->res.ok) {
		errmsg(err, errlen, "%s: no residual vibration after the move", r->dir);
		return -EINVAL;
	}
	ret = runmetrics_residual(&b->csv, r->res.mode_hz, r->res.n_modes, r->res.t0_s,
				  &r->base_res, err, errlen);
	if (ret) {
		char msg[CFG_ERR_MAX];

		snprintf(msg, sizeof(msg), "%s", err ? err : "");
		errmsg(err, errlen, "%s: %s", b->dir, msg);
		return ret;
	}
	return 0;
}

void report_free(struct report_run *r)
{
	runmetrics_free(&r->m);
	runcsv_free(&r->csv);
}

const char *report_rig_label(const struct report_run *r)
{
	return r->cfg_ok && r->cfg.backend.type == CFG_BACKEND_SIM ? "rig (simulated)" : "rig";
}
