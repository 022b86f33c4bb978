/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * test_rowfmt.c - run.csv's own number writer against printf: every
 * value it is given must come out as "%.9g" (or the integer formats)
 * writes it, byte for byte, over random doubles of every magnitude and
 * bit pattern, the edges of its exact path and halfway cases.
 */
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "daemon/rowfmt.h"
#include "test.h"

static unsigned long long rng = 88172645463325252ULL;

static uint64_t next(void)
{
	rng ^= rng << 13;
	rng ^= rng >> 7;
	rng ^= rng << 17;
	return rng;
}

/* Count (and show the first few of) the values rowfmt_g9 writes otherwise than printf. */
static int differ(double v, int *shown)
{
	char want[64], got[ROWFMT_MAX + 8];
	int n = rowfmt_g9(got, v);

	snprintf(want, sizeof(want), "%.9g", v);
	if (!strcmp(got, want) && n == (int)strlen(want))
		return 0;
	if ((*shown)++ < 5)
		CHECK_MSG(0, "%a: rowfmt '%s' (%d), printf '%s'", v, got, n, want);
	return 1;
}

TEST(rowfmt_g9_is_printf)
{
	int bad = 0, shown = 0;
	uint64_t bits;
	double v;

	/* any bit pattern: NaNs, infinities, subnormals, huge and tiny */
	for (int i = 0; i < 300000; i++) {
		bits = next();
		memcpy(&v, &bits, sizeof(v));
		bad += differ(v, &shown);
	}
	/* the magnitudes of run.csv, 1e-17 to 1e11, both signs */
	for (int i = 0; i < 600000; i++) {
		double mant = 1 + (double)(next() >> 11) / 9007199254740992.0;
		int ex = (int)(next() % 93) - 57;

		v = ldexp(mant, ex);
		bad += differ(next() & 1 ? -v : v, &shown);
	}
	/* halfway between two 9-digit decimals, exactly (n/2^j), and one ulp off */
	for (int i = 0; i < 200000; i++) {
		uint64_t d = 100000000 + next() % 900000000;
		int j = 1 + (int)(next() % 4);

		v = ((double)d * 10 + 5) / 10.0; /* d.5, exact when representable */
		v = ldexp(round(ldexp(v, j)), -j);
		bad += differ(v, &shown);
		bad += differ(nextafter(v, 0), &shown);
		bad += differ(nextafter(v, INFINITY), &shown);
		bad += differ(ldexp((double)(d * 2 + 1), -j) / 10, &shown);
	}
	/*
	 * exact ties at 9 digits below the integers too: v = t / 2^(k+1), t
	 * odd, makes v 10^k = 5^k t / 2 = n + 1/2 with n of 9 digits
	 */
	for (int k = 1; k <= 13; k++) {
		double p5 = pow(5, k), lo = ceil(2e8 / p5), hi = floor(2e9 / p5);

		for (int i = 0; i < 2000 && hi > lo; i++) {
			double t = lo + (double)(next() % (uint64_t)(hi - lo));

			if (fmod(t, 2) == 0)
				t += 1;
			v = ldexp(t, -(k + 1));
			bad += differ(v, &shown) + differ(-v, &shown);
			bad += differ(nextafter(v, 0), &shown) + differ(nextafter(v, 1), &shown);
		}
	}
	/* 9 nines and their neighbours at every scale: the rounding carry */
	for (int x = -20; x <= 12; x++) {
		double base = 999999999.5 * pow(10, x - 8);

		for (int u = -3; u <= 3; u++) {
			v = base;
			for (int k = 0; k < (u < 0 ? -u : u); k++)
				v = nextafter(v, u < 0 ? 0 : INFINITY);
			bad += differ(v, &shown) + differ(-v, &shown);
		}
		bad += differ(pow(10, x), &shown) + differ(nextafter(pow(10, x), 0), &shown);
	}
	bad += differ(0.0, &shown) + differ(-0.0, &shown) + differ(1e-5, &shown) +
	       differ(1e-4, &shown) + differ(0.0001, &shown) + differ(123456789, &shown) +
	       differ(1e9, &shown) + differ(0.5, &shown) + differ(-0.15, &shown);
	CHECK_MSG(bad == 0, "%d values written otherwise than printf's %%.9g", bad);
}

TEST(rowfmt_integers_are_printf)
{
	static const int64_t edges[] = {0, 1, -1, 9, 10, -10, 123456789, INT64_MAX, INT64_MIN};
	char want[32], got[ROWFMT_MAX];
	int bad = 0;

	for (int i = 0; i < 200000 + (int)(sizeof(edges) / sizeof(edges[0])); i++) {
		uint64_t u = i < 200000 ? next() >> (next() % 64) : (uint64_t)edges[i - 200000];
		int64_t s = (int64_t)u;

		snprintf(want, sizeof(want), "%" PRIu64, u);
		bad += rowfmt_u64(got, u) != (int)strlen(want) || strcmp(got, want);
		snprintf(want, sizeof(want), "%" PRId64, s);
		bad += rowfmt_i64(got, s) != (int)strlen(want) || strcmp(got, want);
	}
	CHECK_MSG(bad == 0, "%d integers written otherwise than printf's", bad);
}
