/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * shaper.c - ZV, ZVD and EI input shapers for one damped mode, their
 * rounding to the loop period, and their residual vibration.  Pure maths;
 * the daemon designs from the model's modes (model/shaping.c) at init and
 * profile.c convolves in the tick.  docs/shaping.md has the derivations.
 */
#include <complex.h>
#include <errno.h>
#include <math.h>
#include <stdbool.h>
#include <string.h>

#include "model/shaper.h"

#define SHAPER_ON_SAMPLE 1e-9 /* an impulse this close (in periods) to a sample is on it */
#define SHAPER_ROWS	 5    /* constraints at most: sum, S(p0), S'(p0) */
#define SHAPER_COLS	 (3 * SHAPER_MAX)

/* The design pole p0 = -zeta w + i w_d, rad/s. */
static double complex pole(double hz, double zeta)
{
	double w = 2 * M_PI * hz;

	return -zeta * w + I * w * sqrt(1 - zeta * zeta);
}

/* S(p) = sum A e^{-p t} and its derivative S'(p) = -sum A t e^{-p t}. */
static double complex transfer(const struct shaper *s, double complex p, double complex *ds)
{
	double complex v = 0, dv = 0;

	for (int i = 0; i < s->n; i++) {
		double complex e = s->amp[i] * cexp(-p * s->t_s[i]);

		v += e;
		dv -= s->t_s[i] * e;
	}
	if (ds)
		*ds = dv;
	return v;
}

double shaper_vibration(const struct shaper *s, double hz, double zeta)
{
	return cabs(transfer(s, pole(hz, zeta), NULL));
}

double shaper_duration_s(const struct shaper *s)
{
	return s->n ? s->t_s[s->n - 1] : 0.0;
}

int shaper_design(struct shaper *s, enum cfg_shaper_type type, double hz, double zeta,
		  double vtol)
{
	double rz, k, td, v, norm;

	memset(s, 0, sizeof(*s));
	if (!(hz > 0) || !isfinite(hz) || !(zeta >= 0 && zeta < 1))
		return -EINVAL;
	rz = sqrt(1 - zeta * zeta);
	k = exp(-zeta * M_PI / rz);
	td = 1 / (hz * rz); /* damped period */
	switch (type) {
	case CFG_SHAPER_ZV:
		/* Singer & Seering: the second impulse cancels the first's vibration */
		s->n = 2;
		s->t_s[1] = td / 2;
		s->amp[0] = 1 / (1 + k);
		s->amp[1] = k / (1 + k);
		return 0;
	case CFG_SHAPER_ZVD:
		/* ZV convolved with itself: a double zero of V at the design pole */
		s->n = 3;
		s->t_s[1] = td / 2;
		s->t_s[2] = td;
		norm = (1 + k) * (1 + k);
		s->amp[0] = 1 / norm;
		s->amp[1] = 2 * k / norm;
		s->amp[2] = k * k / norm;
		return 0;
	case CFG_SHAPER_EI:
		if (!(vtol > 0 && vtol < 1))
			return -EINVAL;
		/*
		 * At the design pole each impulse's vibration is A_i e^{zeta w t_i}
		 * = A_i K^{-2 t_i / Td} along +/-1, so these amplitudes give the
		 * undamped EI's vector diagram, (1+v)/4 - (1-v)/2 + (1+v)/4 = v,
		 * scaled by 1/N: V(w0) = v / N(v) with N(v) = ((1+K)^2 + v (1-K)^2) / 4.
		 * Solving v / N(v) = vtol for v gives V(w0) = vtol exactly.
		 */
		v = vtol * (1 + k) * (1 + k) / 4 / (1 - vtol * (1 - k) * (1 - k) / 4);
		s->n = 3;
		s->t_s[1] = td / 2;
		s->t_s[2] = td;
		s->amp[0] = (1 + v) / 4;
		s->amp[1] = (1 - v) / 2 * k;
		s->amp[2] = (1 + v) / 4 * k * k;
		norm = s->amp[0] + s->amp[1] + s->amp[2];
		for (int i = 0; i < 3; i++)
			s->amp[i] /= norm;
		return 0;
	case CFG_SHAPER_NONE:
	default:
		return -EINVAL;
	}
}

