/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * test_shaper.c - the ZV, ZVD and EI shapers against their defining
 * properties, and their rounding to the loop period against naive
 * nearest-sample rounding (docs/shaping.md quotes these figures).
 */
#include <errno.h>
#include <math.h>

#include "model/shaper.h"
#include "test.h"

#define HZ   11.04 /* the paper preset's first coupled mode */
#define ZETA 0.02
#define T_S  0.01

static double sum(const struct shaper *s)
{
	double a = 0;

	for (int i = 0; i < s->n; i++)
		a += s->amp[i];
	return a;
}

/* Largest |V_a - V_b| over @f0..@f1 times HZ. */
static double max_gap(const struct shaper *a, const struct shaper *b, double f0, double f1)
{
	double g = 0;

	for (int i = 0; i <= 400; i++) {
		double hz = HZ * (f0 + (f1 - f0) * i / 400);
		g = fmax(g, fabs(shaper_vibration(a, hz, ZETA) - shaper_vibration(b, hz, ZETA)));
	}
	return g;
}

/* Width of the band around HZ (relative) where V <= @lim. */
static double width(const struct shaper *s, double lim)
{
	double lo = 1, hi = 1;

	while (lo > 0.2 && shaper_vibration(s, HZ * (lo - 1e-3), ZETA) <= lim)
		lo -= 1e-3;
	while (hi < 3 && shaper_vibration(s, HZ * (hi + 1e-3), ZETA) <= lim)
		hi += 1e-3;
	return hi - lo;
}

TEST(shaper_continuous_designs)
{
	struct shaper zv, zvd, ei;
	double td = 1 / (HZ * sqrt(1 - ZETA * ZETA)), k = exp(-ZETA * M_PI / sqrt(1 - ZETA * ZETA));

	CHECK(shaper_design(&zv, CFG_SHAPER_ZV, HZ, ZETA, 0) == 0);
	CHECK(shaper_design(&zvd, CFG_SHAPER_ZVD, HZ, ZETA, 0) == 0);
	CHECK(shaper_design(&ei, CFG_SHAPER_EI, HZ, ZETA, 0.05) == 0);
	CHECK(zv.n == 2 && zvd.n == 3 && ei.n == 3);
	CHECK_NEAR(sum(&zv), 1, 1e-12);
	CHECK_NEAR(sum(&zvd), 1, 1e-12);
	CHECK_NEAR(sum(&ei), 1, 1e-12);
	CHECK_NEAR(zv.amp[1] / zv.amp[0], k, 1e-12);
	CHECK_NEAR(zv.t_s[1], td / 2, 1e-12);
	CHECK_NEAR(shaper_duration_s(&zvd), td, 1e-12);
	CHECK_NEAR(shaper_duration_s(&ei), td, 1e-12);
	/* V at the design mode: ZV and ZVD zero, EI its tolerance */
	CHECK_NEAR(shaper_vibration(&zv, HZ, ZETA), 0, 1e-12);
	CHECK_NEAR(shaper_vibration(&zvd, HZ, ZETA), 0, 1e-12);
	CHECK_NEAR(shaper_vibration(&ei, HZ, ZETA), 0.05, 1e-12);
	/* ZVD's zero is double: flat at the design frequency, ZV's is not */
	CHECK(shaper_vibration(&zvd, HZ * 1.01, ZETA) < 1e-3);
	CHECK(shaper_vibration(&zv, HZ * 1.01, ZETA) > 1e-2);
	/* EI: a hump of height vtol at the design frequency, nearly flat, with
	 * a zero either side */
	CHECK(fabs(shaper_vibration(&ei, HZ * 1.01, ZETA) - 0.05) < 1e-3);
	CHECK(shaper_vibration(&ei, HZ * 0.87, ZETA) < 5e-3);
	CHECK(shaper_vibration(&ei, HZ * 1.13, ZETA) < 5e-3);
	/* insensitivity (width of the band where V <= 5.1 %: EI sits at 5 % at
	 * the design frequency): ZV < ZVD < EI */
	double wzv = width(&zv, 0.051), wzvd = width(&zvd, 0.051), wei = width(&ei, 0.051);
	CHECK_MSG(wzv < wzvd && wzvd < wei, "widths %.3f %.3f %.3f", wzv, wzvd, wei);
	CHECK(wzv > 0.05 && wzvd > 0.25 && wei > 0.35); /* 6 %, 28 %, 39 % */
	/* undamped EI is Singhose's closed form */
	CHECK(shaper_design(&ei, CFG_SHAPER_EI, HZ, 0, 0.05) == 0);
	CHECK_NEAR(ei.amp[0], 1.05 / 4, 1e-12);
	CHECK_NEAR(ei.amp[1], 0.95 / 2, 1e-12);
	CHECK_NEAR(ei.amp[2], 1.05 / 4, 1e-12);
	/* bad input */
	CHECK(shaper_design(&zv, CFG_SHAPER_NONE, HZ, ZETA, 0) == -EINVAL);
	CHECK(shaper_design(&zv, CFG_SHAPER_ZV, 0, ZETA, 0) == -EINVAL);
	CHECK(shaper_design(&zv, CFG_SHAPER_ZV, HZ, 1, 0) == -EINVAL);
	CHECK(shaper_design(&zv, CFG_SHAPER_EI, HZ, ZETA, 0) == -EINVAL);
}

