/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * outfile.c - see outfile.h.  Writing through a renamed temporary file is
 * what makes a file whole or absent: rename(2) replaces the name in one
 * step, and the fsync before it puts the bytes on disk first.
 */
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdatomic.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "config/errmsg.h"
#include "config/outfile.h"

/* The directory part of @path ("." for a bare name) into @dir. */
static void dir_part(const char *path, char *dir, size_t len)
{
	const char *slash = strrchr(path, '/');

	if (!slash)
		snprintf(dir, len, ".");
	else if (slash == path)
		snprintf(dir, len, "/");
	else
		snprintf(dir, len, "%.*s", (int)(slash - path), path);
}

/* What a non-regular file is, in a person's words. */
static const char *kind_of(mode_t m)
{
	return S_ISLNK(m)    ? "a symbolic link"
	       : S_ISDIR(m)  ? "a directory"
	       : S_ISFIFO(m) ? "a FIFO"
	       : S_ISCHR(m)  ? "a character device"
	       : S_ISBLK(m)  ? "a block device"
	       : S_ISSOCK(m) ? "a socket"
			     : "not a file";
}

int outfile_check_target(const char *path, char *err, size_t errlen)
{
	struct stat st;

	if (lstat(path, &st) || S_ISREG(st.st_mode))
		return 0;
	errmsg(err, errlen, "%s: not a regular file (%s): not replacing it", path,
	       kind_of(st.st_mode));
	return -EEXIST;
}

/* The directory of @path fsync()ed: the rename in it made durable (best effort). */
static void sync_dir_of(const char *path)
{
	char dir[PATH_MAX];
	int dfd;

	dir_part(path, dir, sizeof(dir));
	dfd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
	if (dfd >= 0) {
		fsync(dfd);
		close(dfd);
	}
}

int outfile_place(const char *tmp, const char *path, char *err, size_t errlen)
{
	int fd = open(tmp, O_RDONLY | O_CLOEXEC), ret;

	if (fd < 0 || fsync(fd)) {
		ret = -errno;
		if (fd >= 0)
			close(fd);
		errmsg(err, errlen, "%s: fsync: %s", tmp, strerror(-ret));
		return ret;
	}
	close(fd);
	ret = outfile_check_target(path, err, errlen);
	if (ret)
		return ret;
	if (rename(tmp, path)) {
		ret = -errno;
		errmsg(err, errlen, "rename %s to %s: %s", tmp, path, strerror(-ret));
		return ret;
	}
	sync_dir_of(path);
	return 0;
}

