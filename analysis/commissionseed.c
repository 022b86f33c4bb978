/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * commissionseed.c - where the identification of `flexrig commission`
 * starts: the links' EI and the payload's mass and inertia chosen so that
 * the model's gauge spectra over the excitation runs match the rig's, by
 * grid searches on the spectra alone.  The least squares that follows
 * (analysis/fit.c) is local, and the frequencies of the modes order its
 * minima: from the file's values, a link 2 softer or more heavily loaded
 * than the file says has its mode below link 1's where the model has it
 * above, and the search ends with the model's modes matched to the rig's
 * others.  A spectrum does not care about the phase drift of an open-loop
 * replay, so the match is found from far away.  docs/commission.md.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "analysis/commission.h"
#include "hal/clock.h"
#include "model/model.h"
#include "model/spectrum.h"

#define SEED_GAUGES 2
/* the band compared: from this fraction of the file's model's lowest mode ... */
#define SEED_BAND_LO 0.4
/* ... to this fraction of the Nyquist frequency */
#define SEED_BAND_HI 0.9
/* the grids' steps, as ratios: EI coarse then fine; the payload's values halve */
#define SEED_EI_COARSE 1.05
#define SEED_EI_FINE   1.01
#define SEED_EI2_FINE  1.025
#define SEED_HALVINGS  7
#define SEED_GRID_MAX  64

/* the parameters the spectra place, by key */
enum { S_EI1, S_EI2, S_MASS, S_INERTIA, S_N };
static const char *const seed_keys[S_N] = {
    "rig.links[0].flexural_rigidity_Nm2",
    "rig.links[1].flexural_rigidity_Nm2",
    "rig.payload.mass_kg",
    "rig.payload.inertia_kgm2",
};

struct seed {
	struct fit *f;
	int idx[S_N];		  /* each one's index in f->p, -1: not fitted */
	double x[FIT_PARAMS_MAX]; /* the candidate */
	double d;		  /* its distance */
	double *out, *y;
	struct spectrum meas[FIT_SEGS_MAX][SEED_GAUGES];
	double f0_hz, f1_hz; /* the band */
	int evals;
};

/* The ticks of segment @s of the record. */
static void seg_ticks(const struct fit *f, int s, size_t *a, size_t *b)
{
	*a = f->rec.seg_start[s];
	*b = s + 1 < f->rec.nseg ? f->rec.seg_start[s + 1] : f->rec.n;
}

/* The amplitude spectrum of gauge @g over segment @s of @sig (n x FIT_SIGNALS). */
static int gauge_spectrum(struct seed *sd, const double *sig, int s, int g, struct spectrum *out)
{
	struct spectrum_opts o = spectrum_default_opts();
	size_t a, b;

	o.window = SPECTRUM_HANN;
	o.pad_factor = 2;
	seg_ticks(sd->f, s, &a, &b);
	for (size_t k = a; k < b; k++)
		sd->y[k - a] = sig[k * FIT_SIGNALS + 2 + g];
	return spectrum_compute(sd->y, b - a, sd->f->rec.period_s, &o, out);
}

/* Cosine similarity of two amplitude spectra in the band; 0 when either is empty there. */
static double similarity(const struct seed *sd, const struct spectrum *p, const struct spectrum *q)
{
	double pq = 0, pp = 0, qq = 0;

	for (size_t i = 0; i < p->nbins && i < q->nbins; i++) {
		double hz = (double)i * p->df_hz;

		if (hz < sd->f0_hz || hz > sd->f1_hz)
			continue;
		pq += p->amp[i] * q->amp[i];
		pp += p->amp[i] * p->amp[i];
		qq += q->amp[i] * q->amp[i];
	}
	return pp > 0 && qq > 0 ? pq / sqrt(pp * qq) : 0;
}

/*
 * The distance of candidate @x from the rig: over every run and gauge,
 * 1 - the cosine similarity of the model's spectrum with the rig's (an
 * amplitude scale, which the drive gain sets, does not count).
 * +inf when the model refuses @x.
 */
