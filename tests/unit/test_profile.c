/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * test_profile.c - command profiles: bang-bang at its switching instants,
 * segments and CSV profiles (linear and hold) at, between and outside
 * their points, every CSV error with its "PATH:LINE:", a 100k-row profile
 * swept forwards, backwards and at random, and the row limit.
 */
#include <errno.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "daemon/profile.h"
#include "test.h"
#include "tests/unit/rig_fixture.h"

#define DAC_V 10.0 /* the test rig's DAC range: [-DAC_V, DAC_V] */

static void cfg_base(struct cfg *c)
{
	memset(c, 0, sizeof(*c));
	for (int j = 0; j < CFG_JOINTS; j++) {
		c->backend.dac[j].min_V = -DAC_V;
		c->backend.dac[j].max_V = DAC_V;
	}
}

static bool starts_with(const char *s, const char *prefix)
{
	return !strncmp(s, prefix, strlen(prefix));
}

/* Write @n bytes of @data to a new temporary file; its name goes to @path. Return: 0 or -1. */
static int tmp_write(char *path, size_t len, const void *data, size_t n)
{
	FILE *f;
	int fd;

	snprintf(path, len, "/tmp/flexrig-test-profile-XXXXXX");
	fd = mkstemp(path);
	if (fd < 0)
		return -1;
	f = fdopen(fd, "w");
	if (!f) {
		close(fd);
		unlink(path);
		return -1;
	}
	if (n && fwrite(data, 1, n, f) != n) {
		fclose(f);
		unlink(path);
		return -1;
	}
	if (fclose(f)) {
		unlink(path);
		return -1;
	}
	return 0;
}

/* profile_init of joint @joint as a CSV profile read from @path. */
static int init_csv_path(struct profile *p, struct cfg *c, int joint, const char *path,
			 enum cfg_interp interp, char *err, size_t errlen)
{
	c->profile[joint].kind = CFG_PROFILE_CSV;
	c->profile[joint].interp = interp;
	snprintf(c->profile[joint].csv_path, sizeof(c->profile[joint].csv_path), "%s", path);
	return profile_init(p, c, joint, err, errlen);
}

/* -------------------------------------------------------------------- zero, bang-bang */

TEST(profile_zero_is_zero)
{
	struct profile p;
	struct cfg c;
	char err[256] = "";
	const double ts[] = {-1, 0, 0.5, 1e3, INFINITY, -INFINITY, NAN};

	cfg_base(&c);
	CHECK(profile_init(&p, &c, 0, err, sizeof(err)) == 0);
	CHECK(p.kind == CFG_PROFILE_ZERO);
	for (size_t i = 0; i < sizeof(ts) / sizeof(ts[0]); i++)
		CHECK(profile_volts(&p, ts[i]) == 0.0);
	profile_free(&p);
}

static void bangbang(struct cfg *c, int joint, double amp, double t0, double t1, double t2)
{
	c->profile[joint].kind = CFG_PROFILE_BANGBANG;
	c->profile[joint].amplitude_V = amp;
	c->profile[joint].start_s = t0;
	c->profile[joint].switch_s = t1;
	c->profile[joint].stop_s = t2;
}

TEST(profile_bangbang_switching_instants)
{
	struct profile p;
	struct cfg c;
	char err[256] = "";
	const struct {
		double t, v;
	} want[] = {
	    {-1, 0},
	    {0, 0},
	    {nextafter(1.0, 0), 0},
	    {1.0, 2.5}, /* [start, switch): +amplitude, start included */
	    {1.5, 2.5},
	    {nextafter(2.0, 0), 2.5},
	    {2.0, -2.5}, /* [switch, stop): -amplitude, switch included */
	    {3.0, -2.5},
	    {nextafter(3.5, 0), -2.5},
	    {3.5, 0}, /* stop excluded */
	    {100, 0},
	    {INFINITY, 0},
	    {NAN, 0},
	};

	cfg_base(&c);
	bangbang(&c, 1, 2.5, 1.0, 2.0, 3.5);
	CHECK_MSG(profile_init(&p, &c, 1, err, sizeof(err)) == 0, "%s", err);
	for (size_t i = 0; i < sizeof(want) / sizeof(want[0]); i++) {
		double v = profile_volts(&p, want[i].t);

		CHECK_MSG(v == want[i].v, "t = %.17g: got %g V, want %g V", want[i].t, v,
			  want[i].v);
	}
	profile_free(&p);
}

