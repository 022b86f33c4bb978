/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * export.h - a run directory as one HDF5 file, run.h5, for MATLAB and
 * Python (`flexrig export`): every run.csv column as a dataset with its
 * unit and description, the resolved config, summary.json and
 * metrics.json.  The layout is docs/hdf5.md.  Offline only: never linked
 * into flexrigd.
 */
#ifndef FLEXRIG_EXPORT_H
#define FLEXRIG_EXPORT_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define EXPORT_CHUNK_ROWS 65536 /* 512 KiB of doubles: within HDF5's default 1 MiB chunk cache */
#define EXPORT_DEFLATE                                                                             \
	4 /* zlib level after the shuffle filter: 6 takes twice as long for 1% less */

/* What went into the file. */
struct export_info {
	char path[1024]; /* the file written */
	size_t rows, cols;
	bool summary; /* summary.json was there (a crashed run has none) */
	bool metrics; /* metrics.json was there (flexrig report writes it) */
	/* config.yaml's config hash, when it loads and is not run.csv's (0: it is, or unknown) */
	uint64_t yaml_hash, run_hash;
};

/* Why an export failed, for the exit code. */
enum export_fail {
	EXPORT_OK,
	EXPORT_NO_RUN,	/* no such directory, or its run.csv or config.yaml cannot be read */
	EXPORT_BAD_RUN, /* a torn or cut run.csv, a config.yaml or JSON file that does not parse */
	EXPORT_WRITE,	/* the output could not be written (or memory ran out) */
};

/*
 * export_run_h5 - write run directory @dir as HDF5 into @out (NULL:
 * DIR/run.h5).  The file is written under a temporary name beside @out,
 * fsync()ed and renamed over it, so @out is either the whole new file or
 * what it was before; a failed export leaves no temporary file.  A
 * run.csv whose last line is torn, or with fewer rows than summary.json
 * says were written, is refused: run.h5 holds whole runs only.
 * @info (may be NULL) says what went in; @why (may be NULL) the class of
 * failure.
 * Context: init (offline; the calling thread's HDF5 error printing is
 * turned off).
 * Return: 0, or -errno / -EINVAL / -EIO with @err set ("PATH: reason").
 */
int export_run_h5(const char *dir, const char *out, struct export_info *info, enum export_fail *why,
		  char *err, size_t errlen);

#endif