static double distance(struct seed *sd, const double *x)
{
	struct fit *f = sd->f;
	double d = 0;

	sd->evals++;
	if (fit_replay(f, x, sd->out))
		return INFINITY;
	for (int s = 0; s < f->rec.nseg; s++)
		for (int g = 0; g < SEED_GAUGES; g++) {
			struct spectrum m;

			if (!sd->meas[s][g].amp)
				continue;
			memset(&m, 0, sizeof(m));
			if (gauge_spectrum(sd, sd->out, s, g, &m))
				return INFINITY;
			d += 1 - similarity(sd, &m, &sd->meas[s][g]);
			spectrum_free(&m);
		}
	return d;
}

/* Parameter @i (a seed_keys index) over @n values: the best kept in sd->x.  */
static void scan(struct seed *sd, int i, const double *v, int n)
{
	int j = sd->idx[i];

	if (j < 0)
		return;
	for (int k = 0; k < n; k++) {
		double keep = sd->x[j], d;

		sd->x[j] = v[k];
		d = distance(sd, sd->x);
		if (d < sd->d)
			sd->d = d;
		else
			sd->x[j] = keep;
	}
}

/* Parameters @i and @k over every pair of @vi x @vk: the best kept in sd->x. */
static void scan2(struct seed *sd, int i, const double *vi, int ni, int k, const double *vk, int nk)
{
	int a = sd->idx[i], b = sd->idx[k];
	double bi, bk;

	if (a < 0 || b < 0) {
		scan(sd, i, vi, ni);
		scan(sd, k, vk, nk);
		return;
	}
	bi = sd->x[a];
	bk = sd->x[b];
	for (int p = 0; p < ni; p++)
		for (int q = 0; q < nk; q++) {
			double d;

			sd->x[a] = vi[p];
			sd->x[b] = vk[q];
			d = distance(sd, sd->x);
			if (d < sd->d) {
				sd->d = d;
				bi = vi[p];
				bk = vk[q];
			}
		}
	sd->x[a] = bi;
	sd->x[b] = bk;
}

/* Inside @p's bounds, as fit starts: 1e-3 of the range from either. */
static double inside(const struct fit_param *p, double v)
{
	double m = 1e-3 * (p->hi - p->lo);

	return fmin(fmax(v, p->lo + m), p->hi - m);
}

/* Values from @p's lower bound to its upper by the ratio @r; with @around > 0, @around
 * (@half values either side) by @r.  Return: how many, in @v. */
static int ratio_grid(const struct fit_param *p, double r, double around, int half, double *v)
{
	int n = 0;

	if (around > 0) {
		for (int k = -half; k <= half && n < SEED_GRID_MAX; k++)
			v[n++] = inside(p, around * pow(r, k));
		return n;
	}
	for (double x = p->lo > 0 ? p->lo : inside(p, p->lo); x <= p->hi && n < SEED_GRID_MAX;
	     x *= r)
		v[n++] = inside(p, x);
	return n;
}

/* A payload quantity's values: its start, and the upper bound halved SEED_HALVINGS times. */
static int payload_grid(const struct fit_param *p, double *v)
{
	int n = 0;

	v[n++] = inside(p, p->lo);
	for (int k = SEED_HALVINGS; k >= 1; k--)
		v[n++] = inside(p, p->lo + (p->hi - p->lo) * ldexp(1, -k));
	return n;
}

/* The grids, in turn: link 1's EI (its mode hardly depends on the payload), link 2's EI
 * with the payload's inertia (link 2's two modes), the mass, and both again finer. */
