/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * fit.c - chosen model parameters fitted to a recorded run (the record
 * itself is loaded by fitrec.c).  The observer of daemon/loop.c is
 * replayed over run.csv with candidate values (a new model_init each
 * time: the mode shapes depend on EI and the payload),
 * and GSL's trust-region Levenberg-Marquardt minimises the weighted
 * model-minus-rig error over every tick; a bridge's fitted scale
 * (backend.bridges[].m_per_V) rescales its recorded deflection instead.
 * Runs after an experiment, never in one.  docs/fit.md describes the
 * cost, the bounds, the uncertainties and when a fit is refused.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

#include <gsl/gsl_blas.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_multifit_nlinear.h>

#include "analysis/fit.h"
#include "config/errmsg.h"
#include "hal/clock.h"
#include "hal/hal.h"
#include "hal/runcsv.h"

const char *const fit_signal_names[FIT_SIGNALS] = {"theta1_rad", "theta2_rad", "defl1_m",
						   "defl2_m"};

/* floor of the deflections' residual divisor: below the bridge noise */
#define FIT_DEFL_FLOOR_M 1e-6
/* a parameter whose 100 % change moves the weighted residuals by less is not excited */
#define FIT_MIN_SENSITIVITY 1e-6
/* fits with reweighted signals, at most */
#define FIT_PASSES_MAX 5
/* the search stops when the cost fell by less than this, relative, over FIT_COST_ITERS */
#define FIT_COST_RTOL  1e-7
#define FIT_COST_ITERS 3
/* residual of a candidate the model refuses: a step there is rejected */
#define FIT_REFUSED_RESIDUAL 1e3

/* ---------------------------------------------------------------------- */
/* Parameters                                                             */
/* ---------------------------------------------------------------------- */

/* backend.bridges[i].m_per_V: the scale of bridge i, which reads gauge i */
static bool is_bridge_scale(const struct cfg_param *k)
{
	static const char head[] = "backend.bridges[", tail[] = "].m_per_V";
	size_t n = strlen(k->path), m = sizeof(tail) - 1;

	return !strncmp(k->path, head, sizeof(head) - 1) && n > m &&
	       !strcmp(k->path + n - m, tail) && k->idx >= 0 && k->idx < FIT_SIGNALS - 2;
}

static int parse_bound(const char *s, const char *end, double *v)
{
	char buf[64], *e;

	if (end - s <= 0 || end - s >= (long)sizeof(buf))
		return -EINVAL;
	memcpy(buf, s, (size_t)(end - s));
	buf[end - s] = '\0';
	*v = strtod(buf, &e);
	return *e || !isfinite(*v) ? -EINVAL : 0;
}

int fit_add_param(struct fit *f, const char *spec, char *err, size_t errlen)
{
	struct fit_param *p;
	const char *eq = strchr(spec, '=');
	char key[256], kerr[512];
	double *field;

	if (f->np >= FIT_PARAMS_MAX) {
		errmsg(err, errlen, "at most %d parameters", FIT_PARAMS_MAX);
		return -EINVAL;
	}
	p = &f->p[f->np];
	memset(p, 0, sizeof(*p));
	snprintf(p->given, sizeof(p->given), "%s", spec);
	if (snprintf(key, sizeof(key), "%.*s", eq ? (int)(eq - spec) : (int)strlen(spec), spec) >=
	    (int)sizeof(key)) {
		errmsg(err, errlen, "%s: key too long", spec);
		return -EINVAL;
	}
	if (cfg_param_find(key, &p->key, kerr, sizeof(kerr))) {
		errmsg(err, errlen, "--params %s: %s", spec, kerr);
		return -EINVAL;
	}
	/* the observer is built from rig: and model: alone; a bridge's scale
	 * acts on the record instead (fit_rig_gains) */
	p->gauge = is_bridge_scale(&p->key) ? 2 + p->key.idx : -1;
	if (strncmp(p->key.path, "rig.", 4) && strncmp(p->key.path, "model.", 6) && p->gauge < 0) {
		errmsg(err, errlen,
		       "--params %s: %s is not a parameter of the model (only rig.* and model.* "
		       "keys are, and the bridges' backend.bridges[].m_per_V)",
		       spec, p->key.path);
		return -EINVAL;
	}
	for (int i = 0; i < f->np; i++)
		if (f->p[i].key.off == p->key.off) {
			errmsg(err, errlen, "--params %s: %s is given twice", spec, p->key.path);
			return -EINVAL;
		}
	p->lo = p->key.lo;
	p->hi = p->key.hi;
	field = cfg_param_ptr(&f->base, &p->key);
	/* a bridge's sign is its wiring's: the search stays on the run's side of 0 */
	if (p->gauge >= 0 && !eq) {
		p->lo = *field > 0 ? 0 : p->key.lo;
		p->hi = *field > 0 ? p->key.hi : 0;
	}
	if (eq) {
		const char *colon = strchr(eq + 1, ':');
		double lo, hi;

		if (!colon || parse_bound(eq + 1, colon, &lo) ||
		    parse_bound(colon + 1, colon + 1 + strlen(colon + 1), &hi)) {
			errmsg(err, errlen, "--params %s: bounds must be KEY=LO:HI, two numbers",
			       spec);
			return -EINVAL;
		}
		if (!(lo < hi) || lo < p->key.lo || hi > p->key.hi ||
		    (p->key.lo_open && lo == p->key.lo) || (p->key.hi_open && hi == p->key.hi)) {
			errmsg(
			    err, errlen,
			    "--params %s: bounds must satisfy LO < HI within %s's range %c%.17g, "
			    "%.17g%c",
			    spec, p->key.path, p->key.lo_open ? '(' : '[', p->key.lo, p->key.hi,
			    p->key.hi_open ? ')' : ']');
			return -EINVAL;
		}
		p->lo = lo;
		p->hi = hi;
	}
	p->x0 = *field;
	p->x = p->x0;
	p->guess = NAN;
	p->sigma = NAN;
	f->np++;
	return 0;
}

