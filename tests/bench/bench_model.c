/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * bench_model.c - cost of one loop-period model step (the observer's
 * default: 2 modes per link, default substeps, foreshortening), as median
 * and p99 over many steps, with the first-order kinematics beside it, and
 * the sim plant's step (4 modes) both ways for comparison.
 * A benchmark, not a test: it asserts nothing.
 */
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "model/model.h"
#include "tests/unit/rig_fixture.h"

#define STEPS 200000

static int64_t now_ns(void)
{
	struct timespec t;
	clock_gettime(CLOCK_MONOTONIC, &t);
	return (int64_t)t.tv_sec * 1000000000 + t.tv_nsec;
}

static int cmp64(const void *a, const void *b)
{
	int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
	return (x > y) - (x < y);
}

static void run(const char *what, int modes, int substeps, bool fs, int steps)
{
	static int64_t t[STEPS];
	struct cfg_rig rig;
	struct cfg_model mc;
	struct model m;
	char err[256];

	fixture_paper_rig(&rig, &mc, 0.0);
	mc.modes_per_link = modes;
	mc.substeps = substeps;
	mc.foreshortening = fs ? CFG_TRUE : CFG_FALSE;
	if (model_init(&m, &rig, &mc, 0.01, err, sizeof(err))) {
		fprintf(stderr, "bench: %s\n", err);
		exit(1);
	}
	for (int i = 0; i < steps; i++) {
		/* the paper's bang-bang, repeated every 2 s, keeps the arm moving */
		double tt = fmod(i * 0.01, 2.0);
		double v[2] = {tt < 0.35 ? -0.15 : tt < 0.7 ? 0.15 : 0,
			       tt < 0.35 ? 0.03 : tt < 0.7 ? -0.03 : 0};
		int64_t t0 = now_ns();
		model_step(&m, v);
		t[i] = now_ns() - t0;
	}
	qsort(t, (size_t)steps, sizeof(t[0]), cmp64);
	printf("bench model_step %-36s modes=%d substeps=%-3d  median %6.0f ns  p99 %6.0f ns  "
	       "(%d steps)\n",
	       what, modes, m.substeps, (double)t[steps / 2], (double)t[steps * 99 / 100], steps);
}

int main(void)
{
	run("observer (default: auto)", 2, 0, true, STEPS);
	run("observer, first-order kinematics", 2, 0, false, STEPS);
	run("sim plant (default)", 4, 10, true, STEPS / 10);
	run("sim plant, first-order kinematics", 4, 10, false, STEPS / 10);
	return 0;
}
