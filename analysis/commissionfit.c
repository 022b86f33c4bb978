/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * commissionfit.c - the identification of `flexrig commission`: the
 * excitation runs fitted together by fit's least squares (analysis/fit.c,
 * fit_append), every estimate's 1 sigma and correlations; the refusals
 * (an arm that did not move, a parameter the experiments do not
 * determine, one on its bound, a misfit far above the sensors'
 * noise); the held-back experiment predicted with the identified
 * values.  docs/commission.md.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "analysis/commission.h"
#include "config/exitcode.h"
#include "hal/clock.h"
#include "model/lqgdesign.h"

/* what is identified unless --params says otherwise */
static const char *const default_params[] = {
    "rig.drive.0.gain_Nm_per_V",
    "rig.drive.1.gain_Nm_per_V",
    "rig.payload.mass_kg",
    "rig.payload.inertia_kgm2",
    "rig.links.0.flexural_rigidity_Nm2",
    "rig.links.1.flexural_rigidity_Nm2",
    "rig.drive.0.coulomb_Nm",
    "rig.drive.1.coulomb_Nm",
};
#define N_DEFAULT (sizeof(default_params) / sizeof(default_params[0]))

/*
 * A key's bounds when --params gives none: a third to three times the
 * file's value (of its sign: a bridge's scale), or for a value the file leaves at 0 a range of the
 * quantity's size on this rig (the key table's reach far beyond it, and
 * fit starts a search 1e-3 of the range inside a bound).
 */
static const struct {
	const char *key; /* canonical path, or its leaf after the joint */
	double hi;
} zero_hi[] = {
    {"rig.payload.mass_kg", 1}, {"rig.payload.inertia_kgm2", 5e-3}, {"viscous_Nms_per_rad", 0.05},
    {"coulomb_Nm", 0.01},	{"back_emf_Vs_per_rad", 0.5},
};

static void default_bounds(const struct fit_param *p, double *lo, double *hi)
{
	*lo = p->key.lo;
	*hi = p->key.hi;
	if (p->x0 != 0) {
		/* a link's EI is known from its material and section to tens of %:
		 * a wider search can match link 2's mode to the rig's next one */
		double r = strstr(p->key.path, "flexural_rigidity") ? 1.5 : 3;

		/* a negative value (a bridge wired the other way) keeps its sign */
		*lo = fmax(p->x0 > 0 ? p->x0 / r : r * p->x0, p->key.lo);
		*hi = fmin(p->x0 > 0 ? r * p->x0 : p->x0 / r, p->key.hi);
		return;
	}
	for (size_t i = 0; i < sizeof(zero_hi) / sizeof(zero_hi[0]); i++) {
		size_t n = strlen(p->key.path), m = strlen(zero_hi[i].key);

		if (n >= m && !strcmp(p->key.path + n - m, zero_hi[i].key))
			*hi = fmin(zero_hi[i].hi, p->key.hi);
	}
}

/* A hub's friction: a rig may have none, and 0 is then the answer. */
static bool is_friction(const struct fit_param *p)
{
	return !strncmp(p->key.path, "rig.drive[", 10) &&
	       (strstr(p->key.path, "].coulomb_Nm") ||
		strstr(p->key.path, "].viscous_Nms_per_rad"));
}

/* @spec into @f; a key without LO:HI gets default_bounds.  Return: 0 or -EINVAL. */
static int add_one(struct fit *f, const char *spec, char *err, size_t errlen)
{
	char with[600];
	double lo, hi;
	int ret = fit_add_param(f, spec, err, errlen);

	if (ret || strchr(spec, '='))
		return ret;
	default_bounds(&f->p[f->np - 1], &lo, &hi);
	f->np--;
	snprintf(with, sizeof(with), "%s=%.17g:%.17g", spec, lo, hi);
	ret = fit_add_param(f, with, err, errlen);
	if (!ret)
		f->p[f->np - 1].zero_ok = is_friction(&f->p[f->np - 1]);
	return ret;
}

/* a value this close to a bound, relative to the range, is on it */
#define COMM_BOUND_REL 1e-3

/* an excited hub that moved less than this many counts: the arm is not moving */
#define MOVE_MIN_COUNTS 5

static void show_progress(void *arg, int iter, double cost)
{
	const struct commission *c = arg;

	if (c->tty && !c->quiet)
		fprintf(stderr, "\r  identification: iteration %d, cost %.6g   ", iter, cost);
}

/* The parameters into @f: --params, or the defaults.  Return: 0 or EXIT_CONFIG. */
static int add_params(const struct commission *c, struct fit *f)
{
	char err[1024];

	if (c->params_arg) {
		char *list = strdup(c->params_arg), *save, *tok;
		int ret = 0;

		if (!list)
			return 1;
		for (tok = strtok_r(list, ",", &save); tok && !ret;
		     tok = strtok_r(NULL, ",", &save))
			ret = add_one(f, tok, err, sizeof(err));
		free(list);
		if (ret) {
			fprintf(stderr, "flexrig: commission: %s\n", err);
			return EXIT_CONFIG;
		}
		return 0;
	}
	for (size_t i = 0; i < N_DEFAULT; i++)
		if (add_one(f, default_params[i], err, sizeof(err))) {
			fprintf(stderr, "flexrig: commission: %s\n", err);
			return EXIT_CONFIG;
		}
	return 0;
}

