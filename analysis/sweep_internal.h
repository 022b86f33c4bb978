/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * sweep_internal.h - what analysis/sweep*.c share, and nothing outside
 * them includes: the payload's inertia rule and the overrides of one run.
 */
#ifndef FLEXRIG_SWEEP_INTERNAL_H
#define FLEXRIG_SWEEP_INTERNAL_H

#include "analysis/sweep.h"

#define SWEEP_PAYLOAD_INERTIA_PER_KG 5e-3 /* kg m^2 per kg: Table 1's 0.5e-3 at 0.1 kg */
#define SWEEP_OVERRIDES_MAX	     (SWEEP_SETS_MAX + 5) /* the user's, the axes', sim + clock */
#define SWEEP_KV_LEN		     160

/*
 * sweep_run_overrides - the overrides of run @r into @kv (key, value):
 * the user's --set, then the axes, then the simulated backend and the
 * virtual clock.  Context: init.  Return: how many.
 */
int sweep_run_overrides(const struct sweep *s, const struct sweep_run *r,
			char kv[][2][SWEEP_KV_LEN]);

#endif
