/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * estimator.c - the steady-state Kalman filter's tick (estimator.h).
 */
#include <math.h>
#include <string.h>

#include "daemon/estimator.h"

int estimator_init(struct estimator *s, const struct model *m, const struct cfg *c,
		   double period_s, char *err, size_t errlen)
{
	int ret;

	memset(s, 0, sizeof(*s));
	ret = lqg_est_design(&s->k, m, c, err, errlen);
	if (ret)
		return ret;
	for (int j = 0; j < 2; j++) /* the HAL's angle is direction * counts * 2 pi / counts_per_rev */
		s->enc_offset_rad[j] = c->backend.encoders[j].direction *
				       c->estimator.encoder_offset_counts * 2 * M_PI /
				       c->backend.encoders[j].counts_per_rev;
	s->diverge_sigma = c->estimator.divergence_sigma;
	s->diverge_ticks = c->estimator.divergence_s > 0
				   ? (int)ceil(c->estimator.divergence_s / period_s - 1e-9)
				   : 0;
	if (c->estimator.divergence_s > 0 && s->diverge_ticks < 1)
		s->diverge_ticks = 1;
	return 0;
}

void estimator_reset(struct estimator *s)
{
	s->primed = false;
	s->over_ticks = 0;
	s->nis = 0;
	memset(s->innov, 0, sizeof(s->innov));
}

void estimator_step(struct estimator *s, const double y_in[LQG_NY], const double u_prev_V[2])
{
	const struct lqg_est *k = &s->k;
	const int n = k->p.n;
	double nu[LQG_NY], w[LQG_NY], worst = 0;
	double y[LQG_NY] = {y_in[0] + s->enc_offset_rad[0], y_in[1] + s->enc_offset_rad[1], y_in[2],
			    y_in[3]};
	int wi = 0;
	bool over = false;

	if (!s->primed) {
		/* at rest where the encoders say: rates and modes unknown, taken as 0 */
		memset(s->xp, 0, sizeof(s->xp));
		s->xp[0] = isfinite(y[0]) ? y[0] : 0;
		s->xp[1] = isfinite(y[1]) ? y[1] : 0;
		s->primed = true;
	} else {
		for (int i = 0; i < n; i++) {
			const double *row = &k->p.phi[i * n];
			double v = k->p.gam[i * LQG_NU] * u_prev_V[0] +
				   k->p.gam[i * LQG_NU + 1] * u_prev_V[1];
			for (int j = 0; j < n; j++)
				v += row[j] * s->x[j];
			s->xp[i] = v;
		}
	}
	for (int i = 0; i < LQG_NY; i++) {
		const double *row = &k->p.c[i * n];
		double v = y[i];
		for (int j = 0; j < n; j++)
			v -= row[j] * s->xp[j];
		nu[i] = isfinite(v) ? v : 0;
	}
	for (int i = 0; i < n; i++) {
		double v = s->xp[i];
		for (int t = 0; t < LQG_NY; t++)
			v += k->m[i * LQG_NY + t] * nu[t];
		s->x[i] = v;
	}
	s->nis = 0;
	for (int i = 0; i < LQG_NY; i++) {
		w[i] = 0;
		for (int t = 0; t < LQG_NY; t++)
			w[i] += k->s_inv[i * LQG_NY + t] * nu[t];
		s->nis += nu[i] * w[i];
		s->innov[i] = nu[i];
		double z = fabs(nu[i]) / k->s_sd[i];
		if (z > worst)
			worst = z, wi = i;
		if (z > s->diverge_sigma)
			over = true;
	}
	for (int j = 0; j < 2; j++) {
		double v = 0;
		for (int i = 0; i < n; i++)
			v += k->p.tip[j][i] * s->x[i];
		s->tip_rad[j] = v;
	}
	if (over) {
		if (s->over_ticks == 0 || worst > s->worst_sigma)
			s->worst = wi, s->worst_sigma = worst;
		s->over_ticks++;
	} else {
		s->over_ticks = 0;
		s->worst_sigma = 0;
	}
}

bool estimator_diverged(const struct estimator *s)
{
	return s->diverge_ticks > 0 && s->over_ticks >= s->diverge_ticks;
}

const char *estimator_signal_name(int i)
{
	static const char *const names[LQG_NY] = {"encoder 1", "encoder 2", "gauge 1", "gauge 2"};

	return i >= 0 && i < LQG_NY ? names[i] : "?";
}
