/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * test_servo.c - the closed loop's pieces: the PID's terms, its limits
 * and anti-windup on a saturating error, the rate filter, bad input; and
 * the setpoint profiles (step, trapezoid, minimum jerk) against their
 * closed forms, from the hub's start angle.
 */
#include <math.h>
#include <string.h>

#include "daemon/profile.h"
#include "daemon/servo.h"
#include "test.h"

#define DT 0.002

static void cfg_pid(struct cfg *c)
{
	cfg_defaults(c);
	c->control.type = CFG_CONTROL_PID;
	for (int j = 0; j < CFG_JOINTS; j++) {
		c->control.joints[j].kp_V_per_rad = 2.0;
		c->control.joints[j].ki_V_per_rad_s = 0.0;
		c->control.joints[j].kd_V_s_per_rad = 0.0;
		c->control.joints[j].derivative_filter_s = 0.0;
		c->control.joints[j].limit_V = 1.0;
		c->control.joints[j].strain_gain_V_per_m = 0.0;
	}
}

TEST(servo_proportional_and_limits)
{
	struct cfg c;
	struct servo s;

	cfg_pid(&c);
	servo_init(&s, &c, 0, DT);
	servo_reset(&s);
	CHECK_NEAR(servo_step(&s, 0.25, 0.0, 0.0, 0.0, 0.0), 0.5, 1e-12);
	CHECK_NEAR(servo_step(&s, -0.1, 0.0, 0.0, 0.0, 0.0), -0.2, 1e-12);
	CHECK(servo_step(&s, 5.0, 0.0, 0.0, 0.0, 0.0) == 1.0); /* limit_V */
	CHECK(servo_step(&s, -5.0, 0.0, 0.0, 0.0, 0.0) == -1.0);
	/* the tightest limit wins: safety.dac_limit_V, then the DAC range */
	c.safety.dac_limit_V[0] = 0.3;
	servo_init(&s, &c, 0, DT);
	CHECK(servo_step(&s, 5.0, 0.0, 0.0, 0.0, 0.0) == 0.3);
	c.backend.dac[0].min_V = -0.1;
	servo_init(&s, &c, 0, DT);
	CHECK(servo_step(&s, -5.0, 0.0, 0.0, 0.0, 0.0) == -0.1);
	/* strain feedback adds ks * deflection */
	cfg_pid(&c);
	c.control.joints[1].strain_gain_V_per_m = 100.0;
	servo_init(&s, &c, 1, DT);
	CHECK_NEAR(servo_step(&s, 0.0, 0.0, 0.0, 0.0, 2e-3), 0.2, 1e-12);
	/* the setpoint's rate: kd (rate_sp - rate) */
	cfg_pid(&c);
	c.control.joints[0].kp_V_per_rad = 1e-9;
	c.control.joints[0].kd_V_s_per_rad = 0.5;
	servo_init(&s, &c, 0, DT);
	servo_reset(&s);
	CHECK_NEAR(servo_step(&s, 0.0, 0.8, 0.0, 0.0, 0.0), 0.4, 1e-9);
	CHECK(servo_step(&s, 0.0, NAN, 0.0, 0.0, 0.0) == 0.0);
	/* bad numbers give 0 V, not NaN */
	CHECK(servo_step(&s, 0.0, 0.0, NAN, NAN, 0.0) == 0.0);
	CHECK(servo_step(&s, 0.0, 0.0, 0.0, NAN, 0.0) == 0.0);
	CHECK(servo_step(&s, 0.0, 0.0, 0.0, 0.0, INFINITY) == 0.0);
}

