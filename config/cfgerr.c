/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * cfgerr.c - the loader's error reports: where each value came from (a
 * place in the file or a --set), and the one formatter of its messages,
 * "FILE:LINE:COL: KEY: message" or "--set KEY=VALUE: message", for
 * unknown keys and syntax errors too.
 */
#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <yaml.h>

#include "config/errmsg.h"
#include "config/internal.h"

/* ---------------------------------------------------------------------- */
/* Load context and error reports                                         */
/* ---------------------------------------------------------------------- */

/* A struct ctx with room for every key's origins (the table is in keys.c). */
static size_t ctx_size(void)
{
	return sizeof(struct ctx) + (size_t)cfg_n_keys * sizeof(((struct ctx *)0)->org[0]);
}

static void ctx_init(struct ctx *x, struct cfg *c, const char *file, char *err, size_t errlen)
{
	memset(x, 0, ctx_size());
	x->c = c;
	x->file = file && *file ? file : "config";
	x->err = err;
	x->errlen = errlen;
	x->root.over = -1;
	x->root.key = -1;
	for (int k = 0; k < cfg_n_keys; k++)
		for (int i = 0; i < CFG_JOINTS; i++)
			x->org[k][i] = (struct origin){.over = -1, .key = k, .idx = i};
	if (errlen)
		err[0] = '\0';
}

struct ctx *cfg_ctx_new(struct cfg *c, const char *file, char *err, size_t errlen)
{
	struct ctx *x = malloc(ctx_size());

	if (!x) {
		errmsg(err, errlen, "%s: out of memory", file);
		return NULL;
	}
	ctx_init(x, c, file, err, errlen);
	return x;
}

/*
 * The one place messages are formatted: "FILE:LINE:COL: PATH: msg",
 * "--set KEY=VALUE: [PATH: ]msg" or, with no place, "FILE: PATH: msg".
 * @path NULL is allowed for --set errors about the override's own key.
 */
__attribute__((format(printf, 4, 0))) static int
vreport(struct ctx *x, const struct origin *o, const char *path, const char *fmt, va_list ap)
{
	size_t n;

	if (!x->errlen)
		return -EINVAL;
	if (o && o->over >= 0)
		errmsg(x->err, x->errlen, "--set %s=%s: ", x->over[o->over].key,
		       x->over[o->over].value);
	else if (o && o->line > 0)
		errmsg(x->err, x->errlen, "%s:%d:%d: ", x->file, o->line, o->col);
	else
		errmsg(x->err, x->errlen, "%s: ", x->file);
	/* each part after the last; a part cut short leaves no room for the next */
	n = strlen(x->err);
	if (path)
		errmsg(x->err + n, x->errlen - n, "%s: ", path);
	n = strlen(x->err);
	verrmsg(x->err + n, x->errlen - n, fmt, ap);
	return -EINVAL;
}

__attribute__((format(printf, 4, 5))) int cfg_report(struct ctx *x, const struct origin *o,
						     const char *path, const char *fmt, ...)
{
	va_list ap;
	int ret;

	va_start(ap, fmt);
	ret = vreport(x, o, path, fmt, ap);
	va_end(ap);
	return ret;
}

/* Report "out of memory" as cfg_report() does.  Return: -ENOMEM, not a config error. */
int cfg_report_oom(struct ctx *x, const struct origin *o, const char *path)
{
	cfg_report(x, o, path, "out of memory");
	return -ENOMEM;
}

/* The origin of key instance (@k, @idx), or of its closest present ancestor. */
static const struct origin *locate(const struct ctx *x, int k, int idx)
{
	while (k >= 0) {
		int pidx;

		if (x->org[k][idx].seen)
			return &x->org[k][idx];
		k = cfg_parent_key(k, idx, &pidx);
		idx = pidx;
	}
	return x->root.seen ? &x->root : NULL;
}

/*
 * Report about key instance (@k, @idx) plus @sub (e.g. "[1]"), at @o or, if
 * NULL, where the key (or its closest ancestor) came from.  A --set about
 * its own key does not repeat the key.
 */
__attribute__((format(printf, 6, 7))) int cfg_report_key(struct ctx *x, const struct origin *o,
							 int k, int idx, const char *sub,
							 const char *fmt, ...)
{
	char path[KEYPATH_MAX];
	bool own;
	va_list ap;
	int ret;

	if (!o)
		o = locate(x, k, idx);
	cfg_inst_path(&cfg_keys[k], idx, path, sizeof(path));
	if (sub)
		strncat(path, sub, sizeof(path) - strlen(path) - 1);
	own = o && o->over >= 0 && o->key == k && o->idx == idx && !sub;
	va_start(ap, fmt);
	ret = vreport(x, o, own ? NULL : path, fmt, ap);
	va_end(ap);
	return ret;
}

/* Mark (@k, @idx) and every absent ancestor as present, from @o. */
void cfg_mark_present(struct ctx *x, int k, int idx, const struct origin *o)
{
	x->org[k][idx] = *o;
	x->org[k][idx].key = k;
	x->org[k][idx].idx = idx;
	for (;;) {
		int pidx;

		k = cfg_parent_key(k, idx, &pidx);
		idx = pidx;
		if (k < 0)
			break;
		if (!x->org[k][idx].seen) {
			x->org[k][idx] = *o;
			x->org[k][idx].key = k;
			x->org[k][idx].idx = idx;
		}
	}
	if (!x->root.seen)
		x->root = *o;
}

/*
 * Report the unknown key @name at @ko: in mapping @here, at instance path
 * @child, with the nearest key of @prefix's children if one is near.
 */
