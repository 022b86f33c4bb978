/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * hal.c - what every backend shares: the choice of backend, the
 * conversion of raw counts and volts with the config's calibration, the
 * clamping of DAC writes, and the safe state on close.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "config/errmsg.h"
#include "hal/hal.h"

/* Backends whose libraries this build lacks are weak and stay NULL. */
extern const struct hal_ops hal_comedi_ops __attribute__((weak));
extern const struct hal_ops hal_can_ops __attribute__((weak));

const struct hal_ops *hal_ops_for(enum cfg_backend b)
{
	switch (b) {
	case CFG_BACKEND_SIM:
		return &hal_sim_ops;
	case CFG_BACKEND_COMEDI:
		return &hal_comedi_ops;
	case CFG_BACKEND_CAN:
		return &hal_can_ops;
	case CFG_BACKEND_REPLAY:
		return &hal_replay_ops;
	}
	return NULL;
}

double hal_counts_to_rad(const struct cfg_encoder *e, int64_t counts)
{
	return (double)e->direction * (double)counts * (2 * M_PI) / e->counts_per_rev;
}

double hal_volts_to_defl(const struct cfg_bridge *b, double volts)
{
	return (volts - b->offset_V) * b->m_per_V;
}

int hal_open(struct hal *h, const struct cfg *cfg, char *err, size_t errlen)
{
	const struct hal_ops *ops = hal_ops_for(cfg->backend.type);
	int ret;

	memset(h, 0, sizeof(*h));
	if (!ops) {
		errmsg(err, errlen, "backend '%s' is not in this build",
		       cfg_backend_name(cfg->backend.type));
		return -ENOTSUP;
	}
	ret = ops->open(cfg, &h->priv, err, errlen);
	if (ret)
		return ret;
	h->ops = ops;
	h->bcfg = &cfg->backend;
	/* open leaves the DACs at 0 V; say so to the device once more */
	ops->safe(h->priv);
	return 0;
}

int hal_read(struct hal *h, int64_t now_ns, struct hal_in *in)
{
	int ret = h->ops->read(h->priv, now_ns, in);

	for (int j = 0; j < HAL_JOINTS; j++) {
		if (!in->converted) {
			in->theta_rad[j] =
				hal_counts_to_rad(&h->bcfg->encoders[j], in->enc_counts[j]);
			in->defl_m[j] = hal_volts_to_defl(&h->bcfg->bridges[j], in->bridge_V[j]);
		}
		if (!isfinite(in->theta_rad[j]) || !isfinite(in->defl_m[j]) ||
		    (in->have_cmd && !isfinite(in->cmd_V[j]))) {
			in->faults |= HAL_FAULT_IO;
			ret = ret ? ret : -EIO;
		}
	}
	return ret;
}

int hal_write(struct hal *h, const struct hal_out *out)
{
	struct hal_out c;

	for (int j = 0; j < HAL_JOINTS; j++) {
		double v = out->dac_V[j], lo = h->bcfg->dac[j].min_V, hi = h->bcfg->dac[j].max_V;

		if (!isfinite(v))
			v = 0.0; /* never pass a NaN to a DAC */
		c.dac_V[j] = v < lo ? lo : v > hi ? hi : v;
	}
	h->last = c;
	return h->ops->write(h->priv, &c);
}

void hal_safe(struct hal *h)
{
	if (!h->ops)
		return;
	memset(&h->last, 0, sizeof(h->last));
	h->ops->safe(h->priv);
}

void hal_reset(struct hal *h, const struct cfg *rig)
{
	if (h->ops && h->ops->reset)
		h->ops->reset(h->priv, rig);
}

void hal_close(struct hal *h)
{
	if (!h->ops)
		return;
	h->ops->safe(h->priv);
	h->ops->close(h->priv);
	memset(h, 0, sizeof(*h));
}