/*
 * At 10 ms an 11 Hz mode's half period is 4.5 samples: naive rounding
 * moves each impulse by up to half a sample, 10 degrees of the mode's
 * phase.  The rounded shaper keeps the continuous V(w) within 0.015 (ZV)
 * and 0.006 (ZVD, EI) over +/-20 %; naive rounding is off by 0.18-0.20.
 */
TEST(shaper_rounding_keeps_the_continuous_curve)
{
	static const struct {
		enum cfg_shaper_type type;
		double tol;
	} cases[] = {{CFG_SHAPER_ZV, 0.015}, {CFG_SHAPER_ZVD, 0.006}, {CFG_SHAPER_EI, 0.006}};

	for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
		struct shaper c, d, nv;
		double gd, gn, h = 1e-4;

		CHECK(shaper_design(&c, cases[i].type, HZ, ZETA, 0.05) == 0);
		CHECK(shaper_round(&d, &c, HZ, ZETA, T_S, NULL) == 0);
		shaper_round_nearest(&nv, &c, T_S);
		CHECK_NEAR(sum(&d), 1, 1e-12);
		for (int k = 0; k < d.n; k++) {
			double q = d.t_s[k] / T_S;
			CHECK(d.amp[k] > 0);
			CHECK_NEAR(q, round(q), 1e-9);
		}
		CHECK(d.n <= 3 * c.n);
		/* the value at the design frequency is kept exactly ... */
		CHECK_NEAR(shaper_vibration(&d, HZ, ZETA), shaper_vibration(&c, HZ, ZETA), 1e-9);
		/* ... and for three impulses the slope too */
		if (c.n >= 3) {
			double sd = (shaper_vibration(&d, HZ * (1 + h), ZETA) -
				     shaper_vibration(&d, HZ * (1 - h), ZETA)) / (2 * h);
			double sc = (shaper_vibration(&c, HZ * (1 + h), ZETA) -
				     shaper_vibration(&c, HZ * (1 - h), ZETA)) / (2 * h);
			CHECK_NEAR(sd, sc, 1e-5);
		}
		gd = max_gap(&d, &c, 0.8, 1.2);
		gn = max_gap(&nv, &c, 0.8, 1.2);
		CHECK_MSG(gd <= cases[i].tol, "type %d: rounded off by %.4f", cases[i].type, gd);
		CHECK_MSG(gn > 0.15, "type %d: naive off by only %.4f", cases[i].type, gn);
		/* naive rounding loses the zero at the design frequency itself */
		if (cases[i].type != CFG_SHAPER_EI)
			CHECK(shaper_vibration(&nv, HZ, ZETA) > 0.15);
	}
}

TEST(shaper_rounding_edge_cases)
{
	struct shaper c, d;
	double bad = -1;

	/* an impulse on a sample stays there unchanged */
	c = (struct shaper){.n = 3, .t_s = {0, 0.05, 0.10}, .amp = {0.25, 0.5, 0.25}};
	CHECK(shaper_round(&d, &c, 10, 0, T_S, NULL) == 0);
	CHECK(d.n == 3);
	for (int k = 0; k < 3 && d.n == 3; k++) {
		CHECK_NEAR(d.t_s[k], c.t_s[k], 1e-12);
		CHECK_NEAR(d.amp[k], c.amp[k], 1e-9);
	}
	/* every mode below 40 Hz rounds at 10 ms with positive weights */
	for (double hz = 1; hz < 40; hz += 0.05)
		for (int t = CFG_SHAPER_ZV; t <= CFG_SHAPER_EI; t++) {
			CHECK(shaper_design(&c, t, hz, ZETA, 0.05) == 0);
			CHECK_MSG(shaper_round(&d, &c, hz, ZETA, T_S, NULL) == 0, "%d at %.2f Hz", t,
				  hz);
		}
	/* too coarse a period: a negative weight (ZV at 70 ms), or too few samples */
	CHECK(shaper_design(&c, CFG_SHAPER_ZV, HZ, ZETA, 0) == 0);
	CHECK(shaper_round(&d, &c, HZ, ZETA, 0.07, &bad) == -ERANGE);
	CHECK(bad >= 0 && d.n == 0);
	CHECK(shaper_design(&c, CFG_SHAPER_ZVD, HZ, ZETA, 0) == 0);
	CHECK(shaper_round(&d, &c, HZ, ZETA, 0.05, NULL) == -EDOM);
}