TEST(profile_bangbang_negative_amplitude)
{
	struct profile p;
	struct cfg c;
	char err[256] = "";

	cfg_base(&c);
	bangbang(&c, 0, -1.5, 0.0, 0.25, 0.75);
	CHECK_MSG(profile_init(&p, &c, 0, err, sizeof(err)) == 0, "%s", err);
	CHECK(profile_volts(&p, nextafter(0.0, -1)) == 0.0);
	CHECK(profile_volts(&p, 0.0) == -1.5);
	CHECK(profile_volts(&p, 0.1) == -1.5);
	CHECK(profile_volts(&p, nextafter(0.25, 0)) == -1.5);
	CHECK(profile_volts(&p, 0.25) == 1.5);
	CHECK(profile_volts(&p, 0.5) == 1.5);
	CHECK(profile_volts(&p, 0.75) == 0.0);
	CHECK(profile_volts(&p, 0.1) == -1.5); /* back in time: no state */
	profile_free(&p);
}

TEST(profile_bangbang_rejects_bad_config)
{
	struct profile p;
	struct cfg c;
	char err[256] = "";

	cfg_base(&c);
	bangbang(&c, 0, 12.0, 0.0, 1.0, 2.0); /* beyond DAC_V */
	CHECK(profile_init(&p, &c, 0, err, sizeof(err)) == -EINVAL);
	CHECK_MSG(strstr(err, "outside the DAC range [-10, 10] V"), "%s", err);
	CHECK(p.t_s == NULL && p.kind == CFG_PROFILE_ZERO);

	c.backend.dac[0].min_V = 0; /* unipolar DAC: -amplitude does not fit */
	bangbang(&c, 0, 5.0, 0.0, 1.0, 2.0);
	CHECK(profile_init(&p, &c, 0, err, sizeof(err)) == -EINVAL);
	CHECK_MSG(strstr(err, "+/-5 V is outside the DAC range [0, 10] V"), "%s", err);

	cfg_base(&c);
	bangbang(&c, 0, 1.0, 1.0, 0.5, 2.0);
	CHECK(profile_init(&p, &c, 0, err, sizeof(err)) == -EINVAL);
	CHECK_MSG(strstr(err, "start_s < switch_s < stop_s"), "%s", err);

	bangbang(&c, 0, NAN, 0.0, 1.0, 2.0);
	CHECK(profile_init(&p, &c, 0, err, sizeof(err)) == -EINVAL);
	CHECK_MSG(strstr(err, "finite"), "%s", err);

	CHECK(profile_init(&p, &c, CFG_JOINTS, err, sizeof(err)) == -EINVAL);
	CHECK_MSG(strstr(err, "no such joint"), "%s", err);
	profile_free(&p);
}

/* -------------------------------------------------------------------- segments */

static void segments(struct cfg *c, int joint, enum cfg_interp interp)
{
	static const struct cfg_segment_point pts[] = {{0.5, 1}, {1.5, 3}, {2.5, -1}, {3.0, -1}};

	c->profile[joint].kind = CFG_PROFILE_SEGMENTS;
	c->profile[joint].interp = interp;
	c->profile[joint].n_points = 4;
	memcpy(c->profile[joint].points, pts, sizeof(pts));
}

struct tv {
	double t, v;
};

static void check_table(struct profile *p, const struct tv *want, size_t n, double tol)
{
	for (size_t i = 0; i < n; i++) {
		double v = profile_volts(p, want[i].t);

		CHECK_MSG(fabs(v - want[i].v) <= tol, "t = %.17g: got %.17g V, want %.17g V",
			  want[i].t, v, want[i].v);
	}
}

TEST(profile_segments_linear)
{
	struct profile p;
	struct cfg c;
	char err[256] = "";
	const struct tv want[] = {
	    {-1, 1}, /* before the first point: its value */
	    {0, 1},	 {0.5, 1},  {0.75, 1.5}, {1.0, 2},  {1.5, 3},  {1.75, 2},
	    {2.0, 1},	 {2.5, -1}, {2.75, -1},	 {3.0, -1}, {4.0, -1}, /* after the last point: its
									  value */
	    {1.25, 2.5},					       /* backwards */
	    {0.6, 1.2},	 {NAN, 1},				       /* never NaN out */
	};

	cfg_base(&c);
	segments(&c, 0, CFG_INTERP_LINEAR);
	CHECK_MSG(profile_init(&p, &c, 0, err, sizeof(err)) == 0, "%s", err);
	CHECK(p.n == 4);
	check_table(&p, want, sizeof(want) / sizeof(want[0]), 1e-12);
	profile_free(&p);
}

