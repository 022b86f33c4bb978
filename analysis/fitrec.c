/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * fitrec.c - the record a fit replays: one run directory's run.csv and
 * config.yaml loaded (fit_load), further runs of the same rig appended
 * (fit_append: `flexrig commission` fits its experiments together), and
 * the fit's memory freed.  The parameters, the replay and the solver are
 * fit.c's.  docs/fit.md.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "analysis/fit.h"
#include "analysis/runrec.h"
#include "config/errmsg.h"
#include "hal/hal.h"
#include "hal/runcsv.h"

static int need_col(const struct runcsv *c, const char *name, const char *path, char *err,
		    size_t errlen)
{
	int k = runcsv_col(c, name);

	if (k < 0)
		errmsg(err, errlen, "%s: no column %s (not a flexrig run.csv?)", path, name);
	return k;
}

static const char *const cmd_cols[2] = {"cmd1_V", "cmd2_V"};

/* Where run.csv keeps what the fit reads: the columns' indices (-1: absent). */
struct rec_cols {
	int kt, kc[2], ke[2], ks[FIT_SIGNALS], km[FIT_SIGNALS];
};

/* @dir as the fit's run directory, and its config.yaml with @over applied. */
static int load_dir(struct fit *f, const char *dir, const struct cfg_override *over, int n_over,
		    char *err, size_t errlen)
{
	char path[CFG_PATH_MAX + 32], cerr[CFG_ERR_MAX];
	struct stat st;
	int ret;

	if (snprintf(f->dir, sizeof(f->dir), "%s", dir) >= (int)sizeof(f->dir)) {
		errmsg(err, errlen, "%s: path too long", dir);
		return -ENAMETOOLONG;
	}
	if (stat(dir, &st)) {
		ret = -errno;
		errmsg(err, errlen, "%s: %s", dir, strerror(errno));
		return ret;
	}
	if (!S_ISDIR(st.st_mode)) {
		errmsg(err, errlen, "%s: not a run directory", dir);
		return -ENOTDIR;
	}
	snprintf(path, sizeof(path), "%s/config.yaml", dir);
	ret = cfg_load(path, over, n_over, &f->base, cerr, sizeof(cerr));
	if (ret)
		errmsg(err, errlen, "%s", cerr);
	return ret;
}

/* The columns the fit needs (tick, commands, measured signals) and the optional ones. */
static int find_cols(const struct runcsv *csv, struct rec_cols *k, const char *path, char *err,
		     size_t errlen)
{
	static const char *const enc_cols[2] = {"enc1_counts", "enc2_counts"};
	static const char *const model_cols[FIT_SIGNALS] = {"model_theta1_rad", "model_theta2_rad",
							    "model_defl1_m", "model_defl2_m"};

	if ((k->kt = need_col(csv, "tick", path, err, errlen)) < 0)
		return -ENODATA;
	for (int j = 0; j < 2; j++) {
		if ((k->kc[j] = need_col(csv, cmd_cols[j], path, err, errlen)) < 0)
			return -ENODATA;
		k->ke[j] = runcsv_col(csv, enc_cols[j]);
	}
	for (int s = 0; s < FIT_SIGNALS; s++) {
		if ((k->ks[s] = need_col(csv, fit_signal_names[s], path, err, errlen)) < 0)
			return -ENODATA;
		k->km[s] = runcsv_col(csv, model_cols[s]);
	}
	return 0;
}

/* The record's and the replay's arrays for @n ticks. */
static int alloc_rec(struct fit *f, size_t n, char *err, size_t errlen)
{
	f->rec.n = n;
	f->rec.cmd_V = malloc(n * 2 * sizeof(double));
	f->rec.meas = malloc(n * FIT_SIGNALS * sizeof(double));
	f->rec.model_csv = malloc(n * FIT_SIGNALS * sizeof(double));
	f->out_before = malloc(n * FIT_SIGNALS * sizeof(double));
	f->out_after = malloc(n * FIT_SIGNALS * sizeof(double));
	f->m = malloc(sizeof(*f->m));
	f->trial = malloc(sizeof(*f->trial));
	if (!f->rec.cmd_V || !f->rec.meas || !f->rec.model_csv || !f->out_before || !f->out_after ||
	    !f->m || !f->trial) {
		errmsg(err, errlen, "out of memory for %zu ticks", n);
		return -ENOMEM;
	}
	return 0;
}

