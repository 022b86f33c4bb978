/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * test_metrics.c - step metrics and error statistics against signals with
 * closed-form answers: first- and second-order steps, a negative step, a
 * decaying oscillation about zero, constants, and the small cases.
 */
#include <errno.h>
#include <math.h>
#include <stdlib.h>

#include "model/metrics.h"
#include "test.h"

#define N_MAX 200001

static double ts[N_MAX], ys[N_MAX];

/* Samples of y(t) on [0, T] with step dt into ts and ys. */
static size_t sample(double (*f)(double, const double *), const double *p, double T, double dt)
{
	size_t n = (size_t)llround(T / dt) + 1;

	for (size_t i = 0; i < n; i++) {
		ts[i] = (double)i * dt;
		ys[i] = f(ts[i], p);
	}
	return n;
}

/* p = {tau}: 1 - exp(-t/tau) */
static double first_order(double t, const double *p)
{
	return 1.0 - exp(-t / p[0]);
}

/* p = {zeta, wn, gain}: gain * unit step response of wn^2 / (s^2 + 2 zeta wn s + wn^2) */
static double second_order(double t, const double *p)
{
	double z = p[0], wn = p[1], wd = wn * sqrt(1 - z * z);

	return p[2] * (1.0 - exp(-z * wn * t) / sqrt(1 - z * z) * sin(wd * t + acos(z)));
}

/* p = {a}: exp(-t) sin(a t), a deflection that rings down to zero */
static double ringdown(double t, const double *p)
{
	return exp(-t) * sin(p[0] * t);
}

TEST(metrics_first_order_step)
{
	const double tau = 0.5, dt = 1e-3;
	size_t n = sample(first_order, &tau, 20 * tau, dt);
	struct step_metrics m;

	CHECK(metrics_step(ts, ys, n, &m) == 0);
	CHECK_NEAR(m.steady_state, 1.0, 1e-6);
	/* 1 - exp(-t/tau) enters the 2 % band at tau ln 50 */
	CHECK_NEAR(m.settling_time_s, tau * log(50.0), dt);
	CHECK(m.settled);
	CHECK_NEAR(m.overshoot_pct, 0.0, 1e-4);
}

TEST(metrics_first_order_settling_is_interpolated)
{
	/* a coarse grid: the crossing is still found to a small fraction of a sample */
	const double tau = 1.0, dt = 0.05;
	size_t n = sample(first_order, &tau, 30 * tau, dt);
	struct step_metrics m;

	CHECK(metrics_step(ts, ys, n, &m) == 0);
	CHECK_NEAR(m.settling_time_s, tau * log(50.0), 0.1 * dt);
}

TEST(metrics_second_order_overshoot)
{
	const double p[3] = {0.3, 2 * M_PI, 1.0};
	const double z = p[0], wn = p[1], dt = 1e-3;
	size_t n = sample(second_order, p, 20.0, dt);
	double expect = 100.0 * exp(-z * M_PI / sqrt(1 - z * z)); /* 37.23 % */
	double wd = wn * sqrt(1 - z * z);
	/* the envelope reaches the band at t_env; the last exit is within half a period before */
	double t_env = log(50.0 / sqrt(1 - z * z)) / (z * wn);
	struct step_metrics m;

	CHECK(metrics_step(ts, ys, n, &m) == 0);
	CHECK_NEAR(m.steady_state, 1.0, 1e-6);
	CHECK_NEAR(m.overshoot_pct, expect, 0.5);
	CHECK_NEAR(expect, 37.2326, 1e-3);
	CHECK_MSG(m.settling_time_s <= t_env && m.settling_time_s >= t_env - M_PI / wd,
		  "settling %.6f not in [%.6f, %.6f]", m.settling_time_s, t_env - M_PI / wd, t_env);
	CHECK(m.settled);
}