TEST(profile_segments_hold)
{
	struct profile p;
	struct cfg c;
	char err[256] = "";
	const struct tv want[] = {
	    {-1, 1},
	    {0.5, 1},
	    {1.0, 1},
	    {nextafter(1.5, 0), 1},
	    {1.5, 3},
	    {2.0, 3},
	    {nextafter(2.5, 0), 3},
	    {2.5, -1},
	    {2.9, -1},
	    {3.0, -1},
	    {99, -1},
	    {1.5, 3},
	    {0.7, 1}, /* backwards */
	};

	cfg_base(&c);
	segments(&c, 1, CFG_INTERP_HOLD);
	CHECK_MSG(profile_init(&p, &c, 1, err, sizeof(err)) == 0, "%s", err);
	check_table(&p, want, sizeof(want) / sizeof(want[0]), 0);
	profile_free(&p);
}

TEST(profile_segments_rejects_bad_points)
{
	struct profile p;
	struct cfg c;
	char err[256] = "";

	cfg_base(&c);
	segments(&c, 0, CFG_INTERP_LINEAR);
	c.profile[0].points[2].t_s = 1.5; /* equal to the previous */
	CHECK(profile_init(&p, &c, 0, err, sizeof(err)) == -EINVAL);
	CHECK_MSG(strstr(err, "point 2: time 1.5 s is not greater than the previous point's 1.5 s"),
		  "%s", err);

	segments(&c, 0, CFG_INTERP_LINEAR);
	c.profile[0].points[1].volts = 10.5;
	CHECK(profile_init(&p, &c, 0, err, sizeof(err)) == -EINVAL);
	CHECK_MSG(strstr(err, "point 1: 10.5 V is outside the DAC range [-10, 10] V"), "%s", err);

	segments(&c, 0, CFG_INTERP_LINEAR);
	c.profile[0].points[3].volts = NAN;
	CHECK(profile_init(&p, &c, 0, err, sizeof(err)) == -EINVAL);
	CHECK_MSG(strstr(err, "point 3 is not finite"), "%s", err);

	segments(&c, 0, CFG_INTERP_LINEAR);
	c.profile[0].n_points = 1;
	CHECK(profile_init(&p, &c, 0, err, sizeof(err)) == -EINVAL);
	CHECK_MSG(strstr(err, "need 2..64 points, got 1"), "%s", err);
	CHECK(p.t_s == NULL && p.volts == NULL && p.n == 0);
	profile_free(&p);
}

/* Jumps of more than a few segments go through the binary search, both ways. */
TEST(profile_segments_jumps)
{
	struct profile p;
	struct cfg c;
	char err[256] = "";
	const struct tv want[] = {
	    {0.5, 0.5},	 {8.5, 72.5}, {8.75, 76.75}, {0.25, 0.25},
	    {7.5, 56.5}, {3.5, 12.5}, {4.0, 16},     {9.0, 81},
	    {1.0, 1},	 {6.5, 42.5}, {2.5, 6.5},    {nextafter(9.0, 0), 81},
	};

	cfg_base(&c);
	c.backend.dac[0].max_V = 100;
	c.profile[0].kind = CFG_PROFILE_SEGMENTS;
	c.profile[0].interp = CFG_INTERP_LINEAR;
	c.profile[0].n_points = 10;
	for (int i = 0; i < 10; i++) {
		c.profile[0].points[i].t_s = i;
		c.profile[0].points[i].volts = i * i;
	}
	CHECK_MSG(profile_init(&p, &c, 0, err, sizeof(err)) == 0, "%s", err);
	check_table(&p, want, sizeof(want) / sizeof(want[0]), 1e-12);
	profile_free(&p);
}

/* -------------------------------------------------------------------- CSV */

/* Header, comments, blanks, spaces and tabs, CRLF, and no final newline. */
static const char good_csv[] = "# step test, joint 1\r\n"
			       "time_s, volts\r\n"
			       "\r\n"
			       "0, 0\r\n"
			       "  1.0 ,\t2.0\r\n"
			       "   # a comment between rows\r\n"
			       "2\t, -1 \t\r\n"
			       "3,1"; /* no final newline */

