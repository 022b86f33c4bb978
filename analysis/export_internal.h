/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * export_internal.h - what the files of flexrig export share, and nothing
 * else includes: the run directory read and checked (exportin.c), the
 * HDF5 file and its objects (h5write.c), config.yaml and the JSON files
 * as groups and attributes (h5tree.c); export.c assembles run.h5 of them.
 * Every h5_* call does nothing once h->ret is set: the first failure is
 * kept, worded "FILE: object: reason", and the calls after it fall through.
 */
#ifndef FLEXRIG_EXPORT_INTERNAL_H
#define FLEXRIG_EXPORT_INTERNAL_H

#include <stdint.h>

#include <hdf5.h>
#include <jansson.h>

#include "analysis/export.h"
#include "config/tree.h"
#include "hal/runcsv.h"

/* ---- the inputs (exportin.c) ---- */

/* What a run directory holds, read and checked before anything is written. */
struct run_in {
	struct runcsv csv;
	char *yaml;			   /* config.yaml's text */
	struct cfg_node *config;	   /* and its tree */
	char *summary_text, *metrics_text; /* NULL when absent */
	json_t *summary, *metrics;
};

/*
 * run_in_load - run.csv, config.yaml, summary.json and metrics.json of
 * @dir into @in, each opened through config/openfile (a FIFO, a directory
 * or a device is refused at once), and checked: a torn or cut run.csv,
 * column names HDF5 cannot hold, a config.yaml or JSON file that does not
 * parse are refused.  Context: init.
 * Return: 0, or -errno with @err and @why set (and @in freed).
 */
int run_in_load(struct run_in *in, const char *dir, enum export_fail *why, char *err,
		size_t errlen);

/* run_in_free - what run_in_load read.  Safe on a zeroed struct.  Context: init. */
void run_in_free(struct run_in *in);

/* ---- the HDF5 file (h5write.c) ---- */

struct h5 {
	hid_t file;
	hid_t str;	       /* variable-length UTF-8 strings */
	hid_t lcpl;	       /* links: UTF-8 names, intermediate groups not created */
	hid_t gcpl;	       /* groups: members kept in creation order, no timestamps */
	hid_t acpl;	       /* attributes: UTF-8 names */
	const char *path;      /* the file's final name, for messages */
	const char *yaml_path; /* config.yaml's, for messages about it */
	int ret;	       /* first failure */
	enum export_fail why;
	char *err;
	size_t errlen;
};

/* h5_open - the property lists, the string type and the file @tmp.  Return: 0 or h->ret. */
int h5_open(struct h5 *h, const char *tmp);

/* h5_close - close everything; the file last, which writes its metadata.  Return: h->ret. */
int h5_close(struct h5 *h);

/* h5_fail - remember the first failure: "FILE: what: HDF5's (or the system's) reason". */
int h5_fail(struct h5 *h, hid_t loc, const char *fmt, ...) __attribute__((format(printf, 3, 4)));

/* Attributes of @loc: scalars, a string vector, a double vector (@cols 0) or matrix. */
int h5_attr_str(struct h5 *h, hid_t loc, const char *name, const char *s);
int h5_attr_strs(struct h5 *h, hid_t loc, const char *name, const char *const *v, size_t n);
int h5_attr_f64(struct h5 *h, hid_t loc, const char *name, double v);
int h5_attr_f64s(struct h5 *h, hid_t loc, const char *name, const double *v, size_t rows,
		 size_t cols);
int h5_attr_i64(struct h5 *h, hid_t loc, const char *name, int64_t v);
int h5_attr_u64(struct h5 *h, hid_t loc, const char *name, uint64_t v);
int h5_attr_i8(struct h5 *h, hid_t loc, const char *name, int8_t v);

/* h5_group - a new group in @loc, closed with h5_close_group.  Return: its id, or -1. */
hid_t h5_group(struct h5 *h, hid_t loc, const char *name);
int h5_close_group(struct h5 *h, hid_t g);

/* h5_text_dataset - @text as a scalar string dataset @name in @loc. */
int h5_text_dataset(struct h5 *h, hid_t loc, const char *name, const char *text);

/*
 * h5_column - column @c of @csv as dataset @data/NAME: chunked, shuffled,
 * deflated, with its unit and description (hal/runcols.h) and position;
 * @buf has room for csv->rows doubles.
 */
int h5_column(struct h5 *h, hid_t data, const struct runcsv *csv, size_t c, double *buf);

/* ---- config.yaml and the JSON files as groups (h5tree.c) ---- */

/* h5_config - /config: config.yaml's text @yaml as dataset "yaml", its tree @root's values. */
int h5_config(struct h5 *h, const char *yaml, const struct cfg_node *root);

/* h5_json_file - /@name: the JSON file's @text as dataset "json", @o's members. */
int h5_json_file(struct h5 *h, const char *name, const char *text, json_t *o);

#endif
