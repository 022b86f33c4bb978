/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * bench_process.c - the end-to-end path as a lab scripts it: whole
 * `flexrig run config/paper.yaml --quiet` processes (wall, CPU, peak RSS,
 * median of several) and a 100-value `flexrig sweep --payload` on every
 * core, each beside the loop-only time of the same runs (summary.json's
 * wall_s: the loop on the virtual clock), so that a regression of what
 * surrounds the loop shows.  A benchmark, not a test: it asserts nothing;
 * it prints the targets beside the figures.  Run from the top of the tree.
 *   BENCH_RUNS    runs of flexrig run (default 21)
 *   BENCH_SWEEPS  sweeps (default 3; 0: none)
 *   BENCH_SWEEP_N values of the sweep (default 100)
 *   BENCH_SCIPY   0: no SciPy reference
 */
#include <errno.h>
#include <spawn.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <jansson.h>

extern char **environ;

struct sample {
	double wall_s, cpu_s, rss_mib, loop_s;
};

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

static double tv_s(struct timeval tv)
{
	return (double)tv.tv_sec + 1e-6 * (double)tv.tv_usec;
}

/* @argv as a child; its wall time, and its CPU (and its children's) and peak RSS. */
static int spawn_wait(char **argv, struct sample *s)
{
	struct rusage ru;
	int status;
	pid_t pid;
	double t0 = now_s();

	if (posix_spawn(&pid, argv[0], NULL, NULL, argv, environ))
		return -1;
	/* wait4's usage is the child's own plus that of every child it waited for */
	if (wait4(pid, &status, 0, &ru) < 0 || !WIFEXITED(status) || WEXITSTATUS(status) != 0)
		return -1;
	s->wall_s = now_s() - t0;
	s->cpu_s = tv_s(ru.ru_utime) + tv_s(ru.ru_stime);
	s->rss_mib = (double)ru.ru_maxrss / 1024.0;
	return 0;
}

/* summary.json's wall_s: the loop's own time on the virtual clock. */
static double loop_wall_s(const char *dir)
{
	char path[512];
	json_error_t jerr;
	json_t *j;
	double v = -1;

	snprintf(path, sizeof(path), "%s/summary.json", dir);
	j = json_load_file(path, 0, &jerr);
	if (j) {
		v = json_number_value(json_object_get(j, "wall_s"));
		json_decref(j);
	}
	return v;
}

static void rm_rf(const char *dir)
{
	char cmd[600];

	snprintf(cmd, sizeof(cmd), "rm -rf '%s'", dir);
	if (system(cmd) != 0)
		fprintf(stderr, "bench: could not remove %s\n", dir);
}

/* median, min and max of @n values at @base with @stride bytes between them */
static void stats(const struct sample *s, int n, size_t off, double *med, double *lo, double *hi)
{
	double v[256];

	for (int i = 0; i < n; i++)
		v[i] = *(const double *)((const char *)&s[i] + off);
	qsort(v, (size_t)n, sizeof(v[0]), cmpd);
	*med = n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
	*lo = v[0];
	*hi = v[n - 1];
}

/* $@name as a number in [0, @max], @def when unset or not a number. */
static int env_int(const char *name, int def, int max)
{
	const char *v = getenv(name);
	char *end;
	long n;

	if (!v || !*v)
		return def;
	n = strtol(v, &end, 10);
	return *end || n < 0 ? def : n > max ? max : (int)n;
}

/*
 * What the machine gives right now: @cpus CPU-bound children, each
 * spinning for 0.3 s of its own CPU time.  Return: their wall / (CPU /
 * @cpus), 1.0 on an idle machine: a run (1) or a sweep (every CPU) that
 * waits for nothing shows the same ratio.
 */
