/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * runcols.h - the one table of run.csv's columns, in the order they are
 * written: each column's name, unit and a sentence saying what it holds.
 * The run log writes its column line from it, flexrig export gives each
 * dataset its unit and description from it, and the Python package's
 * python/flexrig/columns.py and docs/hdf5.md's column table are generated
 * from it (tools/gen-columns.sh; the unit tests compare them).
 */
#ifndef FLEXRIG_RUNCOLS_H
#define FLEXRIG_RUNCOLS_H

#include <stddef.h>
#include <stdio.h>

#define RUNCOLS_N 39 /* columns of a run.csv */

struct runcol {
	const char *name;	 /* "theta1_rad" */
	const char *unit;	 /* its name's suffix ("rad"), or "1" for a count or a code */
	const char *description; /* one sentence */
};

extern const struct runcol runcols[RUNCOLS_N];

/* runcols_find - the entry of column @name, or NULL.  Context: any. */
const struct runcol *runcols_find(const char *name);

/*
 * runcols_meta - the unit and description of a column named @name: the
 * table's for one of its columns; for another name (a CSV of another
 * system) the unit its suffix names if it is one of the table's units
 * (`foo_m` -> "m"), else "", and the description "".
 * Context: any.
 */
void runcols_meta(const char *name, const char **unit, const char **description);

/* The table's printed forms, for tools/gen-columns.sh (`flexrig --columns FORM`). */
enum runcols_form {
	RUNCOLS_PYTHON,	  /* python/flexrig/columns.py, whole */
	RUNCOLS_MARKDOWN, /* docs/hdf5.md's column table, between its markers */
};

/* runcols_print - the table as @form on @out.  Context: init. */
void runcols_print(FILE *out, enum runcols_form form);

#endif