TEST(profile_csv_reads_and_interpolates)
{
	const struct tv lin[] = {
	    {-1, 0},   {0, 0},	     {0.5, 1}, {1.0, 2}, {1.5, 0.5},
	    {2.0, -1}, {2.25, -0.5}, {3.0, 1}, {10, 1},	 {0.25, 0.5}, /* backwards */
	};
	const struct tv hold[] = {
	    {-1, 0},   {0, 0},	    {0.5, 0}, {1.0, 2}, {1.99, 2},
	    {2.0, -1}, {2.999, -1}, {3.0, 1}, {10, 1},	{0.9, 0}, /* backwards */
	};
	struct profile p;
	struct cfg c;
	char path[64], err[256] = "";

	CHECK(tmp_write(path, sizeof(path), good_csv, strlen(good_csv)) == 0);
	cfg_base(&c);
	CHECK_MSG(init_csv_path(&p, &c, 0, path, CFG_INTERP_LINEAR, err, sizeof(err)) == 0, "%s",
		  err);
	CHECK(p.kind == CFG_PROFILE_CSV && p.interp == CFG_INTERP_LINEAR);
	CHECK(p.n == 4);
	if (p.n == 4) {
		CHECK(p.t_s[0] == 0 && p.t_s[1] == 1 && p.t_s[2] == 2 && p.t_s[3] == 3);
		CHECK(p.volts[0] == 0 && p.volts[1] == 2 && p.volts[2] == -1 && p.volts[3] == 1);
		check_table(&p, lin, sizeof(lin) / sizeof(lin[0]), 1e-12);
	}
	profile_free(&p);

	CHECK_MSG(init_csv_path(&p, &c, 1, path, CFG_INTERP_HOLD, err, sizeof(err)) == 0, "%s",
		  err);
	CHECK(p.n == 4);
	if (p.n == 4)
		check_table(&p, hold, sizeof(hold) / sizeof(hold[0]), 0);
	profile_free(&p);
	unlink(path);
}

TEST(profile_csv_no_header_and_bom)
{
	/* A BOM must not turn the first row into a "header" that is silently dropped. */
	static const char text[] = "\xEF\xBB\xBF"
				   "0.5,1\n1.5,-2\n";
	struct profile p;
	struct cfg c;
	char path[64], err[256] = "";

	CHECK(tmp_write(path, sizeof(path), text, strlen(text)) == 0);
	cfg_base(&c);
	CHECK_MSG(init_csv_path(&p, &c, 0, path, CFG_INTERP_LINEAR, err, sizeof(err)) == 0, "%s",
		  err);
	CHECK(p.n == 2);
	CHECK_NEAR(profile_volts(&p, 0), 1, 0);
	CHECK_NEAR(profile_volts(&p, 1.0), -0.5, 1e-12);
	CHECK_NEAR(profile_volts(&p, 2.0), -2, 0);
	profile_free(&p);
	unlink(path);
}

struct bad_csv {
	const char *text;
	size_t len; /* 0 = strlen(text) */
	int line;
	const char *phrase;
};

