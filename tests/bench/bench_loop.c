/*
 * bench_loop.c - the full tick on the sim backend (HAL read + profile +
 * write, which steps the sim's plant, + observer + ring push) as median
 * and p99, and virtual-clock throughput of the paper experiment in
 * simulated seconds per wall second, median of several runs.
 * A benchmark, not a test: it asserts nothing.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "daemon/loop.h"
#include "daemon/runlog.h"

#define RUNS 9

static int cmpd(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;
	return (x > y) - (x < y);
}

static int one_run(const char *file, double *speed, int64_t *p50, int64_t *p99)
{
	static struct cfg cfg;
	static struct loop loop;
	static const volatile sig_atomic_t no_stop = 0;
	struct run_stats st;
	char err[512], dir[] = "/tmp/flexrig-bench-XXXXXX", reason[256], cmd[64];

	int code;
	struct exp *e;

	if (cfg_load(file, NULL, 0, &cfg, err, sizeof(err)) || !mkdtemp(dir) ||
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

int main(void)
{
	double speed[RUNS], p50[RUNS], p99[RUNS];

	for (int i = 0; i < RUNS; i++) {
		int64_t a, b;
		if (one_run("config/paper.yaml", &speed[i], &a, &b))
			return 1;
		p50[i] = (double)a;
		p99[i] = (double)b;
	}
	qsort(speed, RUNS, sizeof(double), cmpd);
	qsort(p50, RUNS, sizeof(double), cmpd);
	qsort(p99, RUNS, sizeof(double), cmpd);
	printf("bench tick (sim backend, paper preset)   median %6.0f ns  p99 %6.0f ns  "
	       "(median of %d runs of 500 ticks)\n",
	       p50[RUNS / 2], p99[RUNS / 2], RUNS);
	printf("bench virtual clock, paper experiment    %.0fx real time (median of %d runs; "
	       "min %.0fx, max %.0fx)\n",
	       speed[RUNS / 2], RUNS, speed[0], speed[RUNS - 1]);
	return 0;
}