/* Solve the m x m system @a y = @b (row-major, m <= SHAPER_ROWS) in place; -EDOM if singular. */
static int solve_small(int m, double a[SHAPER_ROWS][SHAPER_ROWS], double *b)
{
	double scale = 0;

	for (int i = 0; i < m; i++)
		for (int j = 0; j < m; j++)
			scale = fmax(scale, fabs(a[i][j]));
	for (int c = 0; c < m; c++) {
		int piv = c;

		for (int r = c + 1; r < m; r++)
			if (fabs(a[r][c]) > fabs(a[piv][c]))
				piv = r;
		if (!(fabs(a[piv][c]) > 1e-12 * scale))
			return -EDOM;
		if (piv != c) {
			for (int j = 0; j < m; j++) {
				double t = a[c][j];
				a[c][j] = a[piv][j];
				a[piv][j] = t;
			}
			double t = b[c];
			b[c] = b[piv];
			b[piv] = t;
		}
		for (int r = c + 1; r < m; r++) {
			double f = a[r][c] / a[c][c];

			for (int j = c; j < m; j++)
				a[r][j] -= f * a[c][j];
			b[r] -= f * b[c];
		}
	}
	for (int c = m - 1; c >= 0; c--) {
		for (int j = c + 1; j < m; j++)
			b[c] -= a[c][j] * b[j];
		b[c] /= a[c][c];
	}
	return 0;
}

/* Has any unknown been held at 0? */
static bool worst_seen(const bool *out, int u)
{
	for (int j = 0; j < u; j++)
		if (out[j])
			return true;
	return false;
}

/* Add weight @w at sample @k to the unknowns (@idx ascending, merged). */
static void add_sample(long *idx, double *w0, int *u, long k, double w)
{
	int i;

	for (i = 0; i < *u && idx[i] < k; i++)
		;
	if (i < *u && idx[i] == k) {
		w0[i] += w;
		return;
	}
	memmove(idx + i + 1, idx + i, sizeof(*idx) * (size_t)(*u - i));
	memmove(w0 + i + 1, w0 + i, sizeof(*w0) * (size_t)(*u - i));
	idx[i] = k;
	w0[i] = w;
	(*u)++;
}

/*
 * The weights nearest to the prior @w0 (least squares) with C w = rhs, over
 * the unknowns not yet @out: w = w0 + C' (C C')^-1 (rhs - C w0).
 * Return: 0 or -EDOM (fewer unknowns than conditions, or singular).
 */
static int nearest(int m, int u, double cm[SHAPER_ROWS][SHAPER_COLS], const double *rhs0,
		   const double *w0, const bool *out, double *w)
{
	double gram[SHAPER_ROWS][SHAPER_ROWS], r[SHAPER_ROWS];
	int live = 0, ret;

	for (int j = 0; j < u; j++)
		live += !out[j];
	if (live < m)
		return -EDOM;
	for (int a = 0; a < m; a++) {
		r[a] = rhs0[a];
		for (int j = 0; j < u; j++)
			if (!out[j])
				r[a] -= cm[a][j] * w0[j];
		for (int b = 0; b < m; b++) {
			gram[a][b] = 0;
			for (int j = 0; j < u; j++)
				if (!out[j])
					gram[a][b] += cm[a][j] * cm[b][j];
		}
	}
	ret = solve_small(m, gram, r);
	if (ret)
		return ret;
	for (int j = 0; j < u; j++) {
		w[j] = 0;
		if (out[j])
			continue;
		w[j] = w0[j];
		for (int a = 0; a < m; a++)
			w[j] += cm[a][j] * r[a];
	}
	return 0;
}