int cfg_unknown_key(struct ctx *x, const struct origin *ko, const char *prefix, const char *here,
		    const char *child, const char *name)
{
	const char *near = cfg_suggest_key(prefix, name);
	bool odd = !*name || name[strspn(name, "abcdefghijklmnopqrstuvwxyz"
					       "ABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-")];

	/* a name with spaces or punctuation would garble "KEY: " */
	if (odd && near)
		return cfg_report(x, ko, here, "unknown key '%.60s' (did you mean %s?)", name,
				  near);
	if (odd)
		return cfg_report(x, ko, here, "unknown key '%.60s'", name);
	if (near)
		return cfg_report(x, ko, child, "unknown key (did you mean %s?)", near);
	return cfg_report(x, ko, child, "unknown key");
}

/* ---------------------------------------------------------------------- */
/* Syntax errors                                                          */
/* ---------------------------------------------------------------------- */

/*
 * The dotted path at which @file stops parsing, found by replaying it
 * through the event API: "rig.links[1]", or "(root)".
 */
static void syntax_path(const struct ctx *x, char *out, size_t len)
{
	struct frame {
		bool map, in_value;
		int idx;
		char key[64];
	} st[32];
	int depth = 0;
	yaml_parser_t p;
	yaml_event_t ev;
	size_t n = 0;

	snprintf(out, len, "(root)");
	if (!yaml_parser_initialize(&p))
		return;
	yaml_parser_set_input_string(&p, x->text, x->text_len);
	for (;;) {
		yaml_event_type_t t;

		if (!yaml_parser_parse(&p, &ev))
			break;
		t = ev.type;
		if (t == YAML_SCALAR_EVENT || t == YAML_ALIAS_EVENT ||
		    t == YAML_MAPPING_END_EVENT || t == YAML_SEQUENCE_END_EVENT ||
		    t == YAML_MAPPING_START_EVENT || t == YAML_SEQUENCE_START_EVENT) {
			bool start =
			    t == YAML_MAPPING_START_EVENT || t == YAML_SEQUENCE_START_EVENT;
			bool end = t == YAML_MAPPING_END_EVENT || t == YAML_SEQUENCE_END_EVENT;

			if (end && depth > 0)
				depth--;
			if (!start && depth > 0) {
				/* a node completed inside the frame on top */
				struct frame *fr = &st[depth - 1];

				if (!fr->map) {
					fr->idx++;
				} else if (!fr->in_value) {
					fr->in_value = true;
					snprintf(fr->key, sizeof(fr->key), "%s",
						 t == YAML_SCALAR_EVENT
						     ? (const char *)ev.data.scalar.value
						     : "?");
				} else {
					fr->in_value = false;
				}
			}
			if (start && depth < (int)ARRAY_SIZE(st)) {
				st[depth] = (struct frame){.map = t == YAML_MAPPING_START_EVENT};
				depth++;
			}
		}
		yaml_event_delete(&ev);
		if (t == YAML_STREAM_END_EVENT)
			break;
	}
	out[0] = '\0';
	for (int d = 0; d < depth && n < len; d++) {
		int w = 0;

		if (st[d].map && st[d].in_value)
			w = snprintf(out + n, len - n, "%s%s", n ? "." : "", st[d].key);
		else if (!st[d].map)
			w = snprintf(out + n, len - n, "[%d]", st[d].idx);
		n += w > 0 ? (size_t)w : 0;
		if (!st[d].map || st[d].in_value)
			continue;
		break; /* between keys of this mapping: deeper frames are stale */
	}
	if (!out[0] || out[0] == '[') {
		char tail[KEYPATH_MAX];

		snprintf(tail, sizeof(tail), "%s", out);
		snprintf(out, len, "(root)%.*s", (int)(len > 7 ? len - 7 : 0), tail);
	}
	yaml_parser_delete(&p);
}

/* Line and column (1-based) of byte @offset of the file. */
static void offset_mark(const struct ctx *x, size_t offset, int *line, int *col)
{
	*line = 1;
	*col = 1;
	for (size_t i = 0; i < offset && i < x->text_len; i++) {
		if (x->text[i] == '\n') {
			(*line)++;
			*col = 1;
		} else {
			(*col)++;
		}
	}
}

int cfg_report_syntax(struct ctx *x, yaml_parser_t *p)
{
	struct origin o = {.seen = true, .over = -1};
	char path[KEYPATH_MAX];

	int read_errno = errno;

	/* libyaml's loader fails some allocations without setting an error */
	if (p->error == YAML_MEMORY_ERROR || p->error == YAML_NO_ERROR) {
		cfg_report(x, NULL, "(root)", "out of memory while parsing");
		return -ENOMEM;
	}
	/* its reader says "input error" when the read itself failed */
	if (p->error == YAML_READER_ERROR && p->problem && !strcmp(p->problem, "input error")) {
		cfg_report(x, NULL, "(root)", "cannot read: %s",
			   strerror(read_errno ? read_errno : EIO));
		return read_errno ? -read_errno : -EIO;
	}
	syntax_path(x, path, sizeof(path));
	if (p->error == YAML_READER_ERROR) {
		offset_mark(x, p->problem_offset, &o.line, &o.col);
		return cfg_report(x, &o, path, "syntax error: %s",
				  p->problem ? p->problem : "bad input");
	}
	o.line = (int)p->problem_mark.line + 1;
	o.col = (int)p->problem_mark.column + 1;
	if (p->context)
		return cfg_report(x, &o, path, "syntax error: %s (%s at %d:%d)",
				  p->problem ? p->problem : "?", p->context,
				  (int)p->context_mark.line + 1, (int)p->context_mark.column + 1);
	return cfg_report(x, &o, path, "syntax error: %s", p->problem ? p->problem : "?");
}
