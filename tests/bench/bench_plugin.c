/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * bench_plugin.c - what a control plugin costs the tick against the
 * built-in law it replaces: the LQR preset (config/paper-lqr.yaml) with
 * control.type lqr and with examples/controllers/lqr.so, the same law on
 * the same design.  First the control stage alone, as the tick calls it
 * (the built-in lqr_step; the plugin's inputs filled, then plugin_step:
 * the indirect call, its two clock reads and the clamp), in alternating
 * rounds of many calls, the median of the rounds' ns per call; then
 * whole ticks, the median of alternating runs' median tick.  A
 * benchmark, not a test: it asserts nothing.
 * Usage: bench_plugin [BUILD_DIR] (default build: BUILD_DIR/examples/controllers/lqr.so)
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "daemon/loop.h"
#include "daemon/runlog.h"
#include "hal/clock.h"

#define ROUNDS 21
#define CALLS  100000
#define RUNS   9

static int cmpd(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;
	return (x > y) - (x < y);
}

/* One experiment of the LQR preset with @over prepared for @loop into a scratch directory. */
static struct exp *prepare(struct loop *loop, struct cfg *cfg, const struct cfg_override *over,
			   int n, char *dir)
{
	char err[CFG_ERR_MAX];
	struct exp *e;
	int code;

	if (cfg_load("config/paper-lqr.yaml", over, n, cfg, err, sizeof(err)) || !mkdtemp(dir) ||
	    loop_init(loop, cfg, err, sizeof(err)) ||
	    !(e = exp_prepare(cfg, loop, dir, err, sizeof(err), &code))) {
		fprintf(stderr, "bench_plugin: %s\n", err);
		return NULL;
	}
	return e;
}

static void finish(struct loop *loop, struct exp *e, const char *dir, struct run_stats *st)
{
	char err[CFG_ERR_MAX], reason[256], cmd[64];

	exp_finish(e, loop, st, reason, sizeof(reason), err, sizeof(err));
	loop_fini(loop);
	snprintf(cmd, sizeof(cmd), "rm -rf %s", dir);
	if (system(cmd))
		fprintf(stderr, "bench_plugin: could not remove %s\n", dir);
}

/* The control stage's inputs for call @i: a setpoint move and an estimate that changes. */
static void inputs(struct exp *e, int i, double sp[2][4])
{
	for (int k = 0; k < e->lqr_ctl.g.n; k++)
		e->est.x[k] = 1e-3 * ((i + k) % 7);
	sp[0][0] = -0.5, sp[0][1] = 0.1 * (i % 5), sp[0][2] = 0.3, sp[0][3] = 0;
	sp[1][0] = 0.35, sp[1][1] = 0, sp[1][2] = -0.2, sp[1][3] = 0;
}

/* ns per call of the built-in lqr_step (@plugin false) or the plugin's path, over CALLS calls. */
static double round_ns(struct exp *e, bool plugin)
{
	double sp[2][4], u[2] = {0, 0}, prev[2] = {0.01, -0.01};
	char msg[192];
	volatile double sink = 0;
	int64_t t0 = mono_ns();

	for (int i = 0; i < CALLS; i++) {
		inputs(e, i, sp);
		if (plugin) {
			struct flexrig_ctl_input *pi = &e->plug.in;

			pi->t_s = i * 0.01;
			pi->tick = (uint64_t)i;
			pi->have_estimate = 1;
			pi->xhat = e->est.x;
			for (int j = 0; j < 2; j++) {
				pi->sp_rad[j] = sp[j][0];
				pi->sp_rate_rad_per_s[j] = sp[j][1];
				pi->sp_acc_rad_per_s2[j] = sp[j][2];
				pi->sp_jerk_rad_per_s3[j] = sp[j][3];
				pi->hub_rad[j] = sp[j][0];
				pi->defl_m[j] = 0;
				pi->tip_rad[j] = sp[j][0];
				pi->est_tip_rad[j] = sp[j][0];
				pi->prev_V[j] = prev[j];
			}
			plugin_step(&e->plug, u, msg, sizeof(msg));
		} else {
			lqr_step(&e->lqr_ctl, e->est.x, prev, sp, u);
		}
		sink += u[0];
	}
	(void)sink;
	return (double)(mono_ns() - t0) / CALLS;
}

