/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_hist.c - histogram buckets and quantiles against exact values. */
#include <stdint.h>

#include "daemon/hist.h"
#include "test.h"

TEST(hist_quantiles_within_bucket_resolution)
{
	static struct hist h;

	hist_reset(&h);
	CHECK(hist_quantile(&h, 0.5) == 0);
	for (int64_t v = 1; v <= 100000; v++)
		hist_add(&h, v * 100); /* 100 ns .. 10 ms, uniform */
	CHECK(h.count == 100000);
	CHECK(h.max_ns == 10000000);
	CHECK(h.min_ns == 100);
	CHECK(h.sum_ns == 100ull * 100000 * 100001 / 2); /* 100 * (1 + ... + 100000) */
	/* exact p50 = 5 ms, p99 = 9.9 ms; buckets are 1/32 of an octave wide */
	CHECK_NEAR((double)hist_quantile(&h, 0.5), 5e6, 5e6 / 32);
	CHECK_NEAR((double)hist_quantile(&h, 0.99), 9.9e6, 9.9e6 / 32);
	CHECK(hist_quantile(&h, 1.0) == 10000000);
	/* small values are exact */
	hist_reset(&h);
	for (int i = 0; i < 10; i++)
		hist_add(&h, 7);
	CHECK(hist_quantile(&h, 0.5) == 7);
	hist_add(&h, -5); /* clamped to 0 */
	CHECK(h.min_ns == 0);
}
