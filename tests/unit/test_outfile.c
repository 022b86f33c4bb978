/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * test_outfile.c - the writer of output files (config/outfile.h): a file
 * is whole or untouched when the disk refuses it, with no temporary left;
 * parallel callers never get the same new directory.
 */
#include <dirent.h>
#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "config/outfile.h"
#include "test.h"

/* Files in @dir other than @keep. */
static int others(const char *dir, const char *keep)
{
	DIR *d = opendir(dir);
	struct dirent *e;
	int n = 0;

	if (!d)
		return -1;
	while ((e = readdir(d)))
		if (strcmp(e->d_name, ".") && strcmp(e->d_name, "..") && strcmp(e->d_name, keep))
			n++;
	closedir(d);
	return n;
}

TEST(outfile_whole_or_untouched_on_a_full_disk)
{
	char dir[64], path[128], got[64] = "", err[256];
	static char big[65536];
	int fds[2], st;
	pid_t pid;
	FILE *f;

	test_tmpdir(dir, sizeof(dir));
	snprintf(path, sizeof(path), "%s/config.yaml", dir);
	CHECK(outfile_write(path, "old: 1\n", 7, err, sizeof(err)) == 0);
	memset(big, 'y', sizeof(big));
	CHECK(pipe(fds) == 0);
	fflush(stdout);
	pid = fork();
	if (pid == 0) {
		/* a file-size limit: write(2) fails with EFBIG past 4 KiB, as a full disk would */
		struct rlimit rl = {4096, 4096};
		int ret;

		signal(SIGXFSZ, SIG_IGN);
		setrlimit(RLIMIT_FSIZE, &rl);
		ret = outfile_write(path, big, sizeof(big), err, sizeof(err));
		if (write(fds[1], &ret, sizeof(ret)) < 0)
			_exit(3);
		_exit(0);
	}
	int ret = 0;
	close(fds[1]);
	CHECK(read(fds[0], &ret, sizeof(ret)) == sizeof(ret));
	close(fds[0]);
	waitpid(pid, &st, 0);
	CHECK_MSG(ret == -EFBIG, "outfile_write under the limit: %d", ret);
	f = fopen(path, "r");
	CHECK(f && fgets(got, sizeof(got), f));
	if (f)
		fclose(f);
	CHECK_MSG(!strcmp(got, "old: 1\n"), "the old file became '%s'", got);
	CHECK_MSG(others(dir, "config.yaml") == 0, "a temporary file was left in %s", dir);
	/* without the limit it is replaced, whole */
	CHECK(outfile_write(path, big, sizeof(big), err, sizeof(err)) == 0);
	struct stat sb;
	CHECK(stat(path, &sb) == 0 && sb.st_size == (off_t)sizeof(big));
	test_rm_rf(dir);
}

/* The first line of @path into @got ("" if none). */
static void first_line(const char *path, char *got, size_t len)
{
	FILE *f = fopen(path, "r");

	got[0] = '\0';
	if (f) {
		if (!fgets(got, (int)len, f))
			got[0] = '\0';
		fclose(f);
	}
}

/*
 * outfile_begin + outfile_commit is outfile_write in two halves, which a
 * caller may split across threads (configsync.c: config.yaml is synced while
 * the experiment starts): until the commit the old file is there and the
 * new one waits beside it; the commit puts it in place, the abort
 * removes it, and neither leaves a temporary behind.
 */
TEST(outfile_begin_commit_abort)
{
	char dir[64], path[128], got[64], err[256];
	struct outfile o;

	test_tmpdir(dir, sizeof(dir));
	snprintf(path, sizeof(path), "%s/config.yaml", dir);
	CHECK(outfile_write(path, "old: 1\n", 7, err, sizeof(err)) == 0);
	CHECK(outfile_begin(&o, path, "new: 2\n", 7, err, sizeof(err)) == 0);
	first_line(path, got, sizeof(got));
	CHECK_MSG(!strcmp(got, "old: 1\n"), "before the commit: '%s'", got);
	CHECK_MSG(others(dir, "config.yaml") == 1, "no temporary file beside it");
	CHECK(outfile_commit(&o, err, sizeof(err)) == 0);
	first_line(path, got, sizeof(got));
	CHECK_MSG(!strcmp(got, "new: 2\n"), "after the commit: '%s'", got);
	CHECK_MSG(others(dir, "config.yaml") == 0, "a temporary file was left in %s", dir);
	CHECK(outfile_begin(&o, path, "newer: 3\n", 9, err, sizeof(err)) == 0);
	outfile_abort(&o);
	outfile_abort(&o); /* twice is harmless */
	first_line(path, got, sizeof(got));
	CHECK_MSG(!strcmp(got, "new: 2\n"), "after the abort: '%s'", got);
	CHECK_MSG(others(dir, "config.yaml") == 0, "the abort left a temporary file");
	/* a directory that is not there: the error names the file, nothing is made */
	snprintf(path, sizeof(path), "%s/none/config.yaml", dir);
	CHECK(outfile_begin(&o, path, "x: 1\n", 5, err, sizeof(err)) == -ENOENT);
	CHECK_MSG(strstr(err, path) != NULL, "err: %s", err);
	test_rm_rf(dir);
}

TEST(outfile_mkdir_new_never_shares_a_directory)
{
	enum { KIDS = 6 };
	char dir[64], names[KIDS][192], err[256];
	int fds[KIDS][2];
	pid_t pid[KIDS];

	test_tmpdir(dir, sizeof(dir));
	fflush(stdout);
	for (int i = 0; i < KIDS; i++) {
		CHECK(pipe(fds[i]) == 0);
		pid[i] = fork();
		if (pid[i] == 0) {
			char out[192] = "";

			if (outfile_mkdir_new(dir, "paper-20240101-000000", out, sizeof(out), err,
					      sizeof(err)))
				snprintf(out, sizeof(out), "error: %s", err);
			if (write(fds[i][1], out, sizeof(out)) < 0)
				_exit(3);
			_exit(0);
		}
		close(fds[i][1]);
	}
	for (int i = 0; i < KIDS; i++) {
		CHECK(read(fds[i][0], names[i], sizeof(names[i])) == sizeof(names[i]));
		close(fds[i][0]);
		waitpid(pid[i], NULL, 0);
		CHECK_MSG(names[i][0] == '/', "child %d: %s", i, names[i]);
		for (int k = 0; k < i; k++)
			CHECK_MSG(strcmp(names[i], names[k]), "children %d and %d both got %s", k, i,
				  names[i]);
	}
	CHECK(others(dir, "") == KIDS);
	/* a file in the way of mkdir -p is named */
	char path[128];
	snprintf(path, sizeof(path), "%s/file", dir);
	test_put(path, "x");
	snprintf(path, sizeof(path), "%s/file/sub", dir);
	CHECK(outfile_mkdir_p(path, err, sizeof(err)) == -ENOTDIR);
	CHECK(outfile_mkdir_p("", err, sizeof(err)) == -EINVAL);
	test_rm_rf(dir);
}

