/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * hist.c - log-linear histogram: values below HIST_SUB land in exact
 * buckets; above, each octave [2^k, 2^(k+1)) is split into HIST_SUB.
 */
#include <string.h>

#include "daemon/hist.h"

void hist_reset(struct hist *h)
{
	memset(h, 0, sizeof(*h));
	h->min_ns = INT64_MAX;
}

static int bucket_of(uint64_t v)
{
	if (v < HIST_SUB)
		return (int)v;
	int k = 63 - __builtin_clzll(v); /* 2^k <= v, k >= 5 */
	int sub = (int)((v >> (k - 5)) & (HIST_SUB - 1));
	int b = (k - 4) * HIST_SUB + sub;
	return b < HIST_BUCKETS ? b : HIST_BUCKETS - 1;
}

/* the upper edge of bucket b */
static int64_t bucket_top(int b)
{
	if (b < HIST_SUB)
		return b;
	int k = b / HIST_SUB + 4, sub = b % HIST_SUB;
	return (int64_t)((((uint64_t)HIST_SUB + (uint64_t)sub + 1) << (k - 5)) - 1);
}

void hist_add(struct hist *h, int64_t ns)
{
	if (ns < 0)
		ns = 0;
	h->bucket[bucket_of((uint64_t)ns)]++;
	h->count++;
	h->sum_ns += (uint64_t)ns;
	if (ns > h->max_ns)
		h->max_ns = ns;
	if (ns < h->min_ns)
		h->min_ns = ns;
}

int64_t hist_quantile(const struct hist *h, double q)
{
	uint64_t want, seen = 0;

	if (!h->count)
		return 0;
	want = (uint64_t)(q * (double)h->count + 0.5);
	if (want < 1)
		want = 1;
	for (int b = 0; b < HIST_BUCKETS; b++) {
		seen += h->bucket[b];
		if (seen >= want) {
			int64_t top = bucket_top(b);
			return top < h->max_ns ? top : h->max_ns;
		}
	}
	return h->max_ns;
}
