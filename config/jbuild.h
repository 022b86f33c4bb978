/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * jbuild.h - the one builder of the JSON files flexrig writes
 * (summary.json, metrics.json, fit.json): a jansson tree built without
 * checking each call, and knowing at the end whether all of it was
 * built, then its text, whole or not at all.
 *
 * A failed allocation is remembered, not checked at each call: a value
 * that could not be made (NULL) or a member or element that could not be
 * added marks the builder (jb_set, jb_push), and with jb_watch installed
 * so does every allocation of jansson's that failed on this thread since
 * jb_begin (jansson ignores some of its own, which would otherwise leave
 * a member out silently).  That count of lost output on this thread is
 * also what analysis/page.c counts a lost table row or figure in.
 */
#ifndef FLEXRIG_JBUILD_H
#define FLEXRIG_JBUILD_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include <jansson.h>

#include "config/jnum.h"

/* A JSON tree being built. */
struct jb {
	bool oom;	    /* a value, member or element was lost */
	unsigned long mark; /* jb_mark() at jb_begin */
};

/* jb_begin - a builder with nothing lost yet.  Context: init. */
void jb_begin(struct jb *b);

/* jb_failed - whether anything of the tree was lost since jb_begin.  Context: init. */
bool jb_failed(const struct jb *b);

/* jb_int - an integer value (NULL: out of memory).  Context: init. */
json_t *jb_int(int64_t v);

/* jb_set - @obj[@key] = @v, taking @v; NULL @obj or @v, or a failed set, marks @b. */
void jb_set(struct jb *b, json_t *obj, const char *key, json_t *v);

/*
 * jb_set_str - @obj[@key] = the string @s, as jb_set would; a @s that is
 * not UTF-8 (a user's path, say) is left out without marking @b, as
 * json_object_set_new(@obj, @key, json_string(@s)) leaves it out.
 */
void jb_set_str(struct jb *b, json_t *obj, const char *key, const char *s);

/* jb_push - @v appended to @arr, taking @v; NULL @arr or @v, or a failed append, marks @b. */
void jb_push(struct jb *b, json_t *arr, json_t *v);

/* jb_pair - [@x, @y] as jnum writes them.  Context: init. */
json_t *jb_pair(struct jb *b, double x, double y);

/* jb_vec - [@scale * @v[0], ..., @scale * @v[@n - 1]] as jnum writes them.  Context: init. */
json_t *jb_vec(struct jb *b, const double *v, int n, double scale);

/*
 * jb_text - @root indented by 2, reals to @precision digits, with a
 * final newline, into *@text / *@len (NUL-terminated; the caller frees
 * *@text).  Context: init.
 * Return: 0, or -ENOMEM with *@text NULL if any of the text was lost.
 */
int jb_text(const json_t *root, int precision, char **text, size_t *len);

/*
 * jb_watch - count every allocation of jansson's that fails (on the
 * thread that made it) as lost output.  Process-wide, installed once:
 * call it before other threads use jansson.  Context: init.
 */
void jb_watch(void);

/* jb_lost - count output lost on this thread (a table's row, a figure).  Context: any. */
void jb_lost(void);

/* jb_mark - this thread's count of lost output, for jb_lost_since.  Context: any. */
unsigned long jb_mark(void);

/* jb_lost_since - whether output was lost on this thread since @mark.  Context: any. */
bool jb_lost_since(unsigned long mark);

#endif