/* Every tick's commands and signals, each tick in its row and every value finite. */
static int copy_rec(struct fit *f, const struct runcsv *csv, const struct rec_cols *k,
		    const char *path, char *err, size_t errlen)
{
	size_t base = f->rec.nseg ? f->rec.seg_start[f->rec.nseg - 1] : 0;

	for (size_t t = 0; t + base < f->rec.n; t++) {
		if (runcsv_get(csv, t, k->kt) != (double)t) {
			errmsg(err, errlen, "%s: row %zu is tick %.17g: the record skips ticks",
			       path, t + 1, runcsv_get(csv, t, k->kt));
			return -ENODATA;
		}
		double *cmd = f->rec.cmd_V + (base + t) * 2;
		double *meas = f->rec.meas + (base + t) * FIT_SIGNALS;

		for (int j = 0; j < 2; j++)
			cmd[j] = runcsv_get(csv, t, k->kc[j]);
		for (int s = 0; s < FIT_SIGNALS; s++) {
			meas[s] = runcsv_get(csv, t, k->ks[s]);
			f->rec.model_csv[(base + t) * FIT_SIGNALS + s] =
			    k->km[s] >= 0 ? runcsv_get(csv, t, k->km[s]) : NAN;
		}
		for (int j = 0; j < 2; j++)
			if (!isfinite(cmd[j])) {
				errmsg(err, errlen, "%s: tick %zu: %s is not finite", path, t,
				       cmd_cols[j]);
				return -ENODATA;
			}
		for (int s = 0; s < FIT_SIGNALS; s++)
			if (!isfinite(meas[s])) {
				errmsg(err, errlen, "%s: tick %zu: %s is not finite", path, t,
				       fit_signal_names[s]);
				return -ENODATA;
			}
	}
	return 0;
}

/* The hub angles at a run's first tick, stored at row @row: from the counts where they agree. */
static void start_angles(const struct fit *f, const struct runcsv *csv, const struct rec_cols *k,
			 size_t row, double theta0[CFG_JOINTS])
{
	for (int j = 0; j < 2; j++) {
		double col = f->rec.meas[row * FIT_SIGNALS + j], exact = NAN;

		if (k->ke[j] >= 0)
			exact = hal_counts_to_rad(&f->base.backend.encoders[j],
						  (int64_t)llround(runcsv_get(csv, 0, k->ke[j])));
		theta0[j] = fabs(exact - col) <= 1e-8 * fmax(1, fabs(col)) ? exact : col;
	}
}

/* The replay's start (hub angles, period) and the run's observer model at its own step. */
static int replay_model(struct fit *f, const struct runcsv *csv, const struct rec_cols *k,
			char *err, size_t errlen)
{
	char cerr[CFG_ERR_MAX];
	int ret;

	/*
	 * The observer started from the HAL's hub angles, which run.csv
	 * prints to 9 digits; the counts give them exactly (a recording that
	 * supplied angles, not counts, does not agree: its column is used).
	 */
	start_angles(f, csv, k, 0, f->rec.theta0_rad);
	f->rec.nseg = 1;
	f->rec.seg_start[0] = 0;
	memcpy(f->rec.seg_theta0[0], f->rec.theta0_rad, sizeof(f->rec.theta0_rad));
	f->rec.period_s = (double)llround(f->base.loop.period_ms * 1e6) * 1e-9;
	/*
	 * The step the run's observer took, kept for every candidate: an
	 * automatic step that moved with EI or the payload would make the
	 * cost jump under the solver.
	 */
	ret = model_init(f->m, &f->base.rig, &f->base.model, f->rec.period_s, cerr, sizeof(cerr));
	if (ret) {
		errmsg(err, errlen, "%s/config.yaml: %s", f->dir, cerr);
		return ret == -ENOMEM ? ret : -EINVAL;
	}
	f->base.model.substeps = f->m->substeps;
	return 0;
}

