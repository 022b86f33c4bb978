/*
 * outfile.h - the one writer of flexrig's output files (config.yaml,
 * summary.json, metrics.json, report.html, fit.*, figures, sweep pages):
 * each is written whole or not at all, so a full disk or a crash leaves
 * the previous file or none, never a cut one.  run.csv, which streams,
 * is the one exception (daemon/runlog.c).  Also: making run directories.
 */
#ifndef FLEXRIG_OUTFILE_H
#define FLEXRIG_OUTFILE_H

#include <stddef.h>

/*
 * outfile_write - @len bytes of @data as @path: into a temporary file
 * beside it (PATH.PID-N.tmp, created exclusively, mode 0644), fsync()ed,
 * renamed over @path, and the directory fsync()ed.  On any error the
 * temporary file is removed and @path is as it was.
 * Context: init (any thread but the RT one).
 * Return: 0, or -errno with @err = "PATH: REASON" (-ENOSPC for a full disk).
 */
int outfile_write(const char *path, const void *data, size_t len, char *err, size_t errlen);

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