int shaper_round(struct shaper *d, const struct shaper *c, double hz, double zeta,
		 double period_s, double *bad_t_s)
{
	long idx[SHAPER_COLS];
	double w0[SHAPER_COLS], cm[SHAPER_ROWS][SHAPER_COLS], rhs[SHAPER_ROWS], w[SHAPER_COLS];
	bool out[SHAPER_COLS] = {false};
	double complex p0 = pole(hz, zeta), s0, ds0;
	double wn = 2 * M_PI * hz; /* scales the slope rows to the others' size */
	int u = 0, m, ret, worst;

	memset(d, 0, sizeof(*d));
	if (!(period_s > 0) || c->n < 1 || c->n > SHAPER_MAX || !(hz > 0) ||
	    !(zeta >= 0 && zeta < 1))
		return -EINVAL;
	/*
	 * The unknowns: the sample nearest each impulse and its two neighbours
	 * (t = 0 stays on sample 0); the prior splits the impulse linearly
	 * between the two samples either side of it.  The third sample leaves
	 * a free weight per impulse, so that an impulse near a sample need not
	 * push its small share negative.
	 */
	for (int i = 0; i < c->n; i++) {
		double x = c->t_s[i] / period_s, f;
		long k = lround(x);

		if (c->t_s[i] == 0) {
			add_sample(idx, w0, &u, 0, c->amp[i]);
			continue;
		}
		f = x - (double)k; /* in [-1/2, 1/2] */
		if (fabs(f) < SHAPER_ON_SAMPLE)
			f = 0;
		add_sample(idx, w0, &u, k, c->amp[i] * (1 - fabs(f)));
		if (k > 0)
			add_sample(idx, w0, &u, k - 1, f < 0 ? c->amp[i] * -f : 0);
		add_sample(idx, w0, &u, k + 1, f > 0 ? c->amp[i] * f : 0);
	}
	/* the conditions C w = rhs: sum, S(p0), and S'(p0) for three impulses or more */
	m = c->n >= 3 ? 5 : 3;
	s0 = transfer(c, p0, &ds0);
	rhs[0] = 1;
	rhs[1] = creal(s0);
	rhs[2] = cimag(s0);
	rhs[3] = creal(ds0) * wn;
	rhs[4] = cimag(ds0) * wn;
	for (int j = 0; j < u; j++) {
		double t = (double)idx[j] * period_s;
		double complex e = cexp(-p0 * t);

		cm[0][j] = 1;
		cm[1][j] = creal(e);
		cm[2][j] = cimag(e);
		cm[3][j] = creal(-t * e) * wn;
		cm[4][j] = cimag(-t * e) * wn;
	}
	/* a weight that comes out negative is held at 0 and the rest solved again */
	for (;;) {
		ret = nearest(m, u, cm, rhs, w0, out, w);
		if (ret == -EDOM && worst_seen(out, u))
			ret = -ERANGE; /* what was left after the negatives cannot meet the conditions */
		if (ret)
			goto err_bad;
		worst = -1;
		for (int j = 0; j < u; j++)
			if (!out[j] && w[j] < -1e-12 && (worst < 0 || w[j] < w[worst]))
				worst = j;
		if (worst < 0)
			break;
		out[worst] = true;
		if (bad_t_s)
			*bad_t_s = (double)idx[worst] * period_s;
	}
	for (int j = 0; j < u; j++) {
		if (w[j] <= 1e-12)
			continue; /* an empty sample: no impulse */
		if (d->n == SHAPER_MAX) {
			ret = -EDOM;
			goto err_bad;
		}
		d->t_s[d->n] = (double)idx[j] * period_s;
		d->amp[d->n] = w[j];
		d->n++;
	}
	return 0;

err_bad:
	memset(d, 0, sizeof(*d));
	return ret;
}

void shaper_round_nearest(struct shaper *d, const struct shaper *c, double period_s)
{
	*d = *c;
	for (int i = 0; i < d->n; i++)
		d->t_s[i] = round(c->t_s[i] / period_s) * period_s;
}
