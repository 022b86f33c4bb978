/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * test_lqr.c - the LQR tick's reference model (daemon/lqr.c, lqr_shape):
 * a step through control.lqr.prefilter_s rises without overshoot, enters
 * the 2 % band at prefilter_s and not before, starts with no jump in
 * acceleration, and carries a rate and an acceleration that are its
 * angle's; without the key the setpoint passes unchanged.
 */
#include <math.h>
#include <string.h>

#include "config/cfg.h"
#include "daemon/lqr.h"
#include "model/lqgdesign.h"
#include "test.h"

static struct cfg c;
static struct model m;
static struct lqg_est k;
static struct lqr s;

static int setup(const char *prefilter_s)
{
	struct cfg_override over[] = {{"control.lqr.prefilter_s", prefilter_s}};
	char err[CFG_ERR_MAX];

	if (cfg_load("config/paper-lqr.yaml", over, 1, &c, err, sizeof(err)) ||
	    lqg_design_model_init(&m, &c, c.loop.period_ms * 1e-3, err, sizeof(err)) ||
	    lqg_est_design(&k, &m, &c, err, sizeof(err)) ||
	    lqr_init(&s, &k, &m, &m, &c, err, sizeof(err))) {
		test_fail(__FILE__, __LINE__, "setup: %s", err);
		return -1;
	}
	lqr_reset(&s);
	return 0;
}

TEST(lqr_prefilter_shapes_a_step)
{
	const double t = 0.01, settle = 1.4;
	double prev[2][4] = {{0}}, peak = 0, entered = -1;
	bool rate_ok = true, acc_ok = true;

	if (setup("1.4"))
		return;
	for (int i = 0; i < 400; i++) {
		double sp[2][4] = {{i ? -0.5 : 0, 0, 0, 0}, {i ? 0.35 : 0, 0, 0, 0}};

		lqr_shape(&s, sp);
		if (i == 1)
			CHECK(sp[0][2] == 0 && sp[1][2] == 0); /* no jump in torque */
		if (i > 1) {
			/* the rate and acceleration are the angle's (trapezoidal rule) */
			double dr = (sp[0][0] - prev[0][0]) / t, da = (sp[0][1] - prev[0][1]) / t;
			if (fabs(dr - (sp[0][1] + prev[0][1]) / 2) > 2e-3)
				rate_ok = false;
			if (fabs(da - (sp[0][2] + prev[0][2]) / 2) > 2e-2)
				acc_ok = false;
		}
		peak = fmax(peak, -sp[0][0] / 0.5);
		if (entered < 0 && fabs(sp[0][0] + 0.5) <= 0.02 * 0.5)
			entered = (i - 1) * t;
		memcpy(prev, sp, sizeof(prev));
	}
	CHECK(rate_ok);
	CHECK(acc_ok);
	CHECK_MSG(peak <= 1 + 1e-9, "overshoot %g", peak - 1);
	CHECK_MSG(fabs(entered - settle) <= 0.02, "entered the 2 %% band at %g s", entered);
	CHECK(fabs(prev[1][0] - 0.35) < 1e-6);
}

TEST(lqr_prefilter_off_passes_the_setpoint)
{
	double sp[2][4] = {{-0.5, 0.1, 0.2, 0.3}, {0.35, -0.1, -0.2, -0.3}}, was[2][4];

	if (setup("0"))
		return;
	memcpy(was, sp, sizeof(sp));
	lqr_shape(&s, sp);
	CHECK(memcmp(was, sp, sizeof(sp)) == 0);
}