TEST(servo_derivative_on_filtered_rate)
{
	struct cfg c;
	struct servo s;
	double u = 0;

	cfg_pid(&c);
	c.control.joints[0].kp_V_per_rad = 1e-9; /* > 0, negligible */
	c.control.joints[0].kd_V_s_per_rad = 0.5;
	c.control.joints[0].derivative_filter_s = 0.01;
	servo_init(&s, &c, 0, DT);
	servo_reset(&s);
	/* a setpoint step gives no kick: the rate is the feedback's */
	CHECK_NEAR(servo_step(&s, 1.0, 0.0, 0.0, 0.0, 0.0), 1e-9, 1e-12);
	/* a ramp of 2 rad/s: the filtered rate converges to it, so u -> -kd * 2 */
	for (int k = 1; k <= 200; k++)
		u = servo_step(&s, 0.0, 0.0, 2.0 * k * DT, 2.0 * k * DT, 0.0);
	CHECK_NEAR(u, -1.0, 1e-3);
	/* the rate is the hub's, whatever the feedback (tip): damping stays collocated */
	servo_reset(&s);
	for (int k = 0; k <= 200; k++)
		u = servo_step(&s, 0.0, 0.0, 0.0, 2.0 * k * DT, 0.0);
	CHECK_NEAR(u, -1.0, 1e-3);
	/* first-order lag: after one time constant about 63 % of a rate step */
	servo_init(&s, &c, 0, DT);
	servo_reset(&s);
	servo_step(&s, 0.0, 0.0, 0.0, 0.0, 0.0);
	for (int k = 1; k <= 5; k++) /* 5 ticks = 10 ms = tau */
		u = servo_step(&s, 0.0, 0.0, 2.0 * k * DT, 2.0 * k * DT, 0.0);
	CHECK_MSG(u < -0.55 && u > -0.75, "u = %g after one time constant", u);
}

/*
 * Anti-windup: on a unit-mass plant driven through a 0.1 V limit toward a
 * far setpoint, the integral must not grow while the output is clipped;
 * the same loop without it (the integral summed regardless, written out
 * here) overshoots far more.
 */
static double plant_overshoot(bool protect)
{
	struct cfg c;
	struct servo s;
	double x = 0, v = 0, peak = 0, integ = 0;

	cfg_pid(&c);
	c.control.joints[0].kp_V_per_rad = 1.0;
	c.control.joints[0].ki_V_per_rad_s = 0.3;
	c.control.joints[0].kd_V_s_per_rad = 2.0;
	c.control.joints[0].limit_V = 0.1;
	servo_init(&s, &c, 0, DT);
	servo_reset(&s);
	for (int k = 0; k < 20000; k++) {
		double u;

		if (protect) {
			u = servo_step(&s, 1.0, 0.0, x, x, 0.0);
			CHECK(fabs(s.integ_V) <= 0.1 + 1e-12);
		} else {
			/* the naive loop: same P and D (no filter), the integral always summed */
			double e = 1.0 - x;
			integ += 0.3 * e * DT;
			u = fmin(0.1, fmax(-0.1, 1.0 * e + integ - 2.0 * v));
		}
		v += u * DT; /* 1 rad/s^2 per volt */
		x += v * DT;
		peak = fmax(peak, x);
	}
	CHECK_MSG(fabs(x - 1.0) < 0.02 || !protect, "did not settle: x = %g", x);
	return 100.0 * (peak - 1.0);
}

TEST(servo_antiwindup_on_saturation)
{
	double with = plant_overshoot(true), without = plant_overshoot(false);

	CHECK_MSG(with < 10.0, "overshoot %.1f %% with anti-windup", with);
	CHECK_MSG(without > 3.0 * with + 10.0, "without: %.1f %%, with: %.1f %%", without, with);
}

static void setpoint_cfg(struct cfg *c, enum cfg_profile_kind kind)
{
	cfg_pid(c);
	c->profile[0].kind = kind;
	c->profile[0].target_rad = 1.5;
	c->profile[0].start_s = 0.5;
	c->profile[0].move_s = 2.0;
	c->profile[0].accel_fraction = 0.25;
}