/*
 * The bounds: x = lo + (hi - lo) / (1 + exp(-z)), a logistic map of the
 * real line onto (lo, hi), so the solver works unbounded in z.  Near a
 * bound of a wide range it is close to a log map (x - lo ~ e^z): the
 * solver takes relative steps, as suits gains, masses and stiffnesses
 * started far below the top of the key table's range.  A best value on a
 * bound sends z far out, where x is within 1e-9 of the range from it.
 * The solver's variable is z's offset from the start's, so that its
 * first trust region (0.3 x the scaled norm of the start, GSL) is small:
 * the search leaves the run's values by small steps and grows them.
 */
static double z_to_x(const struct fit_param *p, double u)
{
	double x = p->lo + (p->hi - p->lo) / (1 + exp(-(p->z0 + u)));

	x = fmin(fmax(x, p->lo), p->hi);
	/* a bound the key table excludes is approached, never taken */
	if (x <= p->lo && p->key.lo_open && p->lo == p->key.lo)
		x = nextafter(p->lo, p->hi);
	if (x >= p->hi && p->key.hi_open && p->hi == p->key.hi)
		x = nextafter(p->hi, p->lo);
	return x;
}

static double dx_dz(const struct fit_param *p, double u)
{
	double s = 1 / (1 + exp(-(p->z0 + u)));

	return (p->hi - p->lo) * s * (1 - s);
}

static double x_to_z(const struct fit_param *p, double x)
{
	return log((x - p->lo) / (p->hi - x)) - p->z0;
}

/* On a bound: within 1e-9 of the range from it. */
static bool on_bound(const struct fit_param *p, double u)
{
	double s = 1 / (1 + exp(-(p->z0 + u)));

	return s < 1e-9 || s > 1 - 1e-9;
}

bool fit_param_vanished(const struct fit_param *p)
{
	if (!p->zero_ok || p->lo != 0)
		return false;
	return p->at_bound ? p->x < 0.5 * p->hi : !(p->x > 2 * p->sigma);
}

/* The size a parameter's uncertainty and sensitivity are measured against. */
static double typical(const struct fit_param *p, double x)
{
	return fmax(fmax(fabs(x), fabs(p->x0)), 1e-3 * (p->hi - p->lo));
}

/* ---------------------------------------------------------------------- */
/* The replay                                                             */
/* ---------------------------------------------------------------------- */