static const struct bad_csv bad_csvs[] = {
    {"time_s,volts\n0,0\n1,abc\n", 0, 3, ": volts is not a number: 'abc'"},
    {"0,0\nx1,2\n", 0, 2, ": time_s is not a number: 'x1'"},
    {"0,0\n1,\n", 0, 2, ": volts is not a number: ''"},
    {"0,0\ntime_s,volts\n", 0, 2, ": time_s is not a number: 'time_s'"}, /* late header */
    {"t,V\r\n0,0\r\n1,x\r\n", 0, 3, ": volts is not a number: 'x'"},	 /* no \r kept */
    {"# c\n\n  \n0,0\n1,2V\n", 0, 5, ": volts is not a number: '2V'"},	 /* lines counted */
    {"0,0\n1,nan\n", 0, 2, ": volts is not finite: 'nan'"},
    {"0,0\ninf,1\n", 0, 2, ": time_s is not finite: 'inf'"},
    {"0,0\n1,-1e999\n", 0, 2, ": volts is not finite: '-1e999'"},
    {"0,0\n1,2,3\n", 0, 2, ": expected 2 comma-separated fields (time_s,volts), got 3"},
    {"0,0\n1\n", 0, 2, ": expected 2 comma-separated fields (time_s,volts), got 1"},
    {"0,0\n1;2\n", 0, 2, ": expected 2 comma-separated fields (time_s,volts), got 1"},
    {"0,0\n2,1\n1.5,1\n", 0, 3, ": time 1.5 s is not greater than the previous row's 2 s"},
    {"0,0\n1,0\n1,1\n", 0, 3, ": time 1 s is not greater than the previous row's 1 s"},
    {"0,0\n0.10000000000000002,0\n0.1,0\n", 0, 3, /* one ulp apart: both shown apart */
     ": time 0.1 s is not greater than the previous row's 0.10000000000000002 s"},
    {"-0.5,0\n1,0\n", 0, 1, ": time must not be negative, got -0.5 s"},
    {"time_s,volts\n0,1\n", 0, 2, ": need at least 2 data rows, got 1"},
    {"# only a comment\ntime_s,volts\n", 0, 2, ": need at least 2 data rows, got 0"},
    {"", 0, 1, ": need at least 2 data rows, got 0"},
    {"0,0\n1,10.5\n", 0, 2, ": 10.5 V is outside the DAC range [-10, 10] V"},
    {"0,-10\n1,-10.001\n", 0, 2, ": -10.001 V is outside the DAC range [-10, 10] V"},
    {"0,0\n1,1\0\n", 9, 2, ": NUL byte in line"},
};

TEST(profile_csv_errors_name_path_and_line)
{
	for (size_t i = 0; i < sizeof(bad_csvs) / sizeof(bad_csvs[0]); i++) {
		const struct bad_csv *b = &bad_csvs[i];
		struct profile p;
		struct cfg c;
		char path[64], prefix[160], err[256] = "";
		int ret;

		if (tmp_write(path, sizeof(path), b->text, b->len ? b->len : strlen(b->text))) {
			CHECK_MSG(0, "case %zu: cannot write a temporary file", i);
			continue;
		}
		cfg_base(&c);
		ret = init_csv_path(&p, &c, 1, path, CFG_INTERP_LINEAR, err, sizeof(err));
		snprintf(prefix, sizeof(prefix), "%s:%d: ", path, b->line);
		CHECK_MSG(ret == -EINVAL, "case %zu: ret %d", i, ret);
		CHECK_MSG(starts_with(err, prefix), "case %zu: want \"%s\", got \"%s\"", i, prefix,
			  err);
		CHECK_MSG(strstr(err, b->phrase), "case %zu: want \"%s\" in \"%s\"", i, b->phrase,
			  err);
		/* a failed init leaves nothing allocated and a profile that reads 0 */
		CHECK(p.t_s == NULL && p.volts == NULL && p.n == 0);
		CHECK(profile_volts(&p, 1.0) == 0.0);
		profile_free(&p);
		unlink(path);
	}
}

TEST(profile_csv_missing_or_unreadable_file)
{
	struct profile p;
	struct cfg c;
	char dir[] = "/tmp/flexrig-test-profile-dir-XXXXXX";
	char path[128], want[192], err[256] = "";

	CHECK(mkdtemp(dir) != NULL);
	snprintf(path, sizeof(path), "%s/missing.csv", dir);
	cfg_base(&c);
	CHECK(init_csv_path(&p, &c, 0, path, CFG_INTERP_LINEAR, err, sizeof(err)) == -ENOENT);
	snprintf(want, sizeof(want), "%s: cannot open: %s", path, strerror(ENOENT));
	CHECK_MSG(!strcmp(err, want), "want \"%s\", got \"%s\"", want, err);
	CHECK(p.t_s == NULL && p.n == 0);

	/* a directory is refused at the open, saying what it is */
	CHECK(init_csv_path(&p, &c, 0, dir, CFG_INTERP_LINEAR, err, sizeof(err)) == -EINVAL);
	snprintf(want, sizeof(want), "%s: not a regular file (a directory)", dir);
	CHECK_MSG(!strcmp(err, want), "want \"%s\", got \"%s\"", want, err);
	CHECK(p.t_s == NULL && p.n == 0);

	/* a FIFO with no writer: refused at once, not waited on forever */
	snprintf(path, sizeof(path), "%s/fifo.csv", dir);
	CHECK(mkfifo(path, 0600) == 0);
	CHECK(init_csv_path(&p, &c, 0, path, CFG_INTERP_LINEAR, err, sizeof(err)) == -EINVAL);
	snprintf(want, sizeof(want), "%s: not a regular file (a FIFO)", path);
	CHECK_MSG(!strcmp(err, want), "want \"%s\", got \"%s\"", want, err);
	unlink(path);
	profile_free(&p);
	rmdir(dir);
}

