/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * jbuild.c - building a JSON tree with jansson and dumping its text,
 * knowing whether any of it was lost to a failed allocation (see jbuild.h).
 */
#include <errno.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#include "config/jbuild.h"

/* ---------------------------------------------------------------------- */
/* Lost output                                                            */
/* ---------------------------------------------------------------------- */

/*
 * Output this thread has lost to a failed allocation.  Per thread and not
 * in a context struct because one of its sources, jansson's allocator, is
 * process-wide and takes no context.
 */
static _Thread_local unsigned long lost;

void jb_lost(void)
{
	lost++;
}

unsigned long jb_mark(void)
{
	return lost;
}

bool jb_lost_since(unsigned long mark)
{
	return lost != mark;
}

/* jansson's malloc: a NULL it returns can end as a member silently left out */
static void *json_alloc(size_t n)
{
	void *p = malloc(n);

	if (!p)
		jb_lost();
	return p;
}

static void json_watch(void)
{
	json_set_alloc_funcs(json_alloc, free);
}

void jb_watch(void)
{
	static pthread_once_t once = PTHREAD_ONCE_INIT;

	pthread_once(&once, json_watch);
}

/* ---------------------------------------------------------------------- */
/* Building                                                               */
/* ---------------------------------------------------------------------- */

void jb_begin(struct jb *b)
{
	b->oom = false;
	b->mark = jb_mark();
}

bool jb_failed(const struct jb *b)
{
	return b->oom || jb_lost_since(b->mark);
}

json_t *jb_int(int64_t v)
{
	return json_integer((json_int_t)v);
}

void jb_set(struct jb *b, json_t *obj, const char *key, json_t *v)
{
	/* jansson drops @v if @obj is NULL */
	if (!v || json_object_set_new(obj, key, v))
		b->oom = true;
}

/* How many bytes follow @c in a UTF-8 sequence; -1 if none may start with it. */
static int utf8_tail(unsigned c)
{
	if (c < 0x80)
		return 0;
	if (c < 0xc2) /* a continuation byte, or an overlong two-byte form */
		return -1;
	if (c < 0xe0)
		return 1;
	if (c < 0xf0)
		return 2;
	if (c < 0xf5)
		return 3;
	return -1; /* past U+10FFFF */
}

/* Whether @s is UTF-8 as json_string checks it: no overlong form, surrogate or code past U+10FFFF.
 */
static bool utf8(const char *s)
{
	const unsigned char *p = (const unsigned char *)s;

	while (*p) {
		unsigned c = *p++;
		int n = utf8_tail(c);

		if (n < 0)
			return false;
		c &= 0x3fu >> n; /* the lead byte's value bits */
		for (int i = 0; i < n; i++, p++) {
			if ((*p & 0xc0) != 0x80)
				return false;
			c = c << 6 | (*p & 0x3f);
		}
		if ((n == 2 && (c < 0x800 || (c >= 0xd800 && c <= 0xdfff))) ||
		    (n == 3 && (c < 0x10000 || c > 0x10ffff)))
			return false;
	}
	return true;
}

void jb_set_str(struct jb *b, json_t *obj, const char *key, const char *s)
{
	json_t *v = json_string(s);

	if (!v && s && !utf8(s))
		return;
	jb_set(b, obj, key, v);
}

void jb_push(struct jb *b, json_t *arr, json_t *v)
{
	if (!v || json_array_append_new(arr, v))
		b->oom = true;
}

json_t *jb_pair(struct jb *b, double x, double y)
{
	json_t *a = json_array();

	jb_push(b, a, jnum(x));
	jb_push(b, a, jnum(y));
	return a;
}

json_t *jb_vec(struct jb *b, const double *v, int n, double scale)
{
	json_t *a = json_array();

	for (int i = 0; i < n; i++)
		jb_push(b, a, jnum(scale * v[i]));
	return a;
}

/* ---------------------------------------------------------------------- */
/* Text                                                                   */
/* ---------------------------------------------------------------------- */

/* json_dump_callback's sink: our own buffer, so that a failed append is known */
struct dumpbuf {
	char *p;
	size_t len, cap;
	bool oom;
};

static int dump_cb(const char *buf, size_t size, void *data)
{
	struct dumpbuf *d = data;

	if (d->oom)
		return -1;
	if (d->len + size + 2 > d->cap) {
		size_t c = d->cap ? d->cap : 8192;
		char *q;

		while (c < d->len + size + 2)
			c *= 2;
		q = realloc(d->p, c);
		if (!q) {
			d->oom = true;
			return -1;
		}
		d->p = q;
		d->cap = c;
	}
	memcpy(d->p + d->len, buf, size);
	d->len += size;
	return 0;
}

int jb_text(const json_t *root, int precision, char **text, size_t *len)
{
	struct dumpbuf d = {0};
	unsigned long mark = jb_mark();

	*text = NULL;
	*len = 0;
	/*
	 * Not json_dumps: jansson ignores a failed append of an object key,
	 * so under memory pressure json_dumps can return invalid JSON (a key
	 * missing its name, found by tests/fault/fault-init.sh).  Our sink
	 * remembers any failure.
	 */
	if (!root ||
	    json_dump_callback(root, dump_cb, &d, JSON_INDENT(2) | JSON_REAL_PRECISION(precision)))
		d.oom = true;
	if (d.oom || !d.p || jb_lost_since(mark)) {
		free(d.p);
		return -ENOMEM;
	}
	/* a trailing newline for cat and diff (dump_cb kept room for it) */
	d.p[d.len] = '\n';
	d.p[d.len + 1] = '\0';
	*text = d.p;
	*len = d.len + 1;
	return 0;
}
