/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * runrec.h - the one reader of a run directory's record for the offline
 * tools (report, fit, sweep): run.csv read whole rows only, then checked
 * against summary.json's own count, so that a record cut short (a torn
 * line, lost rows, a run that never ended) is known as partial and said
 * so on every page and file made from it, never passed off as a whole run.
 */
#ifndef FLEXRIG_RUNREC_H
#define FLEXRIG_RUNREC_H

#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>

#include <jansson.h>

#include "hal/runcsv.h"

#define RUNREC_SUMMARY_MAX (1 << 20) /* bytes of a summary.json, at most (~3 KB usual) */

struct runrec {
	size_t rows;            /* whole rows read from run.csv */
	bool torn;              /* its last line was torn, and dropped */
	bool summary_ok;        /* summary.json was read */
	int64_t ticks;          /* summary.json's "ticks"; -1 unknown */
	int64_t rows_written;   /* its "rows_written"; -1 unknown */
	int64_t rows_lost;      /* its "rows_lost"; -1 unknown */
	char end_reason[192];   /* its "end_reason"; "" unknown */
	bool partial;           /* the record is not the whole run */
	char why[512];          /* partial: why, in a person's words */
};

/*
 * runrec_load - DIR/run.csv into @csv (runcsv_load: required) and
 * DIR/summary.json beside it, compared: the record is partial when its
 * last line was torn, when it holds fewer rows than summary.json says
 * were written, when rows were lost or summary.json is of another run,
 * and when summary.json is missing or unreadable (the run never ended,
 * or cannot be checked).  Both files are opened with openfile_fd: a FIFO
 * or a directory in their place is refused, not waited on.
 * Context: init.  Return: 0 (partial or not; @rec says), or runcsv_load's
 * -errno with @err set ("DIR/run.csv: ..."), or -ENOMEM when summary.json
 * could not be read for want of memory ("DIR/summary.json: out of
 * memory"); @csv then empty.
 */
int runrec_load(const char *dir, struct runcsv *csv, struct runrec *rec, char *err,
		size_t errlen);

/*
 * runrec_check_config - @rec made partial, naming both hashes, when
 * config.yaml's config hash (@yaml_hash, cfg_hash of it loaded) is not the
 * one run.csv @csv and summary.json were written with: the results would
 * use a config that did not run.  Context: init.
 */
void runrec_check_config(struct runrec *rec, const struct runcsv *csv, uint64_t yaml_hash);

/*
 * runrec_json - the "record" object of metrics.json and fit.json:
 * {"partial", "rows", "ticks", "rows_written", "torn", "why"}.
 * Context: init.  Return: a new reference, or NULL (out of memory).
 */
json_t *runrec_json(const struct runrec *rec);

/*
 * runrec_page - for a partial record, a warning paragraph (class "warn")
 * at the top of an HTML page; nothing for a whole one.  Context: init.
 */
void runrec_page(FILE *f, const struct runrec *rec);

/*
 * runrec_warn - for a partial record, "flexrig: warning: DIR: partial
 * record: WHY" on @f; nothing for a whole one.  Context: init.
 */
void runrec_warn(FILE *f, const char *dir, const struct runrec *rec);

#endif