/* -------------------------------------------------------------------- large CSV, cursor */

#define BIG_ROWS 100000
#define BIG_DT	 0.25 /* exact in binary and in decimal */

static double big_volts(int i)
{
	return ((i * 37) % 201 - 100) / 20.0; /* [-5, 5], jumpy, so a wrong segment shows */
}

/* The value a linear BIG profile must give at @t, computed from the formula, not the table. */
static double big_expected(double t, enum cfg_interp interp)
{
	int i;
	double r;

	if (t <= 0)
		return big_volts(0);
	if (t >= (BIG_ROWS - 1) * BIG_DT)
		return big_volts(BIG_ROWS - 1);
	i = (int)floor(t / BIG_DT);
	if (interp == CFG_INTERP_HOLD)
		return big_volts(i);
	r = (t - i * BIG_DT) / BIG_DT;
	return (1 - r) * big_volts(i) + r * big_volts(i + 1);
}

static int big_write(char *path, size_t len)
{
	FILE *f;
	int fd;

	snprintf(path, len, "/tmp/flexrig-test-profile-XXXXXX");
	fd = mkstemp(path);
	if (fd < 0)
		return -1;
	f = fdopen(fd, "w");
	if (!f) {
		close(fd);
		return -1;
	}
	fprintf(f, "time_s,volts\n");
	for (int i = 0; i < BIG_ROWS; i++)
		fprintf(f, "%.2f,%.17g\n", i * BIG_DT, big_volts(i));
	return fclose(f) ? -1 : 0;
}

TEST(profile_csv_large_increasing_t)
{
	struct profile p;
	struct cfg c;
	char path[64], err[256] = "";
	const double step = BIG_DT / 4; /* four ticks per row, some on the points */
	const enum cfg_interp interps[] = {CFG_INTERP_LINEAR, CFG_INTERP_HOLD};
	int bad = 0, bad_cursor = 0;

	CHECK(big_write(path, sizeof(path)) == 0);
	cfg_base(&c);
	for (int k = 0; k < 2; k++) {
		CHECK_MSG(init_csv_path(&p, &c, 0, path, interps[k], err, sizeof(err)) == 0, "%s",
			  err);
		CHECK(p.n == BIG_ROWS);
		if (p.n != BIG_ROWS)
			break;
		for (long n = -8; n <= 4L * BIG_ROWS + 8; n++) {
			double t = n * step, v = profile_volts(&p, t);
			double want = big_expected(t, interps[k]);

			if (!(fabs(v - want) <= 1e-12) && bad++ < 5)
				CHECK_MSG(0, "interp %d: t = %.17g: got %.17g, want %.17g", k, t, v,
					  want);
			/* inside the table the cursor sits on the segment just used */
			if (t > 0 && t < (BIG_ROWS - 1) * BIG_DT && p.cursor != (int)(n / 4) &&
			    bad_cursor++ < 5)
				CHECK_MSG(0, "t = %.17g: cursor %d, want %ld", t, p.cursor, n / 4);
		}
		profile_free(&p);
	}
	CHECK(bad == 0);
	CHECK(bad_cursor == 0);
	unlink(path);
}