int outfile_begin(struct outfile *o, const char *path, const void *data, size_t len, char *err,
		  size_t errlen)
{
	static atomic_uint serial; /* temporary names of this process's threads differ */
	const char *p = data;
	int ret = 0;

	o->fd = -1;
	if (snprintf(o->path, sizeof(o->path), "%s", path) >= (int)sizeof(o->path)) {
		errmsg(err, errlen, "%s: path too long", path);
		return -ENAMETOOLONG;
	}
	ret = outfile_check_target(path, err, errlen);
	if (ret)
		return ret;
	for (int tries = 0; o->fd < 0; tries++) {
		unsigned n = atomic_fetch_add(&serial, 1);

		if (snprintf(o->tmp, sizeof(o->tmp), "%s.%ld-%u.tmp", path, (long)getpid(), n) >=
		    (int)sizeof(o->tmp)) {
			errmsg(err, errlen, "%s: path too long", path);
			return -ENAMETOOLONG;
		}
		o->fd = open(o->tmp, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
		if (o->fd < 0 && (errno != EEXIST || tries == 100)) {
			ret = -errno;
			errmsg(err, errlen, "%s: %s", path, strerror(-ret));
			return ret;
		}
	}
	while (len) {
		ssize_t n = write(o->fd, p, len);

		if (n < 0 && errno == EINTR)
			continue;
		if (n <= 0) {
			ret = n < 0 ? -errno : -EIO;
			goto err_close_tmp;
		}
		p += n;
		len -= (size_t)n;
	}
	return 0;

err_close_tmp:
	close(o->fd);
	o->fd = -1;
	unlink(o->tmp);
	errmsg(err, errlen, "%s: %s", path, strerror(-ret));
	return ret;
}

int outfile_commit(struct outfile *o, char *err, size_t errlen)
{
	int fd = o->fd, ret = 0;

	o->fd = -1;
	if (fsync(fd)) {
		ret = -errno;
		goto err_close_tmp;
	}
	if (close(fd)) {
		ret = -errno;
		goto err_unlink_tmp;
	}
	if (outfile_check_target(o->path, err, errlen)) {
		unlink(o->tmp); /* what is there now is not a file: left as it is */
		return -EEXIST;
	}
	if (rename(o->tmp, o->path)) {
		ret = -errno;
		goto err_unlink_tmp;
	}
	/* the rename itself is durable once the directory is synced; best effort */
	sync_dir_of(o->path);
	return 0;

err_close_tmp:
	close(fd);
err_unlink_tmp:
	unlink(o->tmp);
	errmsg(err, errlen, "%s: %s", o->path, strerror(-ret));
	return ret;
}

void outfile_abort(struct outfile *o)
{
	if (o->fd < 0)
		return;
	close(o->fd);
	o->fd = -1;
	unlink(o->tmp);
}

int outfile_write(const char *path, const void *data, size_t len, char *err, size_t errlen)
{
	struct outfile o;
	int ret = outfile_begin(&o, path, data, len, err, errlen);

	return ret ? ret : outfile_commit(&o, err, errlen);
}

int outfile_mkdir_p(const char *dir, char *err, size_t errlen)
{
	char path[PATH_MAX];
	struct stat sb;
	int ret;

	if (!dir[0]) {
		errmsg(err, errlen, "an empty directory name");
		return -EINVAL;
	}
	if (snprintf(path, sizeof(path), "%s", dir) >= (int)sizeof(path)) {
		errmsg(err, errlen, "%s: path too long", dir);
		return -ENAMETOOLONG;
	}
	for (char *q = path + 1; *q; q++) {
		if (*q != '/')
			continue;
		*q = '\0';
		if (mkdir(path, 0755) && errno != EEXIST) {
			ret = -errno;
			errmsg(err, errlen, "mkdir %s: %s", path, strerror(-ret));
			return ret;
		}
		*q = '/';
	}
	if (mkdir(path, 0755) && errno != EEXIST) {
		ret = -errno;
		errmsg(err, errlen, "mkdir %s: %s", path, strerror(-ret));
		return ret;
	}
	if (stat(path, &sb)) {
		ret = -errno;
		errmsg(err, errlen, "%s: %s", path, strerror(-ret));
		return ret;
	}
	if (!S_ISDIR(sb.st_mode)) {
		errmsg(err, errlen, "%s: exists and is not a directory", path);
		return -ENOTDIR;
	}
	return 0;
}

int outfile_mkdir_new(const char *parent, const char *base, char *out, size_t outlen, char *err,
		      size_t errlen)
{
	int ret = outfile_mkdir_p(parent, err, errlen);

	if (ret)
		return ret;
	for (int k = 1; k <= 999; k++) {
		int n = k == 1 ? snprintf(out, outlen, "%s/%s", parent, base)
			       : snprintf(out, outlen, "%s/%s-%d", parent, base, k);

		if (n < 0 || (size_t)n >= outlen) {
			errmsg(err, errlen, "%s/%s: path too long", parent, base);
			return -ENAMETOOLONG;
		}
		if (!mkdir(out, 0755))
			return 0;
		if (errno != EEXIST) {
			ret = -errno;
			errmsg(err, errlen, "mkdir %s: %s", out, strerror(-ret));
			return ret;
		}
	}
	errmsg(err, errlen, "%s/%s: 999 directories of that name exist", parent, base);
	return -EEXIST;
}
