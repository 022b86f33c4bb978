/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * lqr.c - flexrig's own LQR (control.type lqr, daemon/lqr.c) as a
 * controller plugin: the same law on the same design, which the daemon
 * hands every plugin when the Kalman filter runs (the setup's lqr_*
 * fields).  A run with it matches the built-in LQR's run.csv; it shows
 * the ABI carries what a state-feedback law needs.
 *
 *     xref: the links bent as the planned acceleration bends them,
 *           the hub (or tip) angle and rate at the setpoint's
 *     u = uff - kx (xhat - xref) - ku (u_prev - uff_prev), clipped
 *
 * No parameters.  Needs estimator.type kalman.
 * Build: cc -shared -fPIC -O2 -I/usr/include/flexrig -o lqr.so lqr.c
 */
#include <math.h>
#include <stdlib.h>

#include "controller.h"

struct lqr {
	const struct flexrig_ctl_setup *s;
	double uff_prev[2], uff[2], z[2]; /* z: the integrals of the angle errors, rad s */
	double *xref;
};

static int lqr_init(const struct flexrig_ctl_setup *s, void **state, char *err, size_t errlen)
{
	struct lqr *p;

	if (!s->have_lqr) {
		snprintf(err, errlen,
			 s->have_estimator
			     ? "the config's control.lqr design was refused"
			     : "needs estimator.type kalman (it feeds back the estimate)");
		return -1;
	}
	p = calloc(1, sizeof(*p));
	if (p)
		p->xref = calloc((size_t)s->nx, sizeof(double));
	if (!p || !p->xref) {
		if (p)
			free(p);
		snprintf(err, errlen, "out of memory");
		return -1;
	}
	p->s = s;
	*state = p;
	return 0;
}

static void lqr_reset(void *state)
{
	struct lqr *p = state;

	p->uff_prev[0] = p->uff_prev[1] = 0;
	p->z[0] = p->z[1] = 0;
}

static void lqr_step(void *state, const struct flexrig_ctl_input *in, double out_V[2])
{
	struct lqr *p = state;
	const struct flexrig_ctl_setup *s = p->s;
	const int nx = s->nx, n = nx / 2;
	const double *acc = in->sp_acc_rad_per_s2, *jerk = in->sp_jerk_rad_per_s3;
	double *xref = p->xref;
	int ok = 1, clipped = 0;

	for (int q = 0; q < n; q++) {
		xref[q] = s->lqr_fq[q * 2] * acc[0] + s->lqr_fq[q * 2 + 1] * acc[1];
		xref[n + q] = s->lqr_fq[q * 2] * jerk[0] + s->lqr_fq[q * 2 + 1] * jerk[1];
	}
	for (int j = 0; j < 2; j++) {
		double bend = 0, bend_rate = 0;

		if (s->lqr_tip)
			for (int q = 2; q < n; q++) {
				bend += s->lqr_tip_q[j * n + q] * xref[q];
				bend_rate += s->lqr_tip_q[j * n + q] * xref[n + q];
			}
		xref[j] = in->sp_rad[j] - bend;
		xref[n + j] = in->sp_rate_rad_per_s[j] - bend_rate;
	}
	for (int i = 0; i < 2; i++)
		p->uff[i] = s->lqr_fu[i * 2] * acc[0] + s->lqr_fu[i * 2 + 1] * acc[1] +
			    s->lqr_fv[i] * xref[n + i];
	for (int i = 0; i < 2; i++) {
		double u = p->uff[i];

		for (int j = 0; j < nx; j++)
			u -= s->lqr_kx[i * nx + j] * (in->xhat[j] - xref[j]);
		for (int j = 0; j < 2; j++)
			u -= s->lqr_ku[i * 2 + j] * (in->prev_V[j] - p->uff_prev[j]);
		for (int j = 0; j < s->lqr_ni; j++)
			u -= s->lqr_ki[i * s->lqr_ni + j] * p->z[j];
		out_V[i] = u;
		if (!isfinite(u))
			ok = 0;
	}
	for (int i = 0; i < 2; i++) {
		double u = ok ? out_V[i] : 0;

		out_V[i] = u < s->out_lo_V[i]	? s->out_lo_V[i]
			   : u > s->out_hi_V[i] ? s->out_hi_V[i]
						: u;
		if (out_V[i] != u)
			clipped = 1;
		p->uff_prev[i] = p->uff[i];
	}
	/* the integrals, on a tick that was not clipped: the hub's angle against its target */
	for (int j = 0; ok && !clipped && j < s->lqr_ni; j++) {
		double e = -xref[j], band = s->lqr_integral_band_rad;

		for (int q = 0; q < nx; q++)
			e += s->lqr_ang[j * nx + q] * in->xhat[q];
		e = e < -band ? -band : e > band ? band : e;
		p->z[j] += s->period_s * e;
	}
}

static void lqr_fini(void *state)
{
	struct lqr *p = state;

	free(p->xref);
	free(p);
}

FLEXRIG_CONTROLLER_EXPORT const struct flexrig_controller flexrig_controller = {
    .abi_version = FLEXRIG_CONTROLLER_ABI,
    .name = "lqr",
    .version = "1.0",
    .init = lqr_init,
    .reset = lqr_reset,
    .step = lqr_step,
    .fini = lqr_fini,
};
