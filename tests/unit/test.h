/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * test.h - the unit-test harness: TEST() registers a case, CHECK*() record
 * failures without stopping the case, the runner prints one line per case
 * and a closing "N passed, N failed".
 */
#ifndef FLEXRIG_TEST_H
#define FLEXRIG_TEST_H

#include <math.h>
#include <stddef.h>
#include <stdio.h>

void test_register(const char *name, void (*fn)(void));

/* Scratch files (main.c): a new directory under /tmp ("" if none could be
 * made), its removal with everything in it, a file of @text. */
void test_tmpdir(char *dir, size_t len);
void test_rm_rf(const char *dir);
void test_put(const char *path, const char *text);
void test_fail(const char *file, int line, const char *fmt, ...)
	__attribute__((format(printf, 3, 4)));

#define TEST(name)                                                                                 \
	static void name(void);                                                                    \
	__attribute__((constructor)) static void name##_register(void)                             \
	{                                                                                          \
		test_register(#name, name);                                                        \
	}                                                                                          \
	static void name(void)

#define CHECK(cond)                                                                                \
	do {                                                                                       \
		if (!(cond))                                                                       \
			test_fail(__FILE__, __LINE__, "%s", #cond);                                \
	} while (0)

#define CHECK_MSG(cond, ...)                                                                       \
	do {                                                                                       \
		if (!(cond))                                                                       \
			test_fail(__FILE__, __LINE__, __VA_ARGS__);                                \
	} while (0)

/* |a - b| <= tol, and neither is NaN */
#define CHECK_NEAR(a, b, tol)                                                                      \
	do {                                                                                       \
		double a_ = (a), b_ = (b), t_ = (tol);                                             \
		if (!(fabs(a_ - b_) <= t_))                                                        \
			test_fail(__FILE__, __LINE__, "%s = %.9g, %s = %.9g, |diff| %.3g > %.3g",  \
				  #a, a_, #b, b_, fabs(a_ - b_), t_);                               \
	} while (0)

#endif
