/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * openfile.c - see openfile.h.  The one place where a path a user named
 * becomes an open file: every reader of such files (configs, CSV
 * profiles, recordings, run directories) opens through here.
 */
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "config/errmsg.h"
#include "config/openfile.h"

/* What a non-regular file is, in a person's words. */
static const char *kind_of(mode_t m)
{
	if (S_ISDIR(m))
		return "a directory";
	if (S_ISFIFO(m))
		return "a FIFO";
	if (S_ISCHR(m))
		return "a character device";
	if (S_ISBLK(m))
		return "a block device";
	if (S_ISSOCK(m))
		return "a socket";
	return "not a file";
}

/* A regular file of at most @max_bytes.  Return: 0 or -errno with @err set. */
static int check_st(int fd, const char *path, off_t max_bytes, char *err, size_t errlen)
{
	struct stat st;
	int ret;

	if (fstat(fd, &st)) {
		ret = -errno;
		errmsg(err, errlen, "%s: cannot open: %s", path, strerror(-ret));
		return ret;
	}
	if (!S_ISREG(st.st_mode)) {
		errmsg(err, errlen, "%s: not a regular file (%s)", path, kind_of(st.st_mode));
		return -EINVAL;
	}
	if (max_bytes > 0 && st.st_size > max_bytes) {
		errmsg(err, errlen, "%s: %lld bytes, more than the %lld allowed", path,
		       (long long)st.st_size, (long long)max_bytes);
		return -EFBIG;
	}
	return 0;
}

int openfile_check_fd(int fd, const char *name, off_t max_bytes, char *err, size_t errlen)
{
	return check_st(fd, name, max_bytes, err, errlen);
}

int openfile_stream_fd(int fd, const char *name, off_t max_bytes, FILE **f, char *err,
		       size_t errlen)
{
	int d, ret;

	*f = NULL;
	ret = check_st(fd, name, max_bytes, err, errlen);
	if (ret)
		return ret;
	d = fcntl(fd, F_DUPFD_CLOEXEC, 0);
	if (d < 0 || lseek(d, 0, SEEK_SET) < 0 || !(*f = fdopen(d, "r"))) {
		ret = errno ? -errno : -ENOMEM;
		errmsg(err, errlen, "%s: cannot read: %s", name, strerror(-ret));
		if (d >= 0)
			close(d);
		return ret;
	}
	return 0;
}

int openfile_fd(const char *path, off_t max_bytes, char *err, size_t errlen)
{
	int fd, fl, ret;

	/* O_NONBLOCK: opening a FIFO with no writer, or a line that waits
	 * for its carrier, returns at once instead of waiting forever */
	fd = open(path, O_RDONLY | O_CLOEXEC | O_NOCTTY | O_NONBLOCK);
	if (fd < 0) {
		char cwd[PATH_MAX];

		ret = -errno;
		/* a relative name is looked for where the command runs: say where */
		if (ret == -ENOENT && path[0] != '/' && getcwd(cwd, sizeof(cwd)))
			errmsg(err, errlen,
			       "%s: cannot open: %s (looked for in %s, the current directory: "
			       "give the path from there, or an absolute one)",
			       path, strerror(-ret), cwd);
		else
			errmsg(err, errlen, "%s: cannot open: %s", path, strerror(-ret));
		return ret;
	}
	ret = check_st(fd, path, max_bytes, err, errlen);
	if (ret)
		goto err_close;
	fl = fcntl(fd, F_GETFL);
	if (fl < 0 || fcntl(fd, F_SETFL, fl & ~O_NONBLOCK)) {
		ret = -errno;
		errmsg(err, errlen, "%s: cannot open: %s", path, strerror(-ret));
		goto err_close;
	}
	return fd;

err_close:
	close(fd);
	return ret;
}

int openfile_stream(const char *path, off_t max_bytes, FILE **f, char *err, size_t errlen)
{
	int fd, ret;

	*f = NULL;
	fd = openfile_fd(path, max_bytes, err, errlen);
	if (fd < 0)
		return fd;
	*f = fdopen(fd, "r");
	if (!*f) {
		ret = errno ? -errno : -ENOMEM;
		errmsg(err, errlen, "%s: cannot open: %s", path, strerror(-ret));
		close(fd);
		return ret;
	}
	return 0;
}

ssize_t openfile_getline(FILE *f, char **line, size_t *cap, size_t max_len)
{
	size_t n = 0;
	int c;

	errno = 0;
	for (;;) {
		c = getc_unlocked(f);
		if (c == EOF)
			break;
		if (n == max_len)
			return -E2BIG;
		if (n + 2 > *cap) {
			size_t ncap = *cap ? *cap * 2 : 256;
			char *p;

			if (ncap > max_len + 1)
				ncap = max_len + 1;
			if (ncap < n + 2)
				ncap = n + 2;
			p = realloc(*line, ncap);
			if (!p)
				return -ENOMEM;
			*line = p;
			*cap = ncap;
		}
		(*line)[n++] = (char)c;
		if (c == '\n')
			break;
	}
	if (c == EOF && ferror(f))
		return errno ? -errno : -EIO;
	if (n)
		(*line)[n] = '\0';
	return (ssize_t)n;
}