int fit_replay(struct fit *f, const double *x, double *out)
{
	const struct fit_record *r = &f->rec;
	struct model *m = f->m;
	struct model_out mo;
	char err[CFG_ERR_MAX];
	int ret;

	*f->trial = f->base;
	for (int j = 0; x && j < f->np; j++)
		*cfg_param_ptr(f->trial, &f->p[j].key) = x[j];
	if (x && cfg_validate(f->trial, err, sizeof(err)))
		return -EINVAL;
	ret = model_init(m, &f->trial->rig, &f->trial->model, r->period_s, err, sizeof(err));
	if (ret)
		return ret;
	/* daemon/loop.c: at tick 0 the observer is put at the measured hub
	 * angles, rates and modes 0; the outputs at tick k are compared with
	 * the rig's at tick k, then the model steps with tick k's volts */
	for (size_t k = 0, seg = 0; k < r->n; k++) {
		double *o = out + k * FIT_SIGNALS;

		/* each run fitted together starts again at rest, as it did */
		if (seg < (size_t)r->nseg && k == r->seg_start[seg]) {
			memset(m->x, 0, sizeof(m->x));
			m->x[0] = r->seg_theta0[seg][0];
			m->x[1] = r->seg_theta0[seg][1];
			seg++;
		}
		model_outputs(m, m->x, &mo);
		o[0] = mo.theta_rad[0];
		o[1] = mo.theta_rad[1];
		o[2] = mo.gauge_defl_m[0];
		o[3] = mo.gauge_defl_m[1];
		if (!isfinite(o[0] + o[1] + o[2] + o[3]))
			return -EDOM;
		if (k + 1 < r->n && model_step(m, &r->cmd_V[k * 2]))
			return -EDOM;
	}
	return 0;
}

void fit_rig_gains(const struct fit *f, const double *x, double g[FIT_SIGNALS])
{
	for (int s = 0; s < FIT_SIGNALS; s++)
		g[s] = 1;
	for (int j = 0; x && j < f->np; j++)
		if (f->p[j].gauge >= 0)
			g[f->p[j].gauge] = x[j] / f->p[j].x0;
}

void fit_misfit(const struct fit *f, const double *out, const double *x, double ss[FIT_SIGNALS],
		double rms[FIT_SIGNALS])
{
	double g[FIT_SIGNALS];

	fit_rig_gains(f, x, g);
	for (int s = 0; s < FIT_SIGNALS; s++) {
		ss[s] = 0;
		for (size_t k = 0; k < f->rec.n; k++) {
			double e =
			    out[k * FIT_SIGNALS + s] - g[s] * f->rec.meas[k * FIT_SIGNALS + s];

			ss[s] += e * e;
		}
		rms[s] = sqrt(ss[s] / (double)f->rec.n);
	}
}

/* fit_misfit's RMS per signal, and the mean squared weighted residual. */
static double errors(const struct fit *f, const double *out, const double *x,
		     double rms[FIT_SIGNALS])
{
	double cost = 0, ss[FIT_SIGNALS];

	fit_misfit(f, out, x, ss, rms);
	for (int s = 0; s < FIT_SIGNALS; s++)
		cost += ss[s] / (f->scale[s] * f->scale[s]);
	return cost / (double)(f->rec.n * FIT_SIGNALS);
}

/* ---------------------------------------------------------------------- */
/* The fit                                                                */
/* ---------------------------------------------------------------------- */

struct fit_ctx {
	struct fit *f;
	const struct fit_opts *o;
	double *out; /* scratch outputs */
	int refused; /* candidates the model refused */
};

/* Residuals (model - rig) / scale, signal by signal over every tick. */
static int residuals(const gsl_vector *z, void *arg, gsl_vector *r)
{
	struct fit_ctx *c = arg;
	struct fit *f = c->f;
	double x[FIT_PARAMS_MAX], g[FIT_SIGNALS];
	size_t n = f->rec.n;

	for (int j = 0; j < f->np; j++)
		x[j] = z_to_x(&f->p[j], gsl_vector_get(z, (size_t)j));
	f->evaluations++;
	if (fit_replay(f, x, c->out)) {
		c->refused++;
		gsl_vector_set_all(r, FIT_REFUSED_RESIDUAL);
		return GSL_SUCCESS;
	}
	fit_rig_gains(f, x, g);
	for (int s = 0; s < FIT_SIGNALS; s++)
		for (size_t k = 0; k < n; k++)
			gsl_vector_set(r, (size_t)s * n + k,
				       (c->out[k * FIT_SIGNALS + s] -
					g[s] * f->rec.meas[k * FIT_SIGNALS + s]) /
					   f->scale[s]);
	return GSL_SUCCESS;
}

static void on_iteration(const size_t iter, void *arg, const gsl_multifit_nlinear_workspace *w)
{
	struct fit_ctx *c = arg;
	double nrm = gsl_blas_dnrm2(gsl_multifit_nlinear_residual(w));

	if (c->o->progress)
		c->o->progress(c->o->arg, (int)iter, nrm * nrm / (double)w->f->size);
}

