/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * tables.h - the report's tables: one run's characterisation (rig beside
 * model), and the paper's Tables 2, 3 and 4 (and §4's steady states)
 * beside flexrig's, for one run or a sweep, with the differences in per
 * cent.  Shared by `flexrig report` and `flexrig sweep`.
 */
#ifndef FLEXRIG_TABLES_H
#define FLEXRIG_TABLES_H

#include "analysis/page.h"
#include "analysis/paper.h"
#include "analysis/runmetrics.h"

/* One row group: a run, the value it was run at, the paper case it reproduces (or NULL). */
struct tables_entry {
	char label[TABLE_CELL_MAX]; /* the swept value as printed, or "" for a single run */
	const struct runmetrics *m;
	const struct paper_case *paper;
};

/* The run's own table: per link, rig and model side by side.  Context: init. */
void tables_characterisation(struct table *t, const struct runmetrics *m, const char *rig_label);

/*
 * The paper comparisons.  @value_head names the first column ("payload
 * (kg)"; NULL for a single run: no such column).  The paper's columns are
 * left out when no entry has a paper case.  Context: init.
 */
void tables_steady(struct table *t, const struct tables_entry *e, int n, const char *value_head);
void tables_table2(struct table *t, const struct tables_entry *e, int n, const char *value_head);
void tables_table3(struct table *t, const struct tables_entry *e, int n, const char *value_head);
void tables_table4(struct table *t, const struct tables_entry *e, int n, const char *value_head);

#endif
