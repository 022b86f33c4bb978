/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * runcsv.h - reads a flexrig run.csv back into columns: for
 * summary.json, `flexrig report`, and the replay backend.
 */
#ifndef FLEXRIG_RUNCSV_H
#define FLEXRIG_RUNCSV_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define RUNCSV_LINE_MAX 65536 /* bytes of one line, newline included, at most */

struct runcsv {
	size_t rows, cols;
	char **names;      /* cols column names, e.g. "theta1_rad" */
	double *data;      /* rows * cols, row-major */
	uint64_t config_hash;
	char start_time[64];
	char name[128];
	size_t torn_line;  /* 1-based line of a torn last line that was dropped; 0: none */
};

/*
 * runcsv_load - read @path.  A torn last line (no newline, or fewer
 * fields: what a crash mid-write could leave) is dropped, not an error,
 * and its line number kept in torn_line for readers that must refuse
 * it; any other bad row, or a line longer than RUNCSV_LINE_MAX, is an
 * error "PATH:LINE: message".  A path that is not a regular file is
 * refused without blocking (config/openfile.h).
 * Context: init.  Return: 0 or -errno / -EINVAL with @err set.
 */
int runcsv_load(const char *path, struct runcsv *r, char *err, size_t errlen);

/* runcsv_col - index of column @name, or -1.  Context: any. */
int runcsv_col(const struct runcsv *r, const char *name);

/* runcsv_get - value at (row, col).  Context: any. */
static inline double runcsv_get(const struct runcsv *r, size_t row, int col)
{
	return r->data[row * r->cols + (size_t)col];
}

void runcsv_free(struct runcsv *r);

#endif