int fit_load(struct fit *f, const char *dir, const struct cfg_override *over, int n_over, char *err,
	     size_t errlen)
{
	char path[CFG_PATH_MAX + 32];
	struct rec_cols k;
	struct runcsv csv;
	size_t n;
	int ret;

	memset(f, 0, sizeof(*f));
	ret = load_dir(f, dir, over, n_over, err, errlen);
	if (ret)
		return ret;
	snprintf(path, sizeof(path), "%s/run.csv", dir);
	ret = runrec_load(dir, &csv, &f->recinfo, err, errlen);
	if (ret)
		return ret == -EINVAL ? -ENODATA : ret;
	if (!n_over) /* the config as it was saved: it must be the one that ran */
		runrec_check_config(&f->recinfo, &csv, cfg_hash(&f->base));
	snprintf(f->name, sizeof(f->name), "%s", csv.name[0] ? csv.name : f->base.name);
	ret = find_cols(&csv, &k, path, err, errlen);
	if (ret)
		goto out;
	n = csv.rows;
	if (n < 2) {
		errmsg(err, errlen, "%s: %s", path,
		       n ? "one tick is not a record to fit"
			 : "no ticks recorded (an empty record)");
		ret = -ENODATA;
		goto out;
	}
	ret = alloc_rec(f, n, err, errlen);
	if (!ret)
		ret = copy_rec(f, &csv, &k, path, err, errlen);
	if (!ret)
		ret = replay_model(f, &csv, &k, err, errlen);
out:
	runcsv_free(&csv);
	if (ret)
		fit_free(f); /* what was allocated before the failure; @err survives */
	return ret;
}

/* Room for @add more ticks in every per-tick array.  Return: 0 or -ENOMEM (the arrays kept). */
static int grow_rec(struct fit *f, size_t add)
{
	size_t n = f->rec.n + add;
	double **arr[] = {&f->rec.meas, &f->rec.model_csv, &f->out_before, &f->out_after};
	double *p = realloc(f->rec.cmd_V, n * 2 * sizeof(double));

	if (!p)
		return -ENOMEM;
	f->rec.cmd_V = p;
	for (size_t i = 0; i < sizeof(arr) / sizeof(arr[0]); i++) {
		p = realloc(*arr[i], n * FIT_SIGNALS * sizeof(double));
		if (!p)
			return -ENOMEM;
		*arr[i] = p;
	}
	return 0;
}

int fit_append(struct fit *f, const char *dir, char *err, size_t errlen)
{
	char path[CFG_PATH_MAX + 32];
	struct runrec info;
	struct rec_cols k;
	struct runcsv csv;
	size_t n0 = f->rec.n;
	int ret;

	if (f->rec.nseg >= FIT_SEGS_MAX) {
		errmsg(err, errlen, "%s: at most %d runs are fitted together", dir, FIT_SEGS_MAX);
		return -EINVAL;
	}
	snprintf(path, sizeof(path), "%s/run.csv", dir);
	ret = runrec_load(dir, &csv, &info, err, errlen);
	if (ret)
		return ret == -EINVAL ? -ENODATA : ret;
	ret = find_cols(&csv, &k, path, err, errlen);
	if (!ret && csv.rows < 2) {
		errmsg(err, errlen, "%s: %s", path,
		       csv.rows ? "one tick is not a record to fit"
				: "no ticks recorded (an empty record)");
		ret = -ENODATA;
	}
	if (!ret && grow_rec(f, csv.rows)) {
		errmsg(err, errlen, "out of memory for %zu ticks", n0 + csv.rows);
		ret = -ENOMEM;
	}
	if (!ret) {
		f->rec.seg_start[f->rec.nseg++] = n0;
		f->rec.n = n0 + csv.rows;
		ret = copy_rec(f, &csv, &k, path, err, errlen);
		if (ret) {
			f->rec.n = n0;
			f->rec.nseg--;
		} else {
			start_angles(f, &csv, &k, n0, f->rec.seg_theta0[f->rec.nseg - 1]);
			if (info.partial && !f->recinfo.partial)
				f->recinfo = info;
		}
	}
	runcsv_free(&csv);
	return ret;
}

void fit_free(struct fit *f)
{
	free(f->rec.cmd_V);
	free(f->rec.meas);
	free(f->rec.model_csv);
	free(f->out_before);
	free(f->out_after);
	free(f->m);
	free(f->trial);
	memset(f, 0, sizeof(*f));
}
