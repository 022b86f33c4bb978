/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * bench_loop.c - the full tick on the sim backend (HAL read + profile +
 * write, which steps the sim's plant, + observer + ring push) as median
 * and p99, and virtual-clock throughput of the paper experiment in
 * simulated seconds per wall second, median of several runs; then what
 * the Kalman filter adds to the paper preset's tick, and what the filter
 * and the LQR add to the LQR preset's over the same steps under a PID.
 * A benchmark, not a test: it asserts nothing.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "daemon/estimator.h"
#include "daemon/loop.h"
#include "daemon/lqr.h"
#include "daemon/runlog.h"
#include "hal/clock.h"

#define RUNS 9

static int cmpd(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;
	return (x > y) - (x < y);
}

static int one_run(const char *file, const struct cfg_override *over, int n_over, double *speed,
		   int64_t *p50, int64_t *p99)
{
	static struct cfg cfg;
	static struct loop loop;
	static const volatile sig_atomic_t no_stop = 0;
	struct run_stats st;
	char err[512], dir[] = "/tmp/flexrig-bench-XXXXXX", reason[256], cmd[64];

	int code;
	struct exp *e;

	if (cfg_load(file, over, n_over, &cfg, err, sizeof(err)) || !mkdtemp(dir) ||
	    loop_init(&loop, &cfg, err, sizeof(err)) ||
	    !(e = exp_prepare(&cfg, &loop, dir, err, sizeof(err), &code)) ||
	    loop_submit(&loop, e)) {
		fprintf(stderr, "bench: %s\n", err);
		return -1;
	}
	loop_run(&loop, &no_stop, true);
	e = loop_collect(&loop);
	exp_finish(e, &loop, &st, reason, sizeof(reason), err, sizeof(err));
	loop_fini(&loop);
	*speed = cfg.loop.duration_s / st.wall_s;
	*p50 = st.compute_p50_ns;
	*p99 = st.compute_p99_ns;
	snprintf(cmd, sizeof(cmd), "rm -rf %s", dir);
	return system(cmd);
}

/* Median over RUNS runs of the median and p99 tick of @file with @over. */
static int ticks(const char *file, const struct cfg_override *over, int n, double *p50_ns,
		 double *p99_ns, double *speed_x)
{
	double speed[RUNS], p50[RUNS], p99[RUNS];

	for (int i = 0; i < RUNS; i++) {
		int64_t a, b;
		if (one_run(file, over, n, &speed[i], &a, &b))
			return -1;
		p50[i] = (double)a;
		p99[i] = (double)b;
	}
	qsort(speed, RUNS, sizeof(double), cmpd);
	qsort(p50, RUNS, sizeof(double), cmpd);
	qsort(p99, RUNS, sizeof(double), cmpd);
	*p50_ns = p50[RUNS / 2];
	*p99_ns = p99[RUNS / 2];
	if (speed_x)
		memcpy(speed_x, speed, sizeof(speed));
	return 0;
}

/*
 * The filter's and the LQR's own work per tick, as the tick calls them,
 * timed over many calls: the loop's latency histogram is too coarse to
 * resolve it (its buckets are ~7 % wide at 15 us).  Return: ns per call.
 */
static double stages_ns(const char *file, double *est_ns)
{
	static struct cfg c;
	static struct model dm, om;
	static struct estimator est;
	static struct lqr lq;
	char err[CFG_ERR_MAX];
	const int n = 200000;
	double u[2] = {0, 0}, y[4], sp[2][4] = {{-0.5, 0, 0, 0}, {0.35, 0, 0, 0}}, spk[2][4];
	volatile double sink = 0;
	int64_t t0, t1, t2;
	double period_s;

	if (cfg_load(file, NULL, 0, &c, err, sizeof(err)))
		return -1;
	period_s = c.loop.period_ms * 1e-3;
	if (lqg_design_model_init(&dm, &c, period_s, err, sizeof(err)) ||
	    model_init(&om, &c.rig, &c.model, period_s, err, sizeof(err)) ||
	    estimator_init(&est, &dm, &c, period_s, err, sizeof(err)) ||
	    lqr_init(&lq, &est.k, &dm, &om, &c, err, sizeof(err))) {
		fprintf(stderr, "bench: %s\n", err);
		return -1;
	}
	estimator_reset(&est);
	lqr_reset(&lq);
	t0 = mono_ns();
	for (int i = 0; i < n; i++) {
		y[0] = -0.5 + 1e-3 * (i % 7), y[1] = 0.35, y[2] = 1e-4 * (i % 3), y[3] = 0;
		estimator_step(&est, y, u);
		sink += est.x[0];
	}
	t1 = mono_ns();
	for (int i = 0; i < n; i++) {
		y[0] = -0.5 + 1e-3 * (i % 7), y[1] = 0.35, y[2] = 1e-4 * (i % 3), y[3] = 0;
		estimator_step(&est, y, u);
		memcpy(spk, sp, sizeof(spk));
		lqr_shape(&lq, spk); /* the reference model, as the tick runs it */
		lqr_step(&lq, est.x, u, spk, u);
		sink += u[0];
	}
	t2 = mono_ns();
	(void)sink;
	*est_ns = (double)(t1 - t0) / n;
	return (double)(t2 - t1) / n;
}

int main(void)
{
	double speed[RUNS], a50, a99, b50, b99, c50, c99;
	/* the LQR preset's steps with a PID instead (gentle gains that hold at 10 ms), no filter */
	static const struct cfg_override pid[] = {
		{"control.type", "pid"},
		{"estimator.type", "none"},
		{"control.joints.0.kp_V_per_rad", "0.2"},
		{"control.joints.0.kd_V_s_per_rad", "0.05"},
		{"control.joints.1.kp_V_per_rad", "0.1"},
		{"control.joints.1.kd_V_s_per_rad", "0.01"},
	};
	static const struct cfg_override kalman[] = {{"estimator.type", "kalman"}};

	if (ticks("config/paper.yaml", NULL, 0, &a50, &a99, speed))
		return 1;
	printf("bench tick (sim backend, paper preset)   median %6.0f ns  p99 %6.0f ns  "
	       "(median of %d runs of 500 ticks)\n",
	       a50, a99, RUNS);
	printf("bench virtual clock, paper experiment    %.0fx real time (median of %d runs; "
	       "min %.0fx, max %.0fx)\n",
	       speed[RUNS / 2], RUNS, speed[0], speed[RUNS - 1]);
	if (ticks("config/paper.yaml", kalman, 1, &b50, &b99, NULL))
		return 1;
	printf("bench tick, paper preset + Kalman filter   median %6.0f ns  p99 %6.0f ns  "
	       "(+%.0f ns median)\n",
	       b50, b99, b50 - a50);
	if (ticks("config/paper-lqr.yaml", pid, (int)(sizeof(pid) / sizeof(pid[0])), &a50, &a99,
		  NULL) ||
	    ticks("config/paper-lqr.yaml", NULL, 0, &c50, &c99, NULL))
		return 1;
	printf("bench tick, LQR preset with a PID, no filter median %6.0f ns  p99 %6.0f ns\n", a50,
	       a99);
	printf("bench tick, LQR preset (filter + LQR)    median %6.0f ns  p99 %6.0f ns  "
	       "(+%.0f ns median)\n",
	       c50, c99, c50 - a50);
	{
		double e_ns, both_ns = stages_ns("config/paper-lqr.yaml", &e_ns);

		if (both_ns < 0)
			return 1;
		printf("bench Kalman update alone %.0f ns, Kalman update + LQR %.0f ns per tick "
		       "(LQR preset, 12 states; mean of 200000 calls)\n",
		       e_ns, both_ns);
	}
	return 0;
}