TEST(metrics_negative_step)
{
	const double pos[3] = {0.3, 2 * M_PI, 1.0}, neg[3] = {0.3, 2 * M_PI, -2.0};
	size_t n = sample(second_order, pos, 20.0, 1e-3);
	struct step_metrics mp, mn;

	CHECK(metrics_step(ts, ys, n, &mp) == 0);
	n = sample(second_order, neg, 20.0, 1e-3);
	CHECK(metrics_step(ts, ys, n, &mn) == 0);
	CHECK_NEAR(mn.steady_state, -2.0, 2e-6);
	CHECK(mn.overshoot_pct > 0);
	CHECK_NEAR(mn.overshoot_pct, 100.0 * exp(-0.3 * M_PI / sqrt(1 - 0.09)), 0.5);
	/* scaling by -2 scales the error and the band alike */
	CHECK_NEAR(mn.overshoot_pct, mp.overshoot_pct, 1e-9);
	CHECK_NEAR(mn.settling_time_s, mp.settling_time_s, 1e-9);
}

TEST(metrics_constant_zero)
{
	struct step_metrics m;

	for (size_t i = 0; i < 100; i++) {
		ts[i] = 0.01 * (double)i;
		ys[i] = 0.0;
	}
	CHECK(metrics_step(ts, ys, 100, &m) == 0);
	CHECK(m.steady_state == 0.0);
	CHECK(m.settling_time_s == 0.0);
	CHECK(m.overshoot_pct == 0.0);
	CHECK(m.settled);
	CHECK(metrics_max_abs(ys, 100) == 0.0);
	CHECK(metrics_rms(ys, 100) == 0.0);
}

TEST(metrics_constant_nonzero)
{
	struct step_metrics m;

	for (size_t i = 0; i < 50; i++) {
		ts[i] = 1.0 + 0.1 * (double)i; /* t[0] != 0: times are from t[0] */
		ys[i] = -3.5;
	}
	CHECK(metrics_step(ts, ys, 50, &m) == 0);
	CHECK(m.steady_state == -3.5);
	CHECK(m.settling_time_s == 0.0);
	CHECK(m.overshoot_pct == 0.0);
}

TEST(metrics_ringdown_about_zero_uses_peak_band)
{
	/* steady state ~0: the band is 2 % of the peak |y| */
	const double a = 10.0, dt = 1e-4;
	size_t n = sample(ringdown, &a, 4.0 * 4, dt);
	double peak = metrics_max_abs(ys, n);
	double t_env = log(1.0 / (0.02 * peak)); /* exp(-t) = band */
	struct step_metrics m;

	CHECK_NEAR(peak, 0.8589, 1e-3); /* at tan(10 t) = 10 */
	CHECK(metrics_step(ts, ys, n, &m) == 0);
	CHECK_NEAR(m.steady_state, 0.0, 1e-6);
	CHECK(m.overshoot_pct == 0.0);
	CHECK_MSG(m.settling_time_s <= t_env && m.settling_time_s >= t_env - M_PI / a,
		  "settling %.6f not in [%.6f, %.6f]", m.settling_time_s, t_env - M_PI / a, t_env);

	/* a small offset (a gauge zero error) is still "about zero": same answer */
	{
		double t0 = m.settling_time_s;

		for (size_t i = 0; i < n; i++)
			ys[i] += 1e-4;
		CHECK(metrics_step(ts, ys, n, &m) == 0);
		CHECK_NEAR(m.steady_state, 1e-4, 1e-6);
		CHECK(m.overshoot_pct == 0.0);
		CHECK_NEAR(m.settling_time_s, t0, 1e-3);
	}
}

TEST(metrics_steady_state_is_last_ten_percent)
{
	struct step_metrics m;

	for (size_t i = 0; i < 100; i++) {
		ts[i] = (double)i;
		ys[i] = (double)i;
	}
	CHECK(metrics_step(ts, ys, 100, &m) == 0);
	CHECK_NEAR(m.steady_state, 94.5, 1e-12); /* mean of 90..99 */
	/* a ramp never settles: the last sample is outside 2 % of 94.5 */
	CHECK(!m.settled);
	CHECK(m.settling_time_s == 99.0);
	CHECK_NEAR(m.overshoot_pct, (99.0 - 94.5) / 94.5 * 100.0, 1e-9);

	/* n = 15: ceil(1.5) = 2 samples */
	CHECK(metrics_step(ts, ys, 15, &m) == 0);
	CHECK_NEAR(m.steady_state, 13.5, 1e-12);
}

