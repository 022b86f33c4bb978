/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * bench_hal.c - one tick's HAL read + write (hal_read, then hal_write of
 * 0 V) on the backend FILE configures, as median and p99 over many ticks.
 * On the host `make bench` runs it on the sim backend; tests/vm/bench.sh
 * runs it in the VM on sim, Comedi (comedi_test) and CAN (vcan, with
 * flexrig can-rig answering), and reports each against the sim there.
 * A benchmark, not a test: it asserts nothing.
 * Usage: bench_hal [--ticks N] [FILE [KEY=VALUE]...]
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "config/cfg.h"
#include "hal/hal.h"

#define OVERRIDES_MAX 32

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

int main(int argc, char **argv)
{
	static struct cfg cfg;
	struct cfg_override over[OVERRIDES_MAX];
	const char *file = "config/paper.yaml";
	int n = 2000, warm = 50, n_over = 0, i = 1, faults = 0;
	char err[CFG_ERR_MAX];
	struct hal h;
	int64_t *t;

	if (i + 1 < argc && !strcmp(argv[i], "--ticks")) {
		n = atoi(argv[i + 1]);
		i += 2;
	}
	if (i < argc)
		file = argv[i++];
	for (; i < argc && n_over < OVERRIDES_MAX; i++) {
		char *eq = strchr(argv[i], '=');

		if (!eq)
			continue;
		*eq = '\0';
		over[n_over++] = (struct cfg_override){.key = argv[i], .value = eq + 1};
	}
	if (n < 10 || cfg_load(file, over, n_over, &cfg, err, sizeof(err))) {
		fprintf(stderr, "bench_hal: %s\n", n < 10 ? "--ticks wants at least 10" : err);
		return 1;
	}
	t = calloc((size_t)n, sizeof(*t));
	if (!t || hal_open(&h, &cfg, err, sizeof(err))) {
		fprintf(stderr, "bench_hal: %s\n", t ? err : "out of memory");
		return 1;
	}
	for (int k = -warm; k < n; k++) {
		struct hal_in in;
		struct hal_out out = {{0, 0}};
		int64_t t0 = now_ns();

		memset(&in, 0, sizeof(in));
		faults += hal_read(&h, (int64_t)(k + warm) * 10000000, &in) != 0;
		hal_write(&h, &out);
		if (k >= 0)
			t[k] = now_ns() - t0;
	}
	hal_close(&h);
	qsort(t, (size_t)n, sizeof(*t), cmp64);
	printf("bench hal read+write (%s backend)   median %8.1f us  p99 %8.1f us  (%d ticks, "
	       "%d faulted)\n",
	       cfg_backend_name(cfg.backend.type), (double)t[n / 2] * 1e-3,
	       (double)t[n * 99 / 100] * 1e-3, n, faults);
	free(t);
	return 0;
}
