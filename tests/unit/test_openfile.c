/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * test_openfile.c - the opener of user-named files (config/openfile.h):
 * a FIFO, a directory or a device is refused at once, never waited on; a
 * regular file reads as any other; a line is read with a bound (run.csv's
 * too, whose torn end is flagged).
 */
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "config/openfile.h"
#include "hal/clock.h"
#include "hal/runcsv.h"
#include "test.h"

TEST(openfile_refuses_what_is_not_a_regular_file_at_once)
{
	static const struct {
		const char *name, *says;
	} cases[] = {
		{"fifo", "not a regular file (a FIFO)"},
		{"", "not a regular file (a directory)"},
		{"/dev/null", "not a regular file (a character device)"},
	};
	char dir[64], path[128], err[256];

	test_tmpdir(dir, sizeof(dir));
	snprintf(path, sizeof(path), "%s/fifo", dir);
	CHECK(mkfifo(path, 0600) == 0);
	for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
		int64_t t0 = mono_ns();
		FILE *f = (FILE *)1;

		if (cases[i].name[0] == '/')
			snprintf(path, sizeof(path), "%s", cases[i].name);
		else
			snprintf(path, sizeof(path), "%s%s%s", dir, cases[i].name[0] ? "/" : "",
				 cases[i].name);
		err[0] = '\0';
		CHECK_MSG(openfile_fd(path, OPENFILE_ANY_SIZE, err, sizeof(err)) == -EINVAL, "%s",
			  path);
		CHECK_MSG(strstr(err, cases[i].says) && !strncmp(err, path, strlen(path)),
			  "%s: '%s'", path, err);
		CHECK(openfile_stream(path, OPENFILE_ANY_SIZE, &f, err, sizeof(err)) == -EINVAL);
		CHECK(f == NULL);
		/* nothing waited for a writer: well under a second, even on a busy machine */
		CHECK_MSG(mono_ns() - t0 < 1000000000LL, "%s took %.3f s", path,
			  (double)(mono_ns() - t0) * 1e-9);
	}
	snprintf(path, sizeof(path), "%s/missing", dir);
	CHECK(openfile_fd(path, OPENFILE_ANY_SIZE, err, sizeof(err)) == -ENOENT);
	CHECK_MSG(strstr(err, ": cannot open: No such file or directory"), "'%s'", err);
	test_rm_rf(dir);
}

TEST(openfile_regular_file_reads_blocking_and_size_cap)
{
	char dir[64], path[128], err[256], buf[16];
	int fd;

	test_tmpdir(dir, sizeof(dir));
	snprintf(path, sizeof(path), "%s/a.txt", dir);
	test_put(path, "0123456789\n");
	fd = openfile_fd(path, OPENFILE_ANY_SIZE, err, sizeof(err));
	CHECK_MSG(fd >= 0, "%s", err);
	if (fd >= 0) {
		CHECK((fcntl(fd, F_GETFL) & O_NONBLOCK) == 0); /* cleared after the check */
		CHECK((fcntl(fd, F_GETFD) & FD_CLOEXEC) != 0);
		CHECK(read(fd, buf, sizeof(buf)) == 11);
		close(fd);
	}
	fd = openfile_fd(path, 11, err, sizeof(err)); /* at the cap is within it */
	CHECK(fd >= 0);
	if (fd >= 0)
		close(fd);
	CHECK(openfile_fd(path, 10, err, sizeof(err)) == -EFBIG);
	CHECK_MSG(strstr(err, "11 bytes, more than the 10 allowed"), "'%s'", err);
	test_rm_rf(dir);
}

TEST(openfile_getline_is_bounded)
{
	char dir[64], path[128], err[256], *line = NULL;
	size_t cap = 0;
	FILE *f;

	test_tmpdir(dir, sizeof(dir));
	snprintf(path, sizeof(path), "%s/lines", dir);
	f = fopen(path, "w");
	if (f) {
		fputs("short\n", f);
		fwrite("a\0b\n", 1, 4, f);
		fputs("exactly-16-byte\n", f); /* 16 with its newline */
		for (int i = 0; i < 100000; i++)
			fputc('x', f);
		fputs("\nlast", f);
		fclose(f);
	}
	CHECK(openfile_stream(path, OPENFILE_ANY_SIZE, &f, err, sizeof(err)) == 0);
	if (!f)
		return;
	CHECK(openfile_getline(f, &line, &cap, 16) == 6 && !strcmp(line, "short\n"));
	CHECK(openfile_getline(f, &line, &cap, 16) == 4 && strlen(line) == 1); /* NUL kept */
	CHECK(openfile_getline(f, &line, &cap, 16) == 16);
	CHECK(openfile_getline(f, &line, &cap, 16) == -E2BIG);
	CHECK_MSG(cap <= 17, "the buffer grew to %zu bytes for a 16-byte bound", cap);
	fclose(f);
	/* the same file, bound high enough: the long line, then the last without newline */
	CHECK(openfile_stream(path, OPENFILE_ANY_SIZE, &f, err, sizeof(err)) == 0);
	if (!f)
		return;
	for (int i = 0; i < 3; i++)
		CHECK(openfile_getline(f, &line, &cap, 200000) > 0);
	CHECK(openfile_getline(f, &line, &cap, 200000) == 100001);
	CHECK(openfile_getline(f, &line, &cap, 200000) == 4 && !strcmp(line, "last"));
	CHECK(openfile_getline(f, &line, &cap, 200000) == 0);
	fclose(f);
	free(line);
	test_rm_rf(dir);
}

TEST(runcsv_bounds_its_lines_and_flags_a_torn_end)
{
	char dir[64], path[128], err[256];
	struct runcsv r;
	FILE *f;

	test_tmpdir(dir, sizeof(dir));
	snprintf(path, sizeof(path), "%s/run.csv", dir);
	test_put(path, "# name: t\ntick,t_s\n0,0\n1,0.01\n2,0.0");
	CHECK(runcsv_load(path, &r, err, sizeof(err)) == 0);
	CHECK(r.rows == 2 && r.torn_line == 5); /* the fifth line of the file */
	runcsv_free(&r);
	test_put(path, "# name: t\ntick,t_s\n0,0\n1,0.01\n");
	CHECK(runcsv_load(path, &r, err, sizeof(err)) == 0);
	CHECK(r.rows == 2 && !r.torn_line);
	runcsv_free(&r);
	f = fopen(path, "w");
	if (f) {
		fputs("tick,t_s\n0,0\n# ", f);
		for (int i = 0; i < RUNCSV_LINE_MAX; i++)
			fputc('x', f);
		fputs("\n1,0.01\n", f);
		fclose(f);
	}
	CHECK(runcsv_load(path, &r, err, sizeof(err)) == -EINVAL);
	CHECK_MSG(strstr(err, "run.csv:3: line longer than 65536 bytes"), "'%s'", err);
	test_rm_rf(dir);
}
