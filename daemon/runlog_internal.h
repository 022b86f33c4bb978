/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * runlog_internal.h - what the run log's files share (runlog.c, the
 * writer and its open and close; summary.c, summary.json).  Not for use
 * outside them.
 */
#ifndef FLEXRIG_RUNLOG_INTERNAL_H
#define FLEXRIG_RUNLOG_INTERNAL_H

#include <stddef.h>

#include "daemon/runlog.h"
#include "hal/runcsv.h"

/*
 * summary_write - summary.json in @w's directory: the metrics of @csv
 * (run.csv read back; empty if that failed: the metrics are then null),
 * the writer's counts and error, and the loop's figures @st (NULL: from
 * run.csv).  Context: init (runlog_close).
 * Return: 0, or -errno with @err set (-ENOMEM: nothing written).
 */
int summary_write(const struct runlog *w, const struct run_stats *st, const struct runcsv *csv,
		  char *err, size_t errlen);

#endif