TEST(metrics_step_with_late_disturbance)
{
	/* a step that settles, is knocked out of the band once, and settles again */
	struct step_metrics m;

	for (size_t i = 0; i < 1000; i++) {
		ts[i] = 0.01 * (double)i;
		ys[i] = i < 10 ? 0.0 : 2.0;
	}
	ys[500] = 2.5; /* outside 2 % of 2.0 at t = 5.00 */
	CHECK(metrics_step(ts, ys, 1000, &m) == 0);
	CHECK_NEAR(m.steady_state, 2.0, 1e-12);
	/* excess 0.46 at 5.00, -0.04 at 5.01: crossing at 5.00 + 0.46/0.50 * 0.01 */
	CHECK_NEAR(m.settling_time_s, 5.0 + 0.0092, 1e-9);
	CHECK_NEAR(m.overshoot_pct, 25.0, 1e-9);
}

TEST(metrics_step_coasting_arm_far_from_zero_is_not_settled)
{
	/* an arm still turning at 0.8 rad/s when the record starts, at -50 rad,
	 * for 5 s: 2 % of its -52 rad end is a 1 rad band, wider than its last
	 * second's travel; judged on the move from -50 rad it is not settled */
	struct step_metrics m;

	for (size_t i = 0; i < 500; i++) {
		ts[i] = 0.01 * (double)i;
		ys[i] = -50.0 - 0.8 * ts[i];
	}
	CHECK(metrics_step(ts, ys, 500, &m) == 0);
	CHECK(!m.settled);
	CHECK_NEAR(m.settling_time_s, 4.99, 1e-9);
}

TEST(metrics_step_is_judged_on_the_move_from_its_start)
{
	/* the same second-order step from 0 and from 7 rad: the same settling
	 * time and overshoot, the steady state moved by 7 */
	double p[3] = {0.3, 6.0, 0.5};
	struct step_metrics a, b;
	size_t n = sample(second_order, p, 10, 0.001);

	CHECK(metrics_step(ts, ys, n, &a) == 0);
	for (size_t i = 0; i < n; i++)
		ys[i] += 7.0;
	CHECK(metrics_step(ts, ys, n, &b) == 0);
	CHECK(a.settled && b.settled);
	CHECK_NEAR(b.steady_state, a.steady_state + 7.0, 1e-9);
	CHECK_NEAR(b.settling_time_s, a.settling_time_s, 1e-9);
	CHECK_NEAR(b.overshoot_pct, a.overshoot_pct, 1e-9);
	CHECK(a.overshoot_pct > 30);
}

TEST(metrics_step_rejects_short)
{
	struct step_metrics m;
	double t[1] = {0}, y[1] = {1};

	CHECK(metrics_step(t, y, 1, &m) == -EINVAL);
	CHECK(metrics_step(t, y, 0, &m) == -EINVAL);
	CHECK(metrics_step(NULL, y, 1, &m) == -EINVAL);
}

TEST(metrics_max_abs_and_rms)
{
	double y[4] = {-3.0, 2.0, 1.0, 0.5};
	size_t n = 1000;

	CHECK(metrics_max_abs(y, 4) == 3.0);
	CHECK_NEAR(metrics_rms(y, 4), sqrt((9.0 + 4.0 + 1.0 + 0.25) / 4.0), 1e-15);
	CHECK(metrics_max_abs(y, 0) == 0.0);
	CHECK(metrics_rms(y, 0) == 0.0);
	/* sine over whole periods: rms 1/sqrt(2) */
	for (size_t i = 0; i < n; i++)
		ys[i] = sin(2 * M_PI * 5.0 * (double)i / (double)n);
	CHECK_NEAR(metrics_rms(ys, n), M_SQRT1_2, 1e-12);
	CHECK_NEAR(metrics_max_abs(ys, n), 1.0, 1e-12);
}

TEST(metrics_percentile_nearest_rank)
{
	double y[100];

	for (int i = 0; i < 100; i++)
		y[i] = (double)(100 - i); /* 100 .. 1, sorted by the call */
	CHECK(metrics_percentile(y, 100, 50) == 50.0);
	CHECK(metrics_percentile(y, 100, 99) == 99.0);
	CHECK(metrics_percentile(y, 100, 100) == 100.0);
	CHECK(metrics_percentile(y, 100, 0) == 1.0);
	CHECK(metrics_percentile(y, 100, 99.5) == 100.0);
	CHECK(metrics_percentile(y, 3, 50) == 2.0);
	CHECK(metrics_percentile(y, 0, 50) == 0.0);
}