static void search_grids(struct seed *sd)
{
	const struct fit *f = sd->f;
	double v[SEED_GRID_MAX], w[SEED_GRID_MAX];
	int n, m;

	if (sd->idx[S_EI1] >= 0) {
		n = ratio_grid(&f->p[sd->idx[S_EI1]], SEED_EI_COARSE, 0, 0, v);
		scan(sd, S_EI1, v, n);
	}
	n = sd->idx[S_INERTIA] >= 0 ? payload_grid(&f->p[sd->idx[S_INERTIA]], v) : 0;
	m = sd->idx[S_EI2] >= 0 ? ratio_grid(&f->p[sd->idx[S_EI2]], 1.08, 0, 0, w) : 0;
	scan2(sd, S_INERTIA, v, n, S_EI2, w, m);
	if (sd->idx[S_MASS] >= 0) {
		n = payload_grid(&f->p[sd->idx[S_MASS]], v);
		scan(sd, S_MASS, v, n);
	}
	if (sd->idx[S_INERTIA] >= 0) {
		const struct fit_param *p = &f->p[sd->idx[S_INERTIA]];
		double at = sd->x[sd->idx[S_INERTIA]];

		n = at > 2e-3 * (p->hi - p->lo) ? ratio_grid(p, M_SQRT2, at, 1, v) : 1;
		v[0] = n == 1 ? at : v[0];
	}
	m = sd->idx[S_EI2] >= 0
		? ratio_grid(&f->p[sd->idx[S_EI2]], SEED_EI2_FINE, sd->x[sd->idx[S_EI2]], 3, w)
		: 0;
	scan2(sd, S_INERTIA, v, n, S_EI2, w, m);
	if (sd->idx[S_EI1] >= 0) {
		n = ratio_grid(&f->p[sd->idx[S_EI1]], SEED_EI_FINE, sd->x[sd->idx[S_EI1]], 4, v);
		scan(sd, S_EI1, v, n);
	}
}

/* The band: from SEED_BAND_LO of the file's model's lowest coupled mode to near Nyquist. */
static int band(struct seed *sd)
{
	const struct fit *f = sd->f;
	double hz[2 * MODEL_MODES_MAX];
	char err[CFG_ERR_MAX];
	int k;

	if (model_init(f->m, &f->base.rig, &f->base.model, f->rec.period_s, err, sizeof(err)))
		return -EINVAL;
	k = model_coupled_hz(f->m, 0.0, hz);
	if (k <= 0)
		return -EDOM;
	sd->f0_hz = SEED_BAND_LO * hz[0];
	sd->f1_hz = SEED_BAND_HI * 0.5 / f->rec.period_s;
	return sd->f0_hz < sd->f1_hz ? 0 : -EDOM;
}

/* The rig's spectra, per run and gauge; a gauge that reads nothing has none. */
static int measured(struct seed *sd)
{
	for (int s = 0; s < sd->f->rec.nseg; s++)
		for (int g = 0; g < SEED_GAUGES; g++) {
			struct spectrum *m = &sd->meas[s][g];
			double e = 0;

			if (gauge_spectrum(sd, sd->f->rec.meas, s, g, m))
				return -ENOMEM;
			for (size_t i = 0; i < m->nbins; i++)
				e += m->amp[i] * m->amp[i];
			if (!(e > 0))
				spectrum_free(m);
		}
	return 0;
}

static void seed_free(struct seed *sd)
{
	for (int s = 0; s < FIT_SEGS_MAX; s++)
		for (int g = 0; g < SEED_GAUGES; g++)
			spectrum_free(&sd->meas[s][g]);
	free(sd->out);
	free(sd->y);
}

int comm_seed(struct commission *c, struct fit *f)
{
	struct seed sd;
	double t0 = mono_s(), d0;
	int ret, any = 0;

	memset(&sd, 0, sizeof(sd));
	sd.f = f;
	for (int i = 0; i < S_N; i++) {
		sd.idx[i] = -1;
		for (int j = 0; j < f->np; j++)
			if (!strcmp(f->p[j].key.path, seed_keys[i]))
				sd.idx[i] = j;
		any |= sd.idx[i] >= 0;
	}
	if (!any)
		return 0;
	for (int j = 0; j < f->np; j++)
		sd.x[j] = inside(&f->p[j], f->p[j].x0);
	sd.out = malloc(f->rec.n * FIT_SIGNALS * sizeof(double));
	sd.y = malloc(f->rec.n * sizeof(double));
	ret = !sd.out || !sd.y ? -ENOMEM : band(&sd);
	if (!ret)
		ret = measured(&sd);
	if (ret) {
		seed_free(&sd);
		return ret;
	}
	d0 = sd.d = distance(&sd, sd.x);
	search_grids(&sd);
	for (int i = 0; i < S_N; i++)
		if (sd.idx[i] >= 0)
			f->p[sd.idx[i]].guess = sd.x[sd.idx[i]];
	c->seed_d0 = d0;
	c->seed_d = sd.d;
	c->seed_evals = sd.evals;
	c->seed_wall_s = mono_s() - t0;
	seed_free(&sd);
	return 0;
}
