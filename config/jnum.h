/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * jnum.h - a number for the JSON files flexrig writes (metrics.json,
 * summary.json, fit.json): its value, or null when it is NaN or infinite
 * (JSON has no spelling for either).
 */
#ifndef FLEXRIG_JNUM_H
#define FLEXRIG_JNUM_H

#include <math.h>

#include <jansson.h>

static inline json_t *jnum(double v)
{
	return isfinite(v) ? json_real(v) : json_null();
}

#endif
