/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * rowfmt.h - run.csv's rows and their numbers, written as printf writes
 * them (to the byte) but without printf's cost, which was most of the
 * writer thread's time: "%.9g" for doubles, decimal integers.
 */
#ifndef FLEXRIG_ROWFMT_H
#define FLEXRIG_ROWFMT_H

#include <stddef.h>
#include <stdint.h>

#include "daemon/record.h"

#define ROWFMT_MAX     32   /* room for any one number, with its NUL */
#define ROWFMT_ROW_MAX 1024 /* one formatted row; the longest is ~460 bytes */

/*
 * rowfmt_g9 - what snprintf(@s, ROWFMT_MAX, "%.9g", @v) writes.
 * Context: any but the RT thread (what it does not cover goes to snprintf).
 * Return: its length.
 */
int rowfmt_g9(char *s, double v);

/* rowfmt_u64, rowfmt_i64 - "%" PRIu64, "%" PRId64.  Context: any.  Return: the length. */
int rowfmt_u64(char *s, uint64_t v);
int rowfmt_i64(char *s, int64_t v);

/*
 * rowfmt_row - one row of @r, with its newline, into @p: the columns of
 * run.csv's columns (hal/runcols.c), as "%" PRIu64 ",%s,%s,%s,%" PRId64 ",...,%.9g\n" would
 * write them (volts as the shortest %g that reads back exactly, so that
 * a replay sees bit-identical inputs; t_s with nine decimals).
 * Context: the writer thread (any but the RT thread).
 * Return: its length, or -1 if it did not fit @room.
 */
int rowfmt_row(char *p, size_t room, const struct tick_record *r);

#endif
