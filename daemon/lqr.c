/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * lqr.c - the LQR's tick (lqr.h).
 */
#include <math.h>
#include <string.h>

#include "config/errmsg.h"
#include "daemon/lqr.h"

/*
 * The reference model: jerk w^3 (s - r) - 3 w^2 r' - 3 w r'' for setpoint s,
 * a triple pole at -w, whose step response 1 - e^{-wt} (1 + wt + (wt)^2 / 2)
 * rises without overshoot and enters the 2 % band at wt = REF_X98.
 */
#define REF_X98 7.5159

static int ref_init(struct lqr_ref *f, double settle_s, double t_s)
{
	double w, a[9] = {0, 1, 0, 0, 0, 1, 0, 0, 0}, b[3] = {0, 0, 0};

	f->on = settle_s > 0;
	if (!f->on)
		return 0;
	w = REF_X98 / settle_s;
	a[6] = -w * w * w, a[7] = -3 * w * w, a[8] = -3 * w;
	b[2] = w * w * w;
	f->w = w;
	return lqg_c2d(3, 1, a, b, t_s, f->phi, f->gam);
}

void lqr_shape(struct lqr *s, double sp[2][4])
{
	struct lqr_ref *f = &s->ref;
	double w = f->w;

	if (!f->on)
		return;
	for (int j = 0; j < 2; j++) {
		double *r = f->r[j], u = sp[j][0], nx[3];

		if (!f->primed)
			r[0] = u, r[1] = r[2] = 0;
		sp[j][0] = r[0];
		sp[j][1] = r[1];
		sp[j][2] = r[2];
		sp[j][3] = w * w * w * (u - r[0]) - 3 * w * w * r[1] - 3 * w * r[2];
		for (int i = 0; i < 3; i++)
			nx[i] = f->phi[i * 3] * r[0] + f->phi[i * 3 + 1] * r[1] +
				f->phi[i * 3 + 2] * r[2] + f->gam[i] * u;
		memcpy(r, nx, sizeof(nx));
	}
	f->primed = true;
}

int lqr_init(struct lqr *s, const struct lqg_est *k, const struct model *dm, const struct model *om,
	     const struct cfg *c, char *err, size_t errlen)
{
	int ret;

	memset(s, 0, sizeof(*s));
	s->t_s = c->loop.period_ms * 1e-3;
	ret = ref_init(&s->ref, c->control.lqr.prefilter_s, s->t_s);
	if (ret) {
		errmsg(err, errlen, "control.lqr.prefilter_s: its reference model: %s",
		       strerror(-ret));
		return ret;
	}
	ret = lqg_ctl_design(&s->g, k, dm, om, c, err, errlen);
	if (ret)
		return ret;
	s->band_rad = c->control.lqr.integral_band_rad;
	for (int j = 0; j < 2; j++) {
		double lim = fmin(c->control.joints[j].limit_V, c->safety.dac_limit_V[j]);

		s->lo_V[j] = fmax(-lim, c->backend.dac[j].min_V);
		s->hi_V[j] = fmin(lim, c->backend.dac[j].max_V);
	}
	return 0;
}

void lqr_reset(struct lqr *s)
{
	s->uff_prev_V[0] = s->uff_prev_V[1] = 0;
	s->z[0] = s->z[1] = 0;
	s->ref.primed = false;
}

void lqr_step(struct lqr *s, const double *xhat, const double u_prev_V[2], const double sp[2][4],
	      double out_V[2])
{
	const struct lqg_ctl *g = &s->g;
	const int n = g->n / 2;
	double acc[2] = {sp[0][2], sp[1][2]}, jerk[2] = {sp[0][3], sp[1][3]};
	bool ok = true, clipped = false;

	/* the reference: the links bent as the planned acceleration bends them */
	for (int q = 0; q < n; q++) {
		s->xref[q] = g->fq[q][0] * acc[0] + g->fq[q][1] * acc[1];
		s->xref[n + q] = g->fq[q][0] * jerk[0] + g->fq[q][1] * jerk[1];
	}
	for (int j = 0; j < 2; j++) {
		double bend = 0, bend_rate = 0;

		if (g->tip) /* the setpoint is the tip's: the hub lags it by the bending */
			for (int q = 2; q < n; q++) {
				bend += g->tip_q[j][q] * s->xref[q];
				bend_rate += g->tip_q[j][q] * s->xref[n + q];
			}
		s->xref[j] = sp[j][0] - bend;
		s->xref[n + j] = sp[j][1] - bend_rate;
	}
	for (int i = 0; i < 2; i++)
		s->uff_V[i] =
		    g->fu[i][0] * acc[0] + g->fu[i][1] * acc[1] + g->fv[i] * s->xref[n + i];
	for (int i = 0; i < 2; i++) {
		double u = s->uff_V[i];

		for (int j = 0; j < g->n; j++)
			u -= g->kx[i][j] * (xhat[j] - s->xref[j]);
		for (int j = 0; j < 2; j++)
			u -= g->ku[i][j] * (u_prev_V[j] - s->uff_prev_V[j]);
		for (int j = 0; j < g->ni; j++)
			u -= g->ki[i][j] * s->z[j];
		out_V[i] = u;
		if (!isfinite(u))
			ok = false;
	}
	for (int i = 0; i < 2; i++) {
		double u = ok ? out_V[i] : 0;
		out_V[i] = u < s->lo_V[i] ? s->lo_V[i] : u > s->hi_V[i] ? s->hi_V[i] : u;
		if (out_V[i] != u)
			clipped = true;
		s->uff_prev_V[i] = s->uff_V[i];
	}
	for (int j = 0; ok && !clipped && j < g->ni; j++) {
		double e = -s->xref[j]; /* the hub's target (the tip's less its bending) */
		for (int q = 0; q < g->n; q++)
			e += g->ang[j][q] * xhat[q];
		e = e < -s->band_rad ? -s->band_rad : e > s->band_rad ? s->band_rad : e;
		s->z[j] += s->t_s * e;
	}
}