/* One whole run's median tick (ns) of the LQR preset with @over. */
static int run_p50(const struct cfg_override *over, int n, double *p50)
{
	static struct cfg cfg;
	static struct loop loop;
	static const volatile sig_atomic_t no_stop = 0;
	char dir[] = "/tmp/flexrig-bench-XXXXXX";
	struct run_stats st;
	struct exp *e = prepare(&loop, &cfg, over, n, dir);

	if (!e || loop_submit(&loop, e))
		return -1;
	loop_run(&loop, &no_stop, true);
	finish(&loop, loop_collect(&loop), dir, &st);
	*p50 = (double)st.compute_p50_ns;
	return 0;
}

int main(int argc, char **argv)
{
	char so[CFG_PATH_MAX];
	struct cfg_override plug[] = {{"control.type", "plugin"}, {"control.plugin.path", so}};
	static struct cfg cfg;
	static struct loop loop;
	char dir[] = "/tmp/flexrig-bench-XXXXXX";
	double a[ROUNDS], b[ROUNDS], d[ROUNDS], ta[RUNS], tb[RUNS], td[RUNS];
	struct run_stats st;
	struct exp *e;

	snprintf(so, sizeof(so), "%s/examples/controllers/lqr.so", argc > 1 ? argv[1] : "build");
	if (access(so, R_OK)) {
		fprintf(stderr, "bench_plugin: no %s (make builds it)\n", so);
		return 1;
	}
	/* the stage: one experiment with the plugin, whose LQR design the built-in step uses too */
	e = prepare(&loop, &cfg, plug, 2, dir);
	if (!e || !e->plugin_lqr)
		return 1;
	plugin_reset(&e->plug);
	lqr_reset(&e->lqr_ctl);
	round_ns(e, false), round_ns(e, true); /* warm */
	for (int r = 0; r < ROUNDS; r++) {
		a[r] = round_ns(e, false);
		b[r] = round_ns(e, true);
		d[r] = b[r] - a[r];
	}
	finish(&loop, e, dir, &st);
	qsort(a, ROUNDS, sizeof(double), cmpd);
	qsort(b, ROUNDS, sizeof(double), cmpd);
	qsort(d, ROUNDS, sizeof(double), cmpd);
	printf("bench control stage, built-in LQR        median %6.1f ns per call\n",
	       a[ROUNDS / 2]);
	printf("bench control stage, LQR plugin          median %6.1f ns per call  (+%.1f ns: "
	       "median of %d alternating rounds of %d calls; spread %.1f..%.1f ns)\n",
	       b[ROUNDS / 2], d[ROUNDS / 2], ROUNDS, CALLS, d[0], d[ROUNDS - 1]);
	/* whole ticks: alternating runs of the preset */
	for (int r = 0; r < RUNS; r++) {
		if (run_p50(NULL, 0, &ta[r]) || run_p50(plug, 2, &tb[r]))
			return 1;
		td[r] = tb[r] - ta[r];
	}
	qsort(ta, RUNS, sizeof(double), cmpd);
	qsort(tb, RUNS, sizeof(double), cmpd);
	qsort(td, RUNS, sizeof(double), cmpd);
	printf("bench tick, LQR preset, built-in LQR     median %6.0f ns\n", ta[RUNS / 2]);
	printf("bench tick, LQR preset, LQR plugin       median %6.0f ns  (%+.0f ns: median of %d "
	       "alternating runs of 400 ticks; the tick's histogram buckets are ~7 %% wide)\n",
	       tb[RUNS / 2], td[RUNS / 2], RUNS);
	return 0;
}