/* A hint for a parameter the record does not excite. */
static void not_excited_hint(const struct fit *f, const struct fit_param *p, char *out, size_t len)
{
	out[0] = '\0';
	if (!strncmp(p->key.path, "rig.drive[", 10)) {
		int j = p->key.idx;
		bool driven = false;

		for (size_t k = 0; k < f->rec.n; k++)
			driven |= f->rec.cmd_V[k * 2 + j] != 0;
		if (!driven)
			snprintf(out, len,
				 " (joint %d is never driven: its command is 0 V throughout)",
				 j + 1);
	} else if (p->gauge >= 0) {
		bool bent = false;

		for (size_t k = 0; k < f->rec.n; k++)
			bent |= f->rec.meas[k * FIT_SIGNALS + p->gauge] != 0;
		if (!bent)
			snprintf(out, len, " (gauge %d reads 0 m throughout)", p->gauge - 1);
	}
}

/* Replay at the run's values: the before figures, and the check against run.csv. */
static int replay_before(struct fit *f, char *err, size_t errlen)
{
	double x0[FIT_PARAMS_MAX];
	int ret;

	for (int j = 0; j < f->np; j++)
		x0[j] = f->p[j].x0;
	ret = fit_replay(f, f->np ? x0 : NULL, f->out_before);
	if (ret) {
		errmsg(err, errlen, "%s: the model does not run with the run's own config", f->dir);
		return ret;
	}
	f->replay_ok = true;
	for (int s = 0; s < FIT_SIGNALS; s++) {
		double d = 0, peak = 0;

		for (size_t k = 0; k < f->rec.n; k++) {
			double a = f->out_before[k * FIT_SIGNALS + s];
			double b = f->rec.model_csv[k * FIT_SIGNALS + s];

			d = fmax(d, fabs(a - b));
			peak = fmax(peak, fabs(b));
			if (!isfinite(b))
				d = NAN;
		}
		f->replay_diff[s] = d;
		f->replay_ok &= d <= FIT_REPLAY_REL_TOL * peak + 1e-15;
	}
	return 0;
}

/* The least a signal's divisor may be: one encoder count, or 1 um. */
static double scale_floor(const struct fit *f, int s)
{
	return s < 2 ? 2 * M_PI / f->base.backend.encoders[s].counts_per_rev : FIT_DEFL_FLOOR_M;
}

/* First weights: each signal's RMS on the rig. */
static void first_scales(struct fit *f)
{
	for (int s = 0; s < FIT_SIGNALS; s++) {
		double ss = 0;

		for (size_t k = 0; k < f->rec.n; k++)
			ss += f->rec.meas[k * FIT_SIGNALS + s] * f->rec.meas[k * FIT_SIGNALS + s];
		f->scale[s] = fmax(sqrt(ss / (double)f->rec.n), scale_floor(f, s));
	}
}

/*
 * Reweight: each signal's divisor becomes the RMS of its own misfit at
 * @out and @x (at least its floor), the maximum-likelihood weights when each
 * signal's error has a variance of its own.  A signal the model cannot
 * follow (the gauges see modes the observer lacks) then stops steering
 * the parameters the others determine.  Return: a divisor moved > 5 %.
 */
static bool reweight(struct fit *f, const double *out, const double *x)
{
	double rms[FIT_SIGNALS];
	bool moved = false;

	errors(f, out, x, rms);
	for (int s = 0; s < FIT_SIGNALS; s++) {
		double v = fmax(rms[s], scale_floor(f, s));

		moved |= fabs(v - f->scale[s]) > 0.05 * f->scale[s];
		f->scale[s] = v;
	}
	return moved;
}

/*
 * Refuse parameters the record does not excite: a column of the
 * Jacobian, per unit relative change, whose RMS is below
 * FIT_MIN_SENSITIVITY of the signals' scales.  Return: 0 or FIT_NOT_IDENTIFIABLE.
 */
static int check_excited(struct fit *f, const gsl_matrix *jz, const gsl_vector *z)
{
	size_t n = jz->size1;

	for (int j = 0; j < f->np; j++) {
		struct fit_param *p = &f->p[j];
		double zj = gsl_vector_get(z, (size_t)j);
		gsl_vector_const_view col = gsl_matrix_const_column(jz, (size_t)j);
		double d = dx_dz(p, zj);
		char hint[128];

		p->col_norm = d > 0 ? gsl_blas_dnrm2(&col.vector) / d * typical(p, z_to_x(p, zj)) /
					  sqrt((double)n)
				    : 0;
		if (p->col_norm >= FIT_MIN_SENSITIVITY)
			continue;
		not_excited_hint(f, p, hint, sizeof(hint));
		snprintf(f->reason, sizeof(f->reason),
			 "%s is not identifiable from this record: the model's outputs do not "
			 "change with it (a 100 %% change moves the weighted error by %.1e, "
			 "limit %.0e)%s",
			 p->key.path, p->col_norm, FIT_MIN_SENSITIVITY, hint);
		return FIT_NOT_IDENTIFIABLE;
	}
	return 0;
}

