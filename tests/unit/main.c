/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * main.c - runs every registered unit test, or those whose name contains
 * argv[1], and prints "unit: N passed, N failed".
 */
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "test.h"

void test_tmpdir(char *dir, size_t len)
{
	snprintf(dir, len, "/tmp/flexrig-test-files-XXXXXX");
	if (!mkdtemp(dir))
		dir[0] = '\0';
}

void test_rm_rf(const char *dir)
{
	char cmd[320];

	snprintf(cmd, sizeof(cmd), "rm -rf '%s'", dir);
	if (system(cmd) != 0)
		printf("    could not remove %s\n", dir);
}

void test_put(const char *path, const char *text)
{
	FILE *f = fopen(path, "w");

	if (f) {
		fputs(text, f);
		fclose(f);
	}
}

#define TESTS_MAX 512

static struct {
	const char *name;
	void (*fn)(void);
} tests[TESTS_MAX];
static int n_tests;
static int case_failures;

void test_register(const char *name, void (*fn)(void))
{
	if (n_tests < TESTS_MAX) {
		tests[n_tests].name = name;
		tests[n_tests].fn = fn;
		n_tests++;
	}
}

void test_fail(const char *file, int line, const char *fmt, ...)
{
	va_list ap;

	case_failures++;
	if (case_failures > 10)
		return;
	fprintf(stdout, "    %s:%d: ", file, line);
	va_start(ap, fmt);
	vfprintf(stdout, fmt, ap);
	va_end(ap);
	fputc('\n', stdout);
}

static int by_name(const void *a, const void *b)
{
	const char *const *x = a, *const *y = b;
	return strcmp(*x, *y);
}

int main(int argc, char **argv)
{
	int passed = 0, failed = 0;

	qsort(tests, n_tests, sizeof(tests[0]), by_name);
	for (int i = 0; i < n_tests; i++) {
		struct timespec t0, t1;

		if (argc > 1 && !strstr(tests[i].name, argv[1]))
			continue;
		case_failures = 0;
		clock_gettime(CLOCK_MONOTONIC, &t0);
		tests[i].fn();
		clock_gettime(CLOCK_MONOTONIC, &t1);
		double ms = (t1.tv_sec - t0.tv_sec) * 1e3 + (t1.tv_nsec - t0.tv_nsec) / 1e6;
		printf("%s %s (%.0f ms)\n", case_failures ? "FAIL" : "ok  ", tests[i].name, ms);
		fflush(stdout);
		if (case_failures)
			failed++;
		else
			passed++;
	}
	printf("unit: %d passed, %d failed\n", passed, failed);
	return failed ? 1 : 0;
}
