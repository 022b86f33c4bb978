/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * clock.h - CLOCK_MONOTONIC as one number, for timeouts, deadlines and
 * wall-time measurements in the HAL and everything above it.
 * Context: any (clock_gettime is vDSO: no system call, no lock).
 */
#ifndef FLEXRIG_CLOCK_H
#define FLEXRIG_CLOCK_H

#include <stdint.h>
#include <time.h>

/* mono_ns - monotonic time in ns. */
static inline int64_t mono_ns(void)
{
	struct timespec t;

	clock_gettime(CLOCK_MONOTONIC, &t);
	return (int64_t)t.tv_sec * 1000000000 + t.tv_nsec;
}

/* mono_s - the same in seconds. */
static inline double mono_s(void)
{
	return (double)mono_ns() * 1e-9;
}

#endif