/*
 * Uncertainties and correlations at the solution, and the verdict on
 * them.  A parameter at its bound has no uncertainty there (dx/dz -> 0):
 * it is left out of the covariance, and the others are judged without it.
 */
/* Refuse estimates the record does not determine apart (@worst, the largest
 * correlation, between @wi and @wj) or to within max_rel_sigma. */
static int refuse_uncertain(struct fit *f, const struct fit_opts *o, double worst, int wi, int wj)
{
	if (wi >= 0 && !(worst <= o->max_corr)) {
		snprintf(f->reason, sizeof(f->reason),
			 "%s and %s are not identifiable apart from this record: their estimates "
			 "are correlated at %.4f (limit %g), so the record determines only a "
			 "combination of them; fit one of them, or use a record that moves them "
			 "differently",
			 f->p[wi].key.path, f->p[wj].key.path, f->corr[wi][wj], o->max_corr);
		return FIT_NOT_IDENTIFIABLE;
	}
	for (int j = 0; j < f->np; j++) {
		struct fit_param *p = &f->p[j];
		double rel = p->sigma / typical(p, p->x);

		if (fit_param_vanished(p))
			continue;
		if (!p->at_bound && !(rel <= o->max_rel_sigma)) {
			snprintf(f->reason, sizeof(f->reason),
				 "%s is not identifiable from this record: its 1-sigma uncertainty "
				 "is %.3g %s, %.3g %% of %.6g (limit %g %%)",
				 p->key.path, p->sigma, p->key.unit, 100 * rel, typical(p, p->x),
				 100 * o->max_rel_sigma);
			return FIT_NOT_IDENTIFIABLE;
		}
	}
	return 0;
}

static int judge(struct fit *f, const struct fit_opts *o, gsl_multifit_nlinear_workspace *w)
{
	gsl_matrix *jz = gsl_multifit_nlinear_jac(w), *jf, *cov;
	gsl_vector *z = gsl_multifit_nlinear_position(w);
	double nrm = gsl_blas_dnrm2(gsl_multifit_nlinear_residual(w));
	size_t n = jz->size1, nf = 0, fi[FIT_PARAMS_MAX];
	double s2, d[FIT_PARAMS_MAX], worst = 0;
	int wi = -1, wj = -1;

	for (int i = 0; i < f->np; i++)
		for (int j = 0; j < f->np; j++)
			f->corr[i][j] = i == j ? 1 : NAN;
	for (int j = 0; j < f->np; j++) {
		f->p[j].sigma = NAN;
		if (!f->p[j].at_bound)
			fi[nf++] = (size_t)j;
	}
	if (!nf)
		return 0;
	jf = gsl_matrix_alloc(n, nf);
	cov = gsl_matrix_alloc(nf, nf);
	if (!jf || !cov) {
		gsl_matrix_free(jf);
		gsl_matrix_free(cov);
		return -ENOMEM;
	}
	for (size_t a = 0; a < nf; a++) {
		gsl_vector_const_view src = gsl_matrix_const_column(jz, fi[a]);

		gsl_matrix_set_col(jf, a, &src.vector);
		d[a] = dx_dz(&f->p[fi[a]], gsl_vector_get(z, fi[a]));
	}
	/* the sensitivity check again, at the solution, on the free ones */
	for (size_t a = 0; a < nf; a++) {
		struct fit_param *p = &f->p[fi[a]];
		gsl_vector_const_view col = gsl_matrix_const_column(jf, a);
		double sens =
		    gsl_blas_dnrm2(&col.vector) / d[a] * typical(p, p->x) / sqrt((double)n);

		if (!(sens >= FIT_MIN_SENSITIVITY)) {
			snprintf(
			    f->reason, sizeof(f->reason),
			    "%s is not identifiable from this record: at the fitted values the "
			    "model's outputs do not change with it (a 100 %% change moves the "
			    "weighted error by %.1e, limit %.0e)",
			    p->key.path, sens, FIT_MIN_SENSITIVITY);
			gsl_matrix_free(jf);
			gsl_matrix_free(cov);
			return FIT_NOT_IDENTIFIABLE;
		}
	}
	/* (J'J)^-1 in z, scaled by the residual variance, mapped through dx/dz */
	s2 = nrm * nrm / (double)(n - nf);
	gsl_multifit_nlinear_covar(jf, 0.0, cov);
	for (size_t a = 0; a < nf; a++)
		f->p[fi[a]].sigma = sqrt(s2 * gsl_matrix_get(cov, a, a)) * d[a];
	for (size_t a = 0; a < nf; a++)
		for (size_t b = 0; b < nf; b++) {
			double c = gsl_matrix_get(cov, a, b) /
				   sqrt(gsl_matrix_get(cov, a, a) * gsl_matrix_get(cov, b, b));

			f->corr[fi[a]][fi[b]] = a == b ? 1 : c;
			if (a < b && !(fabs(c) <= worst)) {
				worst = isfinite(c) ? fabs(c) : INFINITY;
				wi = (int)fi[a];
				wj = (int)fi[b];
			}
		}
	gsl_matrix_free(jf);
	gsl_matrix_free(cov);
	return refuse_uncertain(f, o, worst, wi, wj);
}