TEST(profile_csv_large_backwards_and_random_t)
{
	struct profile p;
	struct cfg c;
	char path[64], err[256] = "";
	const double t_end = (BIG_ROWS - 1) * BIG_DT;
	unsigned long s = 12345;
	int bad = 0;

	CHECK(big_write(path, sizeof(path)) == 0);
	cfg_base(&c);
	CHECK_MSG(init_csv_path(&p, &c, 1, path, CFG_INTERP_LINEAR, err, sizeof(err)) == 0, "%s",
		  err);
	CHECK(p.n == BIG_ROWS);
	if (p.n == BIG_ROWS) {
		/* a descending sweep */
		for (double t = t_end + 1; t >= -1; t -= 0.3) {
			double v = profile_volts(&p, t), want = big_expected(t, CFG_INTERP_LINEAR);

			if (!(fabs(v - want) <= 1e-9) && bad++ < 5)
				CHECK_MSG(0, "down: t = %.17g: got %.17g, want %.17g", t, v, want);
		}
		/* far jumps both ways, from a fixed-seed LCG so failures repeat */
		for (int n = 0; n < 20000; n++) {
			double t, v, want;

			s = s * 6364136223846793005UL + 1442695040888963407UL;
			t = -10 + (t_end + 20) * (double)(s >> 11) / 9007199254740992.0;
			v = profile_volts(&p, t);
			want = big_expected(t, CFG_INTERP_LINEAR);
			if (!(fabs(v - want) <= 1e-9) && bad++ < 5)
				CHECK_MSG(0, "random: t = %.17g: got %.17g, want %.17g", t, v,
					  want);
		}
		/* the end, then straight back to the second segment */
		CHECK(profile_volts(&p, t_end) == big_volts(BIG_ROWS - 1));
		CHECK_NEAR(profile_volts(&p, 1.5 * BIG_DT), (big_volts(1) + big_volts(2)) / 2,
			   1e-12);
		CHECK(p.cursor == 1);
	}
	CHECK(bad == 0);
	profile_free(&p);
	unlink(path);
}

/* PROFILE_CSV_MAX rows load; one more is an error on that row's line. */
TEST(profile_csv_row_limit)
{
	struct profile p;
	struct cfg c;
	char path[64], prefix[160], err[256] = "";
	FILE *f;
	int fd;

	snprintf(path, sizeof(path), "/tmp/flexrig-test-profile-XXXXXX");
	fd = mkstemp(path);
	CHECK(fd >= 0);
	if (fd < 0)
		return;
	f = fdopen(fd, "w");
	CHECK(f != NULL);
	if (!f) {
		close(fd);
		unlink(path);
		return;
	}
	fprintf(f, "time_s,volts\n");
	for (int i = 0; i < PROFILE_CSV_MAX; i++)
		fprintf(f, "%d,1\n", i);
	fflush(f);

	cfg_base(&c);
	CHECK_MSG(init_csv_path(&p, &c, 0, path, CFG_INTERP_HOLD, err, sizeof(err)) == 0, "%s",
		  err);
	CHECK(p.n == PROFILE_CSV_MAX);
	CHECK(profile_volts(&p, PROFILE_CSV_MAX + 5.0) == 1.0);
	profile_free(&p);

	fprintf(f, "%d,1\n", PROFILE_CSV_MAX);
	fclose(f);
	CHECK(init_csv_path(&p, &c, 0, path, CFG_INTERP_HOLD, err, sizeof(err)) == -EINVAL);
	snprintf(prefix, sizeof(prefix), "%s:%d: more than %d data rows", path, PROFILE_CSV_MAX + 2,
		 PROFILE_CSV_MAX);
	CHECK_MSG(!strcmp(err, prefix), "want \"%s\", got \"%s\"", prefix, err);
	CHECK(p.t_s == NULL && p.n == 0);
	profile_free(&p);
	unlink(path);
}

TEST(profile_free_zeroed_and_twice)
{
	struct profile p;
	struct cfg c;
	char err[256] = "";

	memset(&p, 0, sizeof(p));
	profile_free(&p);
	CHECK(p.t_s == NULL && p.volts == NULL && p.n == 0);
	CHECK(profile_volts(&p, 1.0) == 0.0);

	cfg_base(&c);
	segments(&c, 0, CFG_INTERP_LINEAR);
	CHECK(profile_init(&p, &c, 0, err, sizeof(err)) == 0);
	profile_free(&p);
	profile_free(&p); /* free zeroes the struct: a second free is harmless */
	CHECK(p.t_s == NULL && p.n == 0);
}

/* A shaped profile's config: the paper's rig and model, 10 ms, ZVD on mode 1. */
static void cfg_shaped(struct cfg *c, enum cfg_shaper_type type)
{
	cfg_base(c);
	fixture_paper_rig(&c->rig, &c->model, 0.0);
	c->model.substeps = 0;
	c->loop.period_ms = 10;
	c->shaper.type = type;
	c->shaper.mode = 1;
	c->shaper.vtol = 0.05;
	c->shaper.frequency_hz = 0;
	c->shaper.damping_ratio = -1;
}

/* The loop's time of tick @n (daemon/loop.c), so edges land exactly as they do there. */
static double tick_s(long long n)
{
	return (double)n * 1e7 * 1e-9;
}

