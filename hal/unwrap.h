/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * unwrap.h - a hardware counter of a few bits turned into a 64-bit count,
 * with a plausibility limit on each step.  Shared by the Comedi and CAN
 * backends; pure, no state beyond the struct.
 */
#ifndef FLEXRIG_UNWRAP_H
#define FLEXRIG_UNWRAP_H

#include <stdbool.h>
#include <stdint.h>

struct hal_unwrap {
	int64_t count;     /* unwrapped, in raw counts */
	uint64_t last_raw; /* the last reading, within mask */
	uint64_t mask;     /* 2^bits - 1 */
	int64_t max_step;  /* larger steps between two readings are implausible */
	bool primed;       /* last_raw holds a reading */
};

/*
 * hal_unwrap_init - a counter of @bits bits (1..64) whose readings may
 * move by at most @max_step counts between two calls.  Context: init.
 */
static inline void hal_unwrap_init(struct hal_unwrap *u, int bits, int64_t max_step)
{
	u->count = 0;
	u->last_raw = 0;
	u->mask = bits >= 64 ? UINT64_MAX : (UINT64_C(1) << bits) - 1;
	u->max_step = max_step;
	u->primed = false;
}

/*
 * hal_unwrap_bits - the width of a counter whose largest reading is
 * @maxdata (2^bits - 1), or 0 if it is not of that form.  Context: any.
 */
static inline int hal_unwrap_bits(uint64_t maxdata)
{
	int b = 0;

	while (b < 64 && (maxdata >> b) & 1)
		b++;
	return b == 64 || (maxdata >> b) == 0 ? b : 0;
}

/*
 * hal_unwrap_step - take reading @raw: the step from the last reading is
 * taken modulo 2^bits as the shortest signed distance.  The first reading
 * sets the origin.  Context: RT.
 * Return: true, or false for a step beyond max_step (the count is kept
 * at its old value, and the next reading is measured from this one).
 */
static inline bool hal_unwrap_step(struct hal_unwrap *u, uint64_t raw)
{
	uint64_t d;
	int64_t step;

	raw &= u->mask;
	if (!u->primed) {
		u->primed = true;
		u->last_raw = raw;
		return true;
	}
	d = (raw - u->last_raw) & u->mask;
	/* the upper half of the modulus is a step backwards */
	if (u->mask == UINT64_MAX)
		step = (int64_t)d;
	else
		step = d > (u->mask >> 1) ? -(int64_t)(u->mask - d + 1) : (int64_t)d;
	u->last_raw = raw;
	if (step > u->max_step || step < -u->max_step)
		return false;
	u->count += step;
	return true;
}

#endif