/* ||f||^2 of the workspace's residuals */
static double cost_of(const gsl_multifit_nlinear_workspace *w)
{
	double nrm = gsl_blas_dnrm2(gsl_multifit_nlinear_residual(w));

	return nrm * nrm;
}

/*
 * GSL's driver (gsl_multifit_nlinear_driver), with one more test: the
 * cost fell by less than FIT_COST_RTOL of itself over the last
 * FIT_COST_ITERS iterations.  GSL 2's own cost test (ftol) is not
 * implemented, and its step and gradient tests at 1e-8 are met only
 * long after the cost has stopped moving: a parameter k sigmas from the
 * minimum raises the cost by k^2 / (residuals - parameters) of itself, so
 * at 1e-7 over three iterations what is left is a few hundredths of a
 * sigma.  Return: as the driver; @info its reason.
 */
static int drive(size_t maxiter, struct fit_ctx *ctx, int *info, gsl_multifit_nlinear_workspace *w)
{
	double hist[FIT_COST_ITERS + 1];
	size_t iter = 0;
	int st;

	hist[0] = cost_of(w);
	on_iteration(0, ctx, w);
	do {
		st = gsl_multifit_nlinear_iterate(w);
		/* no step on the first iteration: nothing better is near */
		if (st == GSL_ENOPROG && iter == 0) {
			*info = st;
			return GSL_EMAXITER;
		}
		++iter;
		on_iteration(iter, ctx, w);
		st = gsl_multifit_nlinear_test(1e-8, 1e-8, 0.0, info, w);
		memmove(hist + 1, hist, sizeof(hist) - sizeof(hist[0]));
		hist[0] = cost_of(w);
		if (st == GSL_CONTINUE && iter >= FIT_COST_ITERS &&
		    hist[FIT_COST_ITERS] - hist[0] <= FIT_COST_RTOL * hist[0]) {
			*info = 3;
			st = GSL_SUCCESS;
		}
	} while (st == GSL_CONTINUE && iter < maxiter);
	if (st == GSL_ETOLF || st == GSL_ETOLX || st == GSL_ETOLG) {
		*info = st;
		st = GSL_SUCCESS;
	}
	if (iter >= maxiter && st != GSL_SUCCESS)
		st = GSL_EMAXITER;
	return st;
}

/*
 * One search from @z: solve, reweight (reweight()), solve again, until
 * the weights settle.  @z and @x get the solution, *@passes the solves.
 * Return: the last GSL status.
 */
static int search(struct fit *f, struct fit_ctx *ctx, gsl_multifit_nlinear_fdf *fdf,
		  gsl_multifit_nlinear_workspace *w, const struct fit_opts *o, gsl_vector *z,
		  double *x, int *passes)
{
	int st, info = 0, used = 0;

	gsl_multifit_nlinear_init(z, fdf, w);
	for (*passes = 1;; (*passes)++) {
		st = drive((size_t)(o->max_iter - used), ctx, &info, w);
		used += (int)gsl_multifit_nlinear_niter(w);
		/* the driver's way of saying that the first step found nothing
		 * better: the new weights' optimum is where the last one was */
		if (st == GSL_EMAXITER && info == GSL_ENOPROG)
			st = GSL_SUCCESS;
		gsl_vector_memcpy(z, w->x);
		for (int j = 0; j < f->np; j++)
			x[j] = z_to_x(&f->p[j], gsl_vector_get(z, (size_t)j));
		if ((st != GSL_SUCCESS && st != GSL_ENOPROG) || *passes == FIT_PASSES_MAX ||
		    used >= o->max_iter || fit_replay(f, x, ctx->out) || !reweight(f, ctx->out, x))
			break;
		gsl_multifit_nlinear_init(z, fdf, w);
	}
	f->iterations += used;
	return st;
}