/* The fitted experiments into @f, in order.  Return: 0 or an exit code. */
static int load_runs(struct commission *c, struct fit *f)
{
	char err[CFG_ERR_MAX + 1024];
	struct cfg_override over = {"model.modes_per_link", c->id_modes_arg};
	bool first = true;

	snprintf(c->id_modes_arg, sizeof(c->id_modes_arg), "%d", c->id_modes);

	for (int i = 0; i < c->n_exp; i++) {
		const struct comm_exp *e = &c->exp[i];
		int ret;

		if (e->held_back)
			continue;
		ret = first ? fit_load(f, e->dir, &over, 1, err, sizeof(err))
			    : fit_append(f, e->dir, err, sizeof(err));
		if (ret) {
			fprintf(stderr, "flexrig: commission: %s\n", err);
			if (!first)
				fit_free(f);
			return ret == -ENODATA ? EXIT_DATAERR : EXIT_NOINPUT;
		}
		first = false;
	}
	return 0;
}

/*
 * A backend that does not move the arm: each excited hub of each fitted
 * experiment must move by MOVE_MIN_COUNTS.  Return: 0 or EXIT_DATAERR.
 */
static int check_moved(struct commission *c, const struct fit *f)
{
	int seg = 0;

	for (int i = 0; i < c->n_exp; i++) {
		const struct comm_exp *e = &c->exp[i];
		size_t a, b;

		if (e->held_back)
			continue;
		a = f->rec.seg_start[seg];
		b = seg + 1 < f->rec.nseg ? f->rec.seg_start[seg + 1] : f->rec.n;
		for (int j = 0; j < CFG_JOINTS; j++) {
			double count = 2 * M_PI / f->base.backend.encoders[j].counts_per_rev,
			       mv = 0;

			if (!e->drive[j])
				continue;
			for (size_t k = a; k < b; k++)
				mv = fmax(mv, fabs(f->rec.meas[k * FIT_SIGNALS + j] -
						   f->rec.seg_theta0[seg][j]));
			if (mv < MOVE_MIN_COUNTS * count) {
				snprintf(
				    c->refusal, sizeof(c->refusal),
				    "the backend is not moving the arm: in %s joint %d's hub "
				    "moved by %.3g rad (%.1f encoder counts) under +-%.3g V, where "
				    "the file's model moves it by %.3g rad; check the drive "
				    "(amplifier enabled, wiring, backend.dac) before commissioning",
				    e->name, j + 1, mv, mv / count, e->amp_V[j], e->peak_rad[j]);
				return EXIT_DATAERR;
			}
		}
		seg++;
	}
	return 0;
}

/* Refusals beyond fit's own: a value on its bound, a misfit far above the encoders' count. */
static int judge(struct commission *c, const struct fit *f)
{
	static const char *const sig_names[FIT_SIGNALS] = {"hub angle 1", "hub angle 2", "gauge 1",
							   "gauge 2"};
	double noise[LQG_NY];

	for (int j = 0; j < f->np; j++)
		if (fit_param_vanished(&f->p[j]))
			continue;
		else if (f->p[j].at_bound || fmin(f->p[j].x - f->p[j].lo, f->p[j].hi - f->p[j].x) <
						 COMM_BOUND_REL * (f->p[j].hi - f->p[j].lo)) {
			snprintf(
			    c->refusal, sizeof(c->refusal),
			    "%s is not identified: the fit put it on its bound (%.6g %s, bounds "
			    "%g..%g), where the experiments say only that the best value lies "
			    "beyond; give it other bounds (--params %s=LO:HI) or leave it out",
			    f->p[j].key.path, f->p[j].x, f->p[j].key.unit, f->p[j].lo, f->p[j].hi,
			    f->p[j].key.path);
			return EXIT_DATAERR;
		}
	lqg_noise_defaults(&c->base, noise);
	for (int s = 0; s < FIT_SIGNALS; s++)
		if (!(f->rms_after[s] <= c->max_residual * noise[s])) {
			snprintf(
			    c->refusal, sizeof(c->refusal),
			    "the identified model does not explain the experiments: %s's misfit "
			    "is %.3g %s RMS, %.1f times the sensor's noise (%.3g %s; at most %g "
			    "times: --max-residual), so a value is wrong or an unknown is "
			    "missing from --params",
			    sig_names[s], f->rms_after[s], s < 2 ? "rad" : "m",
			    f->rms_after[s] / noise[s], noise[s], s < 2 ? "rad" : "m",
			    c->max_residual);
			return EXIT_DATAERR;
		}
	return 0;
}

