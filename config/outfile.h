/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * outfile.h - the one writer of flexrig's output files (config.yaml,
 * summary.json, metrics.json, report.html, fit.*, figures, sweep pages):
 * each is written whole or not at all, so a full disk or a crash leaves
 * the previous file or none, never a cut one.  run.csv, which streams,
 * is the one exception (daemon/runlog.c).  Also: making run directories.
 */
#ifndef FLEXRIG_OUTFILE_H
#define FLEXRIG_OUTFILE_H

#include <limits.h>
#include <stddef.h>

/*
 * outfile_write - @len bytes of @data as @path: into a temporary file
 * beside it (PATH.PID-N.tmp, created exclusively, mode 0644), fsync()ed,
 * renamed over @path, and the directory fsync()ed.  A @path that exists
 * and is not a regular file (a FIFO, a device, a symlink, a directory) is
 * refused, never replaced (outfile_check_target).  On any error the
 * temporary file is removed and @path is as it was.
 * Context: init (any thread but the RT one).
 * Return: 0, or -errno with @err = "PATH: REASON" (-ENOSPC for a full disk).
 */
int outfile_write(const char *path, const void *data, size_t len, char *err, size_t errlen);

/*
 * outfile_check_target - may an output file replace @path: it does not
 * exist, or it is a regular file (lstat: a symlink, FIFO, device,
 * directory or socket is refused, never replaced).  outfile_begin and
 * outfile_commit check it; a writer of its own temporary file (HDF5's)
 * calls it and outfile_place.  Context: init.
 * Return: 0, or -EEXIST with @err = "PATH: not a regular file (a FIFO):
 * not replacing it".
 */
int outfile_check_target(const char *path, char *err, size_t errlen);

/*
 * outfile_place - @tmp, a temporary file its caller wrote and closed
 * beside @path: fsync()ed, @path checked (outfile_check_target), @tmp
 * renamed over it and the directory fsync()ed.  On error @tmp is left for
 * its caller to remove.  Context: init.  Return: 0 or -errno with @err set.
 */
int outfile_place(const char *tmp, const char *path, char *err, size_t errlen);

/* An output file half-way through outfile_write: written, not yet synced or renamed. */
struct outfile {
	int fd; /* the temporary file; -1 when there is none */
	char path[PATH_MAX];
	char tmp[PATH_MAX + 32];
};

/*
 * outfile_begin - outfile_write's first half: @len bytes of @data into
 * the temporary file beside @path, left open in @o.  outfile_commit then
 * does the second half (fsync, rename over @path, the directory's fsync),
 * on any thread, or outfile_abort removes the temporary file; until then
 * @path is as it was.  For a caller whose next work need not wait for the
 * disk.  Context: init (any thread but the RT one).
 * Return: 0, or -errno with @err set and nothing left behind.
 */
int outfile_begin(struct outfile *o, const char *path, const void *data, size_t len, char *err,
		  size_t errlen);

/*
 * outfile_commit - sync @o's temporary file and rename it over its path
 * (see outfile_begin).  On error the temporary file is removed.
 * Context: init.  Return: 0, or -errno with @err = "PATH: REASON".
 */
int outfile_commit(struct outfile *o, char *err, size_t errlen);

/* outfile_abort - remove @o's temporary file, if any.  Context: init. */
void outfile_abort(struct outfile *o);

/*
 * outfile_mkdir_p - mkdir -p @dir (mode 0755): an existing directory is
 * fine, anything else of that name is not.
 * Context: init.  Return: 0, or -errno with @err set (-ENOTDIR: a file is
 * in the way).
 */
int outfile_mkdir_p(const char *dir, char *err, size_t errlen);

/*
 * outfile_mkdir_new - a directory nobody else has: PARENT/BASE, else
 * PARENT/BASE-2, PARENT/BASE-3, ... up to -999, each tried with mkdir(2),
 * which only one process can win, so that parallel callers never share
 * one.  @parent is made first if missing.  The name is written to @out.
 * Context: init.  Return: 0, -ENAMETOOLONG, -EEXIST (all 999 taken), or
 * -errno, with @err set.
 */
int outfile_mkdir_new(const char *parent, const char *base, char *out, size_t outlen, char *err,
		      size_t errlen);

#endif