static double contention(long cpus)
{
	double t0 = now_s(), cpu = 0;
	struct rusage ru;
	pid_t pid;

	for (long i = 0; i < cpus; i++) {
		pid = fork();
		if (pid == 0) {
			struct timespec ts;
			volatile unsigned long spin = 0;

			do {
				for (int k = 0; k < 100000; k++)
					spin++;
				clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
			} while ((double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec < 0.3);
			_exit(0);
		}
		if (pid < 0)
			return -1;
	}
	for (long i = 0; i < cpus; i++) {
		int st;

		if (wait4(-1, &st, 0, &ru) > 0)
			cpu += tv_s(ru.ru_utime) + tv_s(ru.ru_stime);
	}
	return (now_s() - t0) / (cpu / (double)cpus);
}

static int bench_run(const char *tmp, int runs, double *wall_s)
{
	struct sample s[256];
	double ratio[256], med, lo, hi, w, c, r, l, busy_before = contention(1), busy_after;
	char out[512];
	char *argv[] = {"./flexrig", "run", "config/paper.yaml", "--out", out, "--quiet", NULL};

	for (int i = 0; i < runs; i++) {
		snprintf(out, sizeof(out), "%s/run-%d", tmp, i);
		if (spawn_wait(argv, &s[i])) {
			fprintf(stderr, "bench: flexrig run failed (run it by hand to see why)\n");
			return -1;
		}
		s[i].loop_s = loop_wall_s(out);
		ratio[i] = s[i].wall_s / s[i].cpu_s;
		rm_rf(out);
	}
	busy_after = contention(1);
	qsort(ratio, (size_t)runs, sizeof(ratio[0]), cmpd);
	stats(s, runs, offsetof(struct sample, wall_s), &w, &lo, &hi);
	printf(
	    "bench process: flexrig run config/paper.yaml --quiet (5 s simulated), median of %d\n",
	    runs);
	printf("  wall     %6.1f ms  (min %.1f, max %.1f)   target <= 40 ms\n", 1e3 * w, 1e3 * lo,
	       1e3 * hi);
	stats(s, runs, offsetof(struct sample, cpu_s), &c, &lo, &hi);
	printf("  CPU      %6.1f ms  (min %.1f, max %.1f)   user + system, every thread\n", 1e3 * c,
	       1e3 * lo, 1e3 * hi);
	r = ratio[runs / 2];
	printf("  wall/CPU %6.2f     (min %.2f, max %.2f)   target <= 1.5\n", r, ratio[0],
	       ratio[runs - 1]);
	stats(s, runs, offsetof(struct sample, rss_mib), &med, &lo, &hi);
	printf("  peak RSS %6.2f MiB (min %.2f, max %.2f)\n", med, lo, hi);
	stats(s, runs, offsetof(struct sample, loop_s), &l, &lo, &hi);
	printf(
	    "  the loop alone (summary.json wall_s) %.1f ms: %.0f%% of the process's wall time\n",
	    1e3 * l, 100 * l / w);
	printf("  the machine meanwhile: a CPU-bound process ran at wall/CPU %.2f before and %.2f "
	       "after (1.00 when nothing else runs)\n",
	       busy_before, busy_after);
	*wall_s = w;
	return 0;
}

/*
 * The SciPy reference (tests/bench/scipy/solve_ivp.py): solve_ivp on the
 * model transcribed into NumPy (model_np.py), the lab's own script, and on
 * flexrig's derivative from libmodelref.so beside this program, which
 * favours SciPy; the ratio of each one's wall time to a whole flexrig
 * run's.  Skipped, saying why, without SciPy.
 */
static void bench_scipy(const char *tmp, double run_wall_s)
{
	char self[512], cmd[1600], line[512], dir[512];
	ssize_t n = readlink("/proc/self/exe", self, sizeof(self) - 1);
	double wall_np = -1, wall_c = -1;
	char *slash;
	FILE *p;

	if (n <= 0)
		return;
	self[n] = '\0';
	slash = strrchr(self, '/');
	if (slash)
		*slash = '\0';
	snprintf(dir, sizeof(dir), "%s/ref", tmp);
	snprintf(cmd, sizeof(cmd),
		 "./flexrig run config/paper.yaml --out '%s' --quiet && "
		 "/usr/bin/python3 tests/bench/scipy/solve_ivp.py '%s/libmodelref.so' "
		 "config/paper.yaml '%s/run.csv' 5 2>&1",
		 dir, self, dir);
	p = popen(cmd, "r");
	if (!p)
		return;
	while (fgets(line, sizeof(line), p)) {
		if (sscanf(line, "wall_s_numpy %lf", &wall_np) == 1 ||
		    sscanf(line, "wall_s_c %lf", &wall_c) == 1)
			continue;
		fputs(line, stdout);
	}
	if (pclose(p) != 0 || wall_np <= 0 || wall_c <= 0) {
		printf("bench scipy: skipped (no python3-scipy, or libmodelref.so not built: "
		       "make bench builds it)\n");
		return;
	}
	printf("  flexrig run, the whole process (median above), is %.0fx faster than the lab's "
	       "NumPy script (target >= 100x)\n",
	       wall_np / run_wall_s);
	printf("  and %.0fx faster than solve_ivp on flexrig's own derivative\n",
	       wall_c / run_wall_s);
	rm_rf(dir);
}

static int bench_sweep(const char *tmp, int sweeps, int n_values)
{
	struct sample s[16];
	long cpus = sysconf(_SC_NPROCESSORS_ONLN);
	double ratio[16], w, c, lo, hi, l, busy_before = contention(cpus), busy_after;
	char out[512], *list = malloc((size_t)n_values * 16 + 1);
	char *argv[] = {"./flexrig", "sweep", "config/paper.yaml", "--payload", list,
			"--out",     out,     "--quiet",	   NULL};
	size_t len = 0;

	if (!list)
		return -1;
	for (int i = 0; i < n_values; i++)
		len +=
		    (size_t)sprintf(list + len, "%s%.4g", i ? "," : "", 0.1 * i / (n_values - 1));
	for (int k = 0; k < sweeps; k++) {
		snprintf(out, sizeof(out), "%s/sweep-%d", tmp, k);
		if (spawn_wait(argv, &s[k])) {
			fprintf(stderr,
				"bench: flexrig sweep failed (run it by hand to see why)\n");
			free(list);
			return -1;
		}
		s[k].loop_s = 0;
		for (int i = 0; i < n_values; i++) {
			char dir[600];

			snprintf(dir, sizeof(dir), "%s/%02d-%.4g", out, i,
				 0.1 * i / (n_values - 1));
			s[k].loop_s += loop_wall_s(dir);
		}
		ratio[k] = s[k].wall_s / (s[k].cpu_s / (double)cpus);
		rm_rf(out);
	}
	free(list);
	busy_after = contention(cpus);
	qsort(ratio, (size_t)sweeps, sizeof(ratio[0]), cmpd);
	printf("bench process: flexrig sweep config/paper.yaml --payload (%d values, 0 to 0.1 kg) "
	       "--quiet, %ld CPUs, median of %d\n",
	       n_values, cpus, sweeps);
	stats(s, sweeps, offsetof(struct sample, wall_s), &w, &lo, &hi);
	printf("  wall     %6.2f s   (min %.2f, max %.2f)   target <= 3 s\n", w, lo, hi);
	stats(s, sweeps, offsetof(struct sample, cpu_s), &c, &lo, &hi);
	printf("  CPU      %6.2f s   (min %.2f, max %.2f)   the sweep and every child\n", c, lo,
	       hi);
	printf("  wall / (CPU / %ld cores) %.2f (min %.2f, max %.2f)   target <= 1.3\n", cpus,
	       ratio[sweeps / 2], ratio[0], ratio[sweeps - 1]);
	stats(s, sweeps, offsetof(struct sample, loop_s), &l, &lo, &hi);
	printf("  the loops alone (summary.json wall_s, summed) %.2f s: %.0f%% of the CPU\n", l,
	       100 * l / c);
	printf("  the machine meanwhile: %ld CPU-bound processes ran at wall / (CPU / cores) %.2f "
	       "before and %.2f after (1.00 when nothing else runs)\n",
	       cpus, busy_before, busy_after);
	return 0;
}

int main(void)
{
	char tmp[] = "/tmp/flexrig-bench-process-XXXXXX";
	int runs = env_int("BENCH_RUNS", 21, 256), sweeps = env_int("BENCH_SWEEPS", 3, 16);
	int values = env_int("BENCH_SWEEP_N", 100, 256), ret;
	double run_wall_s;

	if (!mkdtemp(tmp)) {
		fprintf(stderr, "bench: mkdtemp: %s\n", strerror(errno));
		return 1;
	}
	ret = bench_run(tmp, runs > 0 ? runs : 1, &run_wall_s);
	if (!ret && env_int("BENCH_SCIPY", 1, 1))
		bench_scipy(tmp, run_wall_s);
	if (!ret && sweeps)
		ret = bench_sweep(tmp, sweeps, values < 2 ? 2 : values);
	rm_rf(tmp);
	return ret ? 1 : 0;
}
