/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * pd_strain.c - the textbook flexible-arm law as a flexrig controller
 * plugin: per joint a PD on the hub angle, the rate from the encoder
 * through a first-order filter, plus strain feedback that damps the
 * link's vibration:
 *
 *     u = kp (sp - theta) + kd (sp_rate - rate) + ks defl
 *
 * Parameters (control.plugin.params): kp1, kp2 (V/rad), kd1, kd2
 * (V s/rad), ks1, ks2 (V/m), tau (s, the rate filter); the defaults are
 * config/paper-pid.yaml's gains with 300 V/m of strain feedback on link 1
 * (docs/closed-loop.md).  The output is clipped to the daemon's limits
 * (out_lo_V, out_hi_V): a law that saturates says so itself, and one that
 * keeps asking for more than the limits is stopped.
 *
 * Build: cc -shared -fPIC -O2 -I/usr/include/flexrig -o pd_strain.so pd_strain.c
 */
#include <stdlib.h>

#include "controller.h"

struct pd {
	double kp[2], kd[2], ks[2], alpha, dt, lo[2], hi[2];
	int primed;
	double prev[2], rate[2];
};

static int pd_init(const struct flexrig_ctl_setup *s, void **state, char *err, size_t errlen)
{
	static const char *const names[3][2] = {{"kp1", "kp2"}, {"kd1", "kd2"}, {"ks1", "ks2"}};
	static const double defs[3][2] = {{1.0, 0.6}, {0.45, 0.13}, {300, 0}};
	struct pd *p = calloc(1, sizeof(*p));
	double tau;

	if (!p) {
		snprintf(err, errlen, "out of memory");
		return -1;
	}
	for (int j = 0; j < 2; j++)
		if (flexrig_param_double(s, names[0][j], defs[0][j], &p->kp[j], err, errlen) ||
		    flexrig_param_double(s, names[1][j], defs[1][j], &p->kd[j], err, errlen) ||
		    flexrig_param_double(s, names[2][j], defs[2][j], &p->ks[j], err, errlen))
			goto fail;
	if (flexrig_param_double(s, "tau", 0.005, &tau, err, errlen))
		goto fail;
	if (tau < 0 || p->kp[0] <= 0 || p->kp[1] <= 0) {
		snprintf(err, errlen, "kp1 and kp2 must be > 0 and tau >= 0");
		goto fail;
	}
	for (int j = 0; j < 2; j++) {
		p->lo[j] = s->out_lo_V[j];
		p->hi[j] = s->out_hi_V[j];
	}
	p->dt = s->period_s;
	p->alpha = s->period_s / (tau + s->period_s);
	*state = p;
	return 0;
fail:
	free(p);
	return -1;
}

static void pd_reset(void *state)
{
	struct pd *p = state;

	p->primed = 0;
	p->rate[0] = p->rate[1] = 0;
}

static void pd_step(void *state, const struct flexrig_ctl_input *in, double out_V[2])
{
	struct pd *p = state;

	for (int j = 0; j < 2; j++) {
		double raw = p->primed ? (in->hub_rad[j] - p->prev[j]) / p->dt : 0;

		p->rate[j] += p->alpha * (raw - p->rate[j]);
		p->prev[j] = in->hub_rad[j];
		double u = p->kp[j] * (in->sp_rad[j] - in->hub_rad[j]) +
			   p->kd[j] * (in->sp_rate_rad_per_s[j] - p->rate[j]) +
			   p->ks[j] * in->defl_m[j];

		out_V[j] = u < p->lo[j] ? p->lo[j] : u > p->hi[j] ? p->hi[j] : u;
	}
	p->primed = 1;
}

static void pd_fini(void *state)
{
	free(state);
}

FLEXRIG_CONTROLLER_EXPORT const struct flexrig_controller flexrig_controller = {
    .abi_version = FLEXRIG_CONTROLLER_ABI,
    .name = "pd-strain",
    .version = "1.0",
    .init = pd_init,
    .reset = pd_reset,
    .step = pd_step,
    .fini = pd_fini,
};