/* Sum over the signals of log(RMS misfit, at least the floor) at @x; +inf if the model fails. */
static double likelihood_cost(struct fit *f, const double *x, double *out)
{
	double rms[FIT_SIGNALS], l = 0;

	if (fit_replay(f, x, out))
		return INFINITY;
	errors(f, out, x, rms);
	for (int s = 0; s < FIT_SIGNALS; s++)
		l += log(fmax(rms[s], scale_floor(f, s)));
	return l;
}

/* The parameters' starts, inside the bounds and away from them by 1e-3 of their width. */
static void start_inside(struct fit *f, gsl_vector *z)
{
	for (int j = 0; j < f->np; j++) {
		struct fit_param *p = &f->p[j];
		double m = 1e-3 * (p->hi - p->lo);

		p->start = fmin(fmax(isfinite(p->guess) ? p->guess : p->x0, p->lo + m), p->hi - m);
		p->z0 = 0;
		p->z0 = x_to_z(p, p->start);
		gsl_vector_set(z, (size_t)j, 0);
	}
}

/* GSL's trust-region solver for @n residuals in @np variables, on @ctx. */
static gsl_multifit_nlinear_workspace *solver_new(gsl_multifit_nlinear_fdf *fdf,
						  struct fit_ctx *ctx, size_t n, size_t np)
{
	gsl_multifit_nlinear_parameters prm = gsl_multifit_nlinear_default_parameters();

	prm.trs = gsl_multifit_nlinear_trs_lm;
	/* D = I: the variables are offsets of logistic coordinates, alike in
	 * size, and a start on a bound (where dx/dz is small) must not get a
	 * trust region that reaches across the range in its first step */
	prm.scale = gsl_multifit_nlinear_scale_levenberg;
	prm.solver = gsl_multifit_nlinear_solver_qr;
	prm.fdtype = GSL_MULTIFIT_NLINEAR_FWDIFF;
	prm.h_df = 1e-6;
	fdf->f = residuals;
	fdf->df = NULL; /* forward differences, h_df relative */
	fdf->fvv = NULL;
	fdf->n = n;
	fdf->p = np;
	fdf->params = ctx;
	return gsl_multifit_nlinear_alloc(gsl_multifit_nlinear_trust, &prm, n, np);
}

/*
 * Two searches, each reweighted to its fixed point: from every signal
 * weighted by its RMS on the rig, and from the hub angles alone (the
 * deflections 1000 times lighter); the one whose misfits are the more
 * likely (sum of the signals' log RMS misfits, the concentrated
 * likelihood) is kept, in @z and @x, and the workspace is left at it;
 * with o->one_search, the first alone.
 * Return: the kept search's GSL status, or -ENOMEM.
 */
static int two_searches(struct fit *f, struct fit_ctx *ctx, gsl_multifit_nlinear_fdf *fdf,
			gsl_multifit_nlinear_workspace *w, const struct fit_opts *o, gsl_vector *z,
			double *x)
{
	double s0[FIT_SIGNALS], sa[FIT_SIGNALS], xa[FIT_PARAMS_MAX], la, lb;
	gsl_vector *za = gsl_vector_alloc((size_t)f->np);
	int st, sta, pa;

	if (!za)
		return -ENOMEM;
	memcpy(s0, f->scale, sizeof(s0));
	gsl_vector_memcpy(za, z);
	sta = search(f, ctx, fdf, w, o, za, xa, &pa);
	if (o->one_search) { /* the start was placed by other means: the first is kept */
		gsl_vector_memcpy(z, za);
		memcpy(x, xa, sizeof(xa));
		f->passes = pa;
		gsl_vector_free(za);
		gsl_multifit_nlinear_init(z, fdf, w);
		return sta;
	}
	la = likelihood_cost(f, xa, ctx->out);
	memcpy(sa, f->scale, sizeof(sa));
	for (int s = 0; s < FIT_SIGNALS; s++)
		f->scale[s] = s < 2 ? s0[s] : 1e3 * s0[s];
	st = search(f, ctx, fdf, w, o, z, x, &f->passes);
	lb = likelihood_cost(f, x, ctx->out);
	if (!(lb < la) || (st != GSL_SUCCESS && st != GSL_ENOPROG)) {
		gsl_vector_memcpy(z, za);
		memcpy(x, xa, sizeof(xa));
		memcpy(f->scale, sa, sizeof(sa));
		st = sta;
		f->passes = pa;
	}
	gsl_vector_free(za);
	/* the workspace's Jacobian and residuals at the one kept */
	gsl_multifit_nlinear_init(z, fdf, w);
	return st;
}

