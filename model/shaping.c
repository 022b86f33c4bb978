/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * shaping.c - from profile.shaper to the impulses the tick applies: the
 * observer model is built from the config as the loop builds it, its
 * damped coupled modes found (model_damped_modes), the chosen one's
 * natural frequency and damping ratio taken (or the overrides), the
 * continuous shaper designed and rounded to the loop period.  Init only.
 */
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "config/errmsg.h"
#include "model/model.h"
#include "model/shaping.h"

static void set_key(const char **key, const char *k)
{
	if (key)
		*key = k;
}

int shaping_design(struct shaping *sh, const struct cfg *c, const char **key, char *err,
		   size_t errlen)
{
	const struct cfg_shaper *cs = &c->shaper;
	struct model_mode modes[2 * MODEL_MODES_MAX];
	struct model *m;
	double bad_t = NAN;
	int n, ret;

	memset(sh, 0, sizeof(*sh));
	sh->type = cs->type;
	if (cs->type == CFG_SHAPER_NONE)
		return 0;
	sh->mode = cs->mode;
	sh->vtol = cs->vtol;
	sh->period_s = c->loop.period_ms * 1e-3;
	sh->model_hz = sh->model_zeta = NAN;
	m = malloc(sizeof(*m));
	if (!m) {
		errmsg(err, errlen, "out of memory for the shaper's model");
		set_key(key, "profile.shaper.type");
		return -ENOMEM;
	}
	ret = model_init(m, &c->rig, &c->model, sh->period_s, err, errlen);
	if (ret) {
		set_key(key, "model");
		goto out;
	}
	n = model_damped_modes(m, c->model.pose_theta2_rad, modes);
	if (n < 0) {
		ret = n;
		errmsg(err, errlen, "the model's coupled modes could not be found (%s)",
		       strerror(-n));
		set_key(key, "profile.shaper.type");
		goto out;
	}
	if (cs->mode > n) {
		ret = -EINVAL;
		errmsg(err, errlen,
		       "the model has %d underdamped coupled flexible modes, asked for mode %d", n,
		       cs->mode);
		set_key(key, "profile.shaper.mode");
		goto out;
	}
	sh->model_hz = modes[cs->mode - 1].natural_hz;
	sh->model_zeta = modes[cs->mode - 1].damping_ratio;
	sh->hz = cs->frequency_hz > 0 ? cs->frequency_hz : sh->model_hz;
	sh->zeta = cs->damping_ratio >= 0 ? cs->damping_ratio : sh->model_zeta;
	ret = shaper_design(&sh->cont, cs->type, sh->hz, sh->zeta, cs->vtol);
	if (ret) {
		errmsg(err, errlen, "no %s shaper for %.4g Hz, damping ratio %.4g",
		       cfg_shaper_type_name(cs->type), sh->hz, sh->zeta);
		set_key(key, "profile.shaper.type");
		goto out;
	}
	ret = shaper_round(&sh->disc, &sh->cont, sh->hz, sh->zeta, sh->period_s, &bad_t);
	if (ret == -ERANGE) {
		errmsg(err, errlen,
		       "the %s shaper of mode %d (%.4g Hz, half period %.4g ms) rounded to the "
		       "%.4g ms loop period would need a negative impulse at %.4g s; use a "
		       "shorter loop.period_ms, a lower mode or another type",
		       cfg_shaper_type_name(cs->type), cs->mode, sh->hz,
		       500 / (sh->hz * sqrt(1 - sh->zeta * sh->zeta)), sh->period_s * 1e3, bad_t);
	} else if (ret) {
		errmsg(err, errlen,
		       "the %s shaper of mode %d (%.4g Hz, half period %.4g ms) cannot be rounded "
		       "to the %.4g ms loop period: too few samples per period; use a shorter "
		       "loop.period_ms or a lower mode",
		       cfg_shaper_type_name(cs->type), cs->mode, sh->hz,
		       500 / (sh->hz * sqrt(1 - sh->zeta * sh->zeta)), sh->period_s * 1e3);
	}
	if (ret) {
		ret = -EINVAL;
		set_key(key, "profile.shaper.type");
	}
out:
	free(m);
	return ret;
}

int shaping_check(const struct cfg *c, const char **key, char *msg, size_t len)
{
	struct shaping sh;

	return shaping_design(&sh, c, key, msg, len);
}

static json_t *impulses(const struct shaper *s)
{
	json_t *a = json_array();

	for (int i = 0; a && i < s->n; i++)
		json_array_append_new(a, json_pack("[f, f]", s->t_s[i], s->amp[i]));
	return a;
}

json_t *shaping_json(const struct shaping *sh)
{
	if (sh->type == CFG_SHAPER_NONE)
		return json_pack("{s:s}", "type", "none");
	return json_pack("{s:s, s:i, s:f, s:f, s:f, s:f, s:f, s:f, s:o, s:o}", "type",
			 cfg_shaper_type_name(sh->type), "mode", sh->mode, "frequency_hz", sh->hz,
			 "damping_ratio", sh->zeta, "model_frequency_hz", sh->model_hz,
			 "model_damping_ratio", sh->model_zeta, "vtol", sh->vtol, "duration_s",
			 shaper_duration_s(&sh->disc), "impulses", impulses(&sh->disc),
			 "continuous_impulses", impulses(&sh->cont));
}