/* RMS of @out - the record, as the bridges' scales at @x read it (fit_misfit). */
static void rms(const struct fit *v, const double *out, const double *x, double r[FIT_SIGNALS])
{
	double ss[FIT_SIGNALS];

	fit_misfit(v, out, x, ss, r);
}

/* The held-back experiments replayed with the identified values and the file's.  Return: 0 or
 * an exit code. */
static int validate(struct commission *c)
{
	const struct fit *f = c->fit;

	for (int i = 0; i < c->n_exp; i++) {
		struct comm_exp *e = &c->exp[i];
		struct cfg_override over = {"model.modes_per_link", c->id_modes_arg};
		struct fit *v;
		char err[CFG_ERR_MAX + 1024];
		double x[FIT_PARAMS_MAX], x0[FIT_PARAMS_MAX], *out, *file, *meas;
		int ret;

		if (!e->held_back)
			continue;
		v = malloc(sizeof(*v));
		if (!v)
			return 1;
		ret = fit_load(v, e->dir, &over, 1, err, sizeof(err));
		if (ret) {
			fprintf(stderr, "flexrig: commission: %s\n", err);
			free(v);
			return EXIT_DATAERR;
		}
		for (int j = 0; j < f->np && !ret; j++) {
			ret = fit_add_param(v, f->p[j].given, err, sizeof(err));
			x[j] = f->p[j].x;
			x0[j] = f->p[j].x0;
		}
		out = ret ? NULL : malloc(v->rec.n * FIT_SIGNALS * sizeof(double));
		file = ret ? NULL : malloc(v->rec.n * FIT_SIGNALS * sizeof(double));
		meas = ret ? NULL : malloc(v->rec.n * FIT_SIGNALS * sizeof(double));
		if (out && file && meas && !fit_replay(v, x, out) && !fit_replay(v, x0, file)) {
			double g[FIT_SIGNALS];

			rms(v, out, x, e->rms_valid);
			rms(v, file, x0, e->rms_file);
			/* measured as the identified bridges' scales read it */
			fit_rig_gains(v, x, g);
			for (size_t k = 0; k < v->rec.n * FIT_SIGNALS; k++)
				meas[k] = g[k % FIT_SIGNALS] * v->rec.meas[k];
			free(c->v_meas);
			free(c->v_pred);
			free(c->v_file);
			c->v_meas = meas;
			c->v_pred = out;
			c->v_file = file;
			c->v_n = v->rec.n;
			c->v_period_s = v->rec.period_s;
		} else {
			ret = -1;
			free(out);
			free(file);
			free(meas);
		}
		fit_free(v);
		free(v);
		if (ret) {
			fprintf(stderr,
				"flexrig: commission: %s: the identified model does not "
				"replay it\n",
				e->name);
			return 1;
		}
	}
	return 0;
}

int comm_identify(struct commission *c)
{
	struct fit_opts o = {.max_iter = 300,
			     .max_corr = c->max_corr,
			     .max_rel_sigma = c->max_rel_sigma,
			     /* the start from the spectra: on the rigs of docs/commission.md
			      * the hub-angle search ended where this one did, a little less
			      * likely, in as many iterations again */
			     .one_search = true,
			     .progress = show_progress,
			     .arg = c};
	char err[CFG_ERR_MAX + 1024];
	struct fit *f = calloc(1, sizeof(*f));
	int ret;

	if (!f) {
		fprintf(stderr, "flexrig: commission: out of memory\n");
		return 1;
	}
	ret = load_runs(c, f);
	if (ret) {
		free(f);
		return ret;
	}
	c->fit = f;
	ret = add_params(c, f);
	if (ret)
		return ret;
	ret = check_moved(c, f);
	if (ret) {
		fprintf(stderr, "flexrig: commission: %s\n", c->refusal);
		return c->fit_code = ret;
	}
	ret = comm_seed(c, f);
	if (ret) {
		fprintf(stderr, "flexrig: commission: the start from the gauges' spectra: %s\n",
			strerror(-ret));
		return c->fit_code = 1;
	}
	if (!c->quiet)
		fprintf(stderr,
			"commission: identifying %d parameters over %d experiments, %zu ticks "
			"(the start from the gauges' spectra: %d model runs, %.1f s)\n",
			f->np, f->rec.nseg, f->rec.n, c->seed_evals, c->seed_wall_s);
	ret = fit_run(f, &o, err, sizeof(err));
	if (c->tty && !c->quiet)
		fputc('\n', stderr);
	c->fit_wall_s = f->wall_s;
	if (ret == FIT_NOT_IDENTIFIABLE || ret == -ENODATA) {
		snprintf(c->refusal, sizeof(c->refusal), "%s", err);
		c->fit_code = EXIT_DATAERR;
	} else if (ret) {
		snprintf(c->refusal, sizeof(c->refusal), "the identification failed: %s", err);
		c->fit_code = 1;
	} else {
		c->fit_code = judge(c, f);
	}
	if (c->fit_code) {
		fprintf(stderr, "flexrig: commission: %s\n", c->refusal);
		return c->fit_code;
	}
	return validate(c);
}
