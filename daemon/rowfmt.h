/*
 * rowfmt.h - the numbers of run.csv's rows, written as printf writes them
 * (to the byte) but without printf's cost, which was most of the writer
 * thread's time: "%.9g" for doubles, decimal integers.
 */
#ifndef FLEXRIG_ROWFMT_H
#define FLEXRIG_ROWFMT_H

#include <stdint.h>

#define ROWFMT_MAX 32 /* room for any one number, with its NUL */

/*
 * rowfmt_g9 - what snprintf(@s, ROWFMT_MAX, "%.9g", @v) writes.
 * Context: any but the RT thread (what it does not cover goes to snprintf).
 * Return: its length.
 */
int rowfmt_g9(char *s, double v);

/* rowfmt_u64, rowfmt_i64 - "%" PRIu64, "%" PRId64.  Context: any.  Return: the length. */
int rowfmt_u64(char *s, uint64_t v);
int rowfmt_i64(char *s, int64_t v);

#endif
