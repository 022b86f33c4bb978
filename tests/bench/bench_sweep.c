/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * bench_sweep.c - wall time of `flexrig sweep config/paper.yaml --payload
 * 0,0.05,0.1`: three child runs on the available cores, their metrics,
 * gnuplot's five figures and the page.  Median and spread of several
 * sweeps.  A benchmark, not a test: it asserts nothing (the budget is
 * 2 s on the development machine).  Run from the top of the tree.
 */
#include <spawn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#define SWEEPS 5

extern char **environ;

static int cmpd(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;

	return (x > y) - (x < y);
}

static double now_s(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* One sweep into a fresh directory.  Return: its wall time, or -1. */
static double one_sweep(void)
{
	char dir[] = "/tmp/flexrig-bench-sweep-XXXXXX", out[64], cmd[96];
	char *argv[] = {"./flexrig", "sweep", "config/paper.yaml", "--payload", "0,0.05,0.1",
			"--out",     out,     "--quiet",	   NULL};
	double t0, t;
	int status;
	pid_t pid;

	if (!mkdtemp(dir))
		return -1;
	snprintf(out, sizeof(out), "%s/s", dir);
	t0 = now_s();
	if (posix_spawn(&pid, "./flexrig", NULL, NULL, argv, environ))
		return -1;
	if (waitpid(pid, &status, 0) < 0 || !WIFEXITED(status) || WEXITSTATUS(status) != 0)
		t = -1;
	else
		t = now_s() - t0;
	snprintf(cmd, sizeof(cmd), "rm -rf '%s'", dir);
	if (system(cmd) != 0)
		fprintf(stderr, "bench: could not remove %s\n", dir);
	return t;
}

int main(void)
{
	double t[SWEEPS];
	long cpus = sysconf(_SC_NPROCESSORS_ONLN);

	for (int i = 0; i < SWEEPS; i++) {
		t[i] = one_sweep();
		if (t[i] < 0) {
			fprintf(stderr,
				"bench: flexrig sweep failed (run it by hand to see why)\n");
			return 1;
		}
	}
	qsort(t, SWEEPS, sizeof(t[0]), cmpd);
	printf(
	    "bench sweep, 3 payloads of the paper run   median %.2f s wall  (min %.2f, max %.2f; "
	    "%d sweeps, %ld CPUs; budget 2 s)\n",
	    t[SWEEPS / 2], t[0], t[SWEEPS - 1], SWEEPS, cpus);
	return 0;
}
