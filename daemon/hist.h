/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * hist.h - a fixed-size log-linear histogram of nanosecond durations
 * (wake-up latency, tick compute time): 32 sub-buckets per octave, so a
 * percentile is good to about 3 %.  Adding is O(1), allocation-free.
 */
#ifndef FLEXRIG_HIST_H
#define FLEXRIG_HIST_H

#include <stdint.h>

#define HIST_SUB 32
#define HIST_OCTAVES 40
#define HIST_BUCKETS (HIST_SUB * HIST_OCTAVES)

struct hist {
	uint64_t count;
	uint64_t sum_ns; /* of every value added (negatives as 0) */
	int64_t max_ns, min_ns;
	uint64_t bucket[HIST_BUCKETS];
};

void hist_reset(struct hist *h);            /* Context: any */
void hist_add(struct hist *h, int64_t ns);   /* Context: RT */
/* value at quantile @q in [0, 1] (upper edge of its bucket, capped at max).  Context: any. */
int64_t hist_quantile(const struct hist *h, double q);

#endif
