/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * shaping.h - the input shaper of an experiment, designed at init from the
 * observer model's own coupled modes (model_damped_modes at the configured
 * pose and payload) and rounded to the loop period (model/shaper.h).
 * daemon/profile.c applies it; check, run and report print or record it.
 */
#ifndef FLEXRIG_SHAPING_H
#define FLEXRIG_SHAPING_H

#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>

#include <jansson.h>

#include "config/cfg.h"
#include "model/shaper.h"

struct shaping {
	enum cfg_shaper_type type; /* CFG_SHAPER_NONE: nothing else is set */
	int mode;                  /* 1 = the lowest coupled flexible mode */
	double model_hz, model_zeta; /* the mode in the model (NAN if not asked) */
	double hz, zeta;           /* what it was designed for (after overrides) */
	double vtol;               /* EI only */
	double period_s;
	struct shaper cont;        /* continuous impulses */
	struct shaper disc;        /* on the loop period: what the tick applies */
};

/*
 * shaping_design - the shaper @c asks for (profile.shaper), or type none.
 * Builds the observer model from @c (rig, payload, model.*) to find the
 * mode.  On failure @key (if not NULL) names the key at fault and @err
 * says why.  Context: init (allocates).
 * Return: 0, -EINVAL (cannot be designed or rounded), -ENOMEM.
 */
int shaping_design(struct shaping *sh, const struct cfg *c, const char **key, char *err,
		   size_t errlen);

/*
 * shaping_check - shaping_design as a cfg_load_checked check, so that a
 * shaper that cannot be built is a config error at its key.
 * Context: init.  Return: 0 or nonzero.
 */
int shaping_check(const struct cfg *c, const char **key, char *msg, size_t len);


/* shaping_json - {"type", "mode", "frequency_hz", ..., "impulses": [[t_s, amp], ...]}.  Context: init. */
json_t *shaping_json(const struct shaping *sh);

#endif