TEST(profile_setpoints_from_the_start_angle)
{
	struct cfg c;
	struct profile p;
	char err[256];

	setpoint_cfg(&c, CFG_PROFILE_STEP);
	CHECK(profile_init(&p, &c, 0, err, sizeof(err)) == 0);
	profile_set_origin(&p, -0.5);
	CHECK(profile_volts(&p, 0.0) == -0.5);
	CHECK(profile_volts(&p, 0.499) == -0.5);
	CHECK(profile_volts(&p, 0.5) == 1.5);
	CHECK(profile_volts(&p, 100.0) == 1.5);
	CHECK(profile_volts(&p, NAN) == -0.5);
	profile_free(&p);

	/* minimum jerk: 10u^3 - 15u^4 + 6u^5 of the move, half way at mid-move */
	setpoint_cfg(&c, CFG_PROFILE_MINJERK);
	CHECK(profile_init(&p, &c, 0, err, sizeof(err)) == 0);
	profile_set_origin(&p, -0.5);
	CHECK(profile_volts(&p, 0.5) == -0.5);
	CHECK_NEAR(profile_volts(&p, 1.5), 0.5, 1e-12);
	CHECK_NEAR(profile_volts(&p, 1.0), -0.5 + 2.0 * (10 * 0.015625 - 15 * 0.00390625 + 6 * 0.0009765625), 1e-12);
	CHECK(profile_volts(&p, 2.5) == 1.5);
	profile_free(&p);

	/* trapezoid: a quarter accelerating, peak speed 2 / (0.75 * 2) rad/s */
	setpoint_cfg(&c, CFG_PROFILE_TRAPEZOID);
	CHECK(profile_init(&p, &c, 0, err, sizeof(err)) == 0);
	profile_set_origin(&p, -0.5);
	{
		double vmax = 2.0 / 1.5, prev = -0.5, prev_v = 0;

		CHECK_NEAR(profile_volts(&p, 1.0), -0.5 + 0.5 * vmax * 0.5, 1e-12);
		CHECK_NEAR(profile_volts(&p, 1.5), 0.5, 1e-12);
		CHECK_NEAR(profile_volts(&p, 2.0), 1.5 - 0.5 * vmax * 0.5, 1e-12);
		/* continuous, monotonic, speed never above vmax */
		for (int k = 1; k <= 3000; k++) {
			double t = 0.5 + k * 1e-3, y = profile_volts(&p, t), v = (y - prev) / 1e-3;

			CHECK(y >= prev - 1e-12 && v <= vmax + 1e-9);
			CHECK(fabs(v - prev_v) < 2.0 * 1e-3 * vmax / 0.5 + 1e-9); /* no speed jump */
			prev = y;
			prev_v = v;
		}
		CHECK(prev == 1.5);
	}
	profile_free(&p);

	/* zero, closed loop: hold where the hub started */
	cfg_pid(&c);
	c.profile[0].kind = CFG_PROFILE_ZERO;
	CHECK(profile_init(&p, &c, 0, err, sizeof(err)) == 0);
	profile_set_origin(&p, 0.25);
	CHECK(profile_volts(&p, 3.0) == 0.25);
	profile_free(&p);
}

TEST(profile_rate_of_setpoints)
{
	struct cfg c;
	struct profile p;
	char err[256];

	setpoint_cfg(&c, CFG_PROFILE_TRAPEZOID);
	CHECK(profile_init(&p, &c, 0, err, sizeof(err)) == 0);
	profile_set_origin(&p, -0.5);
	CHECK_NEAR(profile_rate(&p, 1.5), 2.0 / 1.5, 1e-6); /* cruising */
	CHECK_NEAR(profile_rate(&p, 0.75), 0.5 * 2.0 / 1.5, 1e-6); /* half way up to it */
	CHECK(profile_rate(&p, 0.2) == 0.0 && profile_rate(&p, 3.0) == 0.0);
	profile_free(&p);
	setpoint_cfg(&c, CFG_PROFILE_MINJERK);
	CHECK(profile_init(&p, &c, 0, err, sizeof(err)) == 0);
	profile_set_origin(&p, -0.5);
	CHECK_NEAR(profile_rate(&p, 1.5), 1.875 * 2.0 / 2.0, 1e-6); /* peak 15/8 of mean speed */
	profile_free(&p);
	setpoint_cfg(&c, CFG_PROFILE_STEP);
	CHECK(profile_init(&p, &c, 0, err, sizeof(err)) == 0);
	CHECK(profile_rate(&p, 0.5) == 0.0); /* no kick */
	profile_free(&p);
}