TEST(profile_shaped_is_the_sum_of_delayed_copies)
{
	for (int type = CFG_SHAPER_ZV; type <= CFG_SHAPER_EI; type++) {
		struct cfg c;
		struct profile raw, sh;
		double last_nonzero = -1, sum = 0;
		char err[256];

		cfg_shaped(&c, (enum cfg_shaper_type)type);
		c.profile[0] = (struct cfg_profile){.kind = CFG_PROFILE_BANGBANG,
						    .amplitude_V = -0.15,
						    .start_s = 0,
						    .switch_s = 0.42,
						    .stop_s = 0.84};
		CHECK(profile_init(&sh, &c, 0, err, sizeof(err)) == 0);
		c.shaper.type = CFG_SHAPER_NONE;
		CHECK(profile_init(&raw, &c, 0, err, sizeof(err)) == 0);
		CHECK(raw.shaper.n == 0 && sh.shaper.n >= 3);
		for (int i = 0; i < sh.shaper.n; i++) {
			sum += sh.shaper.amp[i];
			CHECK(sh.shaper.amp[i] > 0);
			CHECK_NEAR(sh.shaper.t_s[i], sh.shaper_ticks[i] * 0.01, 1e-12);
		}
		CHECK_NEAR(sum, 1, 1e-9);
		for (long long n = 0; n < 150; n++) {
			double want = 0, got = profile_volts(&sh, tick_s(n));

			for (int i = 0; i < sh.shaper.n; i++)
				want += sh.shaper.amp[i] *
					profile_volts(&raw, tick_s(n - sh.shaper_ticks[i]));
			CHECK_MSG(got == want, "type %d tick %lld: %.17g != %.17g", type, n, got,
				  want);
			if (got != 0)
				last_nonzero = tick_s(n);
		}
		/* the move ends later by the shaper's duration */
		CHECK_NEAR(last_nonzero + 0.01, 0.84 + shaper_duration_s(&sh.shaper), 1e-9);
		profile_free(&sh);
		profile_free(&raw);
	}
}

TEST(profile_shaped_segments_keep_their_cursors)
{
	struct cfg c;
	struct profile raw, sh;
	char err[256];

	cfg_shaped(&c, CFG_SHAPER_ZVD);
	c.profile[1].kind = CFG_PROFILE_SEGMENTS;
	c.profile[1].interp = CFG_INTERP_LINEAR;
	c.profile[1].n_points = CFG_SEGMENTS_MAX;
	for (int i = 0; i < CFG_SEGMENTS_MAX; i++)
		c.profile[1].points[i] = (struct cfg_segment_point){0.013 * i, sin(i) * 2};
	CHECK(profile_init(&sh, &c, 1, err, sizeof(err)) == 0);
	c.shaper.type = CFG_SHAPER_NONE;
	CHECK(profile_init(&raw, &c, 1, err, sizeof(err)) == 0);
	/* off the tick grid too: each copy is the profile at t - t_i */
	for (int k = 0; k < 1000; k++) {
		double t = 0.00093 * k, want = 0;

		for (int i = 0; i < sh.shaper.n; i++)
			want += sh.shaper.amp[i] * profile_volts(&raw, t - sh.shaper.t_s[i]);
		CHECK_NEAR(profile_volts(&sh, t), want, 1e-12);
	}
	/* each copy moved its own cursor forward */
	for (int i = 0; i + 1 < sh.shaper.n; i++)
		CHECK(sh.shaper_cursor[i] >= sh.shaper_cursor[i + 1]);
	CHECK(sh.shaper_cursor[0] == CFG_SEGMENTS_MAX - 2 || sh.shaper_cursor[0] > 50);
	/* before the start every copy holds the first point: unity gain */
	CHECK_NEAR(profile_volts(&sh, 0), c.profile[1].points[0].volts, 1e-12);
	profile_free(&sh);
	profile_free(&raw);
}

TEST(profile_shaper_that_cannot_be_built_is_an_error)
{
	struct cfg c;
	struct profile p;
	char err[256] = "";

	cfg_shaped(&c, CFG_SHAPER_ZV);
	c.loop.period_ms = 70;
	c.profile[0].kind = CFG_PROFILE_ZERO;
	CHECK(profile_init(&p, &c, 0, err, sizeof(err)) == -EINVAL);
	CHECK_MSG(strstr(err, "negative impulse"), "err: %s", err);
	CHECK(p.shaper.n == 0 && p.t_s == NULL);
}