/* The kept values @x, replayed and judged; f->status says the outcome.  Return: as fit_run. */
static int conclude(struct fit *f, const struct fit_opts *o, gsl_multifit_nlinear_workspace *w,
		    const gsl_vector *z, const double *x, int st, char *err, size_t errlen)
{
	int ret = 0;

	for (int j = 0; j < f->np; j++) {
		f->p[j].x = x[j];
		f->p[j].at_bound = on_bound(&f->p[j], gsl_vector_get(z, (size_t)j));
	}
	if (st == GSL_EMAXITER) {
		snprintf(f->status, sizeof(f->status), "no convergence");
		errmsg(err, errlen, "the fit did not converge within %d iterations (--max-iter)",
		       o->max_iter);
		ret = -ETIMEDOUT;
	} else if (st != GSL_SUCCESS && st != GSL_ENOPROG) {
		snprintf(f->status, sizeof(f->status), "failed");
		errmsg(err, errlen, "the solver stopped: %s", gsl_strerror(st));
		ret = -EIO;
	}
	if (fit_replay(f, x, f->out_after)) {
		errmsg(err, errlen, "the model does not run at the fitted values");
		return ret ? ret : -EDOM;
	}
	/* before and after, with the final weights */
	f->cost_before = errors(f, f->out_before, NULL, f->rms_before);
	f->cost_after = errors(f, f->out_after, x, f->rms_after);
	if (ret)
		return ret;
	ret = judge(f, o, w);
	if (ret == FIT_NOT_IDENTIFIABLE) {
		snprintf(f->status, sizeof(f->status), "not identifiable");
		errmsg(err, errlen, "%s", f->reason);
	} else if (ret) {
		errmsg(err, errlen, "out of memory");
	} else {
		snprintf(f->status, sizeof(f->status), "converged");
	}
	return ret;
}

/* What must hold before any search: parameters, enough ticks, the record replayed. */
static int fit_ready(struct fit *f, char *err, size_t errlen)
{
	size_t n = f->rec.n * FIT_SIGNALS, np = (size_t)f->np;

	if (!f->np) {
		errmsg(err, errlen, "no parameters to fit");
		return -EINVAL;
	}
	if (n <= np) {
		errmsg(err, errlen, "%s: %zu ticks cannot determine %d parameters", f->dir,
		       f->rec.n, f->np);
		return -ENODATA;
	}
	return replay_before(f, err, errlen);
}

int fit_run(struct fit *f, const struct fit_opts *o, char *err, size_t errlen)
{
	gsl_multifit_nlinear_workspace *w = NULL;
	gsl_multifit_nlinear_fdf fdf;
	gsl_error_handler_t *old_handler = gsl_set_error_handler_off();
	struct fit_ctx ctx = {.f = f, .o = o};
	size_t n = f->rec.n * FIT_SIGNALS, np = (size_t)f->np;
	double t0 = mono_s(), x[FIT_PARAMS_MAX];
	gsl_vector *z = NULL;
	int ret, st;

	snprintf(f->status, sizeof(f->status), "failed");
	f->reason[0] = '\0';
	ret = fit_ready(f, err, errlen);
	if (ret) {
		gsl_set_error_handler(old_handler);
		return ret;
	}
	first_scales(f);

	ctx.out = malloc(f->rec.n * FIT_SIGNALS * sizeof(double));
	z = gsl_vector_alloc(np);
	if (!ctx.out || !z) {
		ret = -ENOMEM;
		errmsg(err, errlen, "out of memory");
		goto out;
	}
	start_inside(f, z);
	w = solver_new(&fdf, &ctx, n, np);
	if (!w) {
		ret = -ENOMEM;
		errmsg(err, errlen, "out of memory for the solver");
		goto out;
	}
	gsl_multifit_nlinear_init(z, &fdf, w);
	/* a parameter the record never excites is refused before searching */
	ret = check_excited(f, gsl_multifit_nlinear_jac(w), z);
	if (ret) {
		snprintf(f->status, sizeof(f->status), "not identifiable");
		errmsg(err, errlen, "%s", f->reason);
		goto out;
	}
	st = two_searches(f, &ctx, &fdf, w, o, z, x);
	if (st == -ENOMEM) {
		ret = -ENOMEM;
		errmsg(err, errlen, "out of memory");
		goto out;
	}
	ret = conclude(f, o, w, z, x, st, err, errlen);
out:
	gsl_set_error_handler(old_handler);
	f->wall_s = mono_s() - t0;
	if (w)
		gsl_multifit_nlinear_free(w);
	gsl_vector_free(z);
	free(ctx.out);
	return ret;
}
