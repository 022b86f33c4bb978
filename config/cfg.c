/*
 * cfg.c - the experiment file loader: defaults -> YAML (libyaml document
 * API) -> `--set` overrides -> validation (check.c) -> a struct the caller
 * keeps const.  Every value is looked up in the key table (keys.c) and its
 * origin kept, so that errors read FILE:LINE:COL: KEY: message, or name the
 * --set.  No I/O after cfg_load returns.
 */
#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <yaml.h>

#include "config/internal.h"
#include "config/openfile.h"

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
		snprintf(err, errlen, "%s: out of memory", file);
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
	size_t n = 0;
	int w;

	if (!x->errlen)
		return -EINVAL;
	if (o && o->over >= 0)
		w = snprintf(x->err, x->errlen, "--set %s=%s: ", x->over[o->over].key,
			     x->over[o->over].value);
	else if (o && o->line > 0)
		w = snprintf(x->err, x->errlen, "%s:%d:%d: ", x->file, o->line, o->col);
	else
		w = snprintf(x->err, x->errlen, "%s: ", x->file);
	n = w > 0 ? (size_t)w : 0;
	if (path && n < x->errlen) {
		w = snprintf(x->err + n, x->errlen - n, "%s: ", path);
		n += w > 0 ? (size_t)w : 0;
	}
	if (n < x->errlen)
		vsnprintf(x->err + n, x->errlen - n, fmt, ap);
	return -EINVAL;
}

__attribute__((format(printf, 4, 5))) static int report(struct ctx *x, const struct origin *o,
							const char *path, const char *fmt, ...)
{
	va_list ap;
	int ret;

	va_start(ap, fmt);
	ret = vreport(x, o, path, fmt, ap);
	va_end(ap);
	return ret;
}

/* Report "out of memory" as report() does.  Return: -ENOMEM, not a config error. */
static int report_oom(struct ctx *x, const struct origin *o, const char *path)
{
	report(x, o, path, "out of memory");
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
static void mark_present(struct ctx *x, int k, int idx, const struct origin *o)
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

/* ---------------------------------------------------------------------- */
/* Scalars                                                                */
/* ---------------------------------------------------------------------- */

/* strtod over the whole string.  Return: 0, -EINVAL (not a number), -ERANGE. */
static int parse_double(const char *s, double *v)
{
	char *end;

	if (!*s || strchr(" \t\n\r\f\v", *s))
		return -EINVAL;
	if (strpbrk(s, "xX")) /* strtod reads hex (0x10, 0x1p4): a config's numbers are decimal */
		return -EINVAL;
	errno = 0;
	*v = strtod(s, &end);
	if (*end)
		return -EINVAL;
	if (errno == ERANGE)
		return -ERANGE;
	return 0;
}

static const char *got(const char *s, bool plain, char *buf, size_t len)
{
	if (!*s && plain)
		snprintf(buf, len, "an empty value");
	else
		snprintf(buf, len, "%s'%.40s%s'", plain ? "" : "the quoted string ", s,
			 strlen(s) > 40 ? "..." : "");
	return buf;
}

/* One number for key @k at instance @idx (element @sub for K_PAIR), range-checked. */
static int apply_number(struct ctx *x, int k, int idx, const char *sub, const char *s, bool plain,
			const struct origin *o, double *dst)
{
	const struct key *kk = &cfg_keys[k];
	char g[64], msg[160];
	double v;
	int ret = plain ? parse_double(s, &v) : -EINVAL;

	if (ret == -ERANGE)
		return cfg_report_key(x, o, k, idx, sub,
				      "number out of the range of a double: '%.40s'", s);
	if (ret)
		return cfg_report_key(x, o, k, idx, sub, "expected a number, got %s",
				      got(s, plain, g, sizeof(g)));
	if (!isfinite(v))
		return cfg_report_key(x, o, k, idx, sub, "must be a finite number, got '%.40s'", s);
	if (!cfg_in_range(kk, v)) {
		cfg_range_msg(kk, &v, NULL, msg, sizeof(msg));
		return cfg_report_key(x, o, k, idx, sub, "%s", msg);
	}
	*dst = v;
	return 0;
}

/* A scalar for key @k, instance @idx, from the file or a --set. */
static int apply_scalar(struct ctx *x, int k, int idx, const char *s, bool plain,
			const struct origin *o)
{
	const struct key *kk = &cfg_keys[k];
	void *dst = field(x->c, kk, idx);
	char g[64], r[96], msg[160];

	switch (kk->type) {
	case K_NUM:
		return apply_number(x, k, idx, NULL, s, plain, o, dst);
	case K_INT: {
		char *end = NULL;
		long v = 0;
		double dv;

		if (plain && *s && !strchr(" \t\n\r\f\v", *s)) {
			errno = 0;
			v = strtol(s, &end, 10);
		}
		if (!end || *end)
			return cfg_report_key(x, o, k, idx, NULL, "expected an integer, got %s",
					      got(s, plain, g, sizeof(g)));
		dv = (double)v;
		if (errno == ERANGE || !cfg_in_range(kk, dv)) {
			cfg_range_msg(kk, errno == ERANGE ? NULL : &dv, s, msg, sizeof(msg));
			return cfg_report_key(x, o, k, idx, NULL, "%s", msg);
		}
		*(int *)dst = (int)v;
		return 0;
	}
	case K_U64: {
		char *end;
		unsigned long long v;

		if (!plain || !*s || *s < '0' || *s > '9')
			return cfg_report_key(x, o, k, idx, NULL,
					      "expected a non-negative integer, got %s",
					      got(s, plain, g, sizeof(g)));
		errno = 0;
		v = strtoull(s, &end, 10);
		if (*end)
			return cfg_report_key(x, o, k, idx, NULL,
					      "expected a non-negative integer, got %s",
					      got(s, plain, g, sizeof(g)));
		if (errno == ERANGE)
			return cfg_report_key(x, o, k, idx, NULL,
					      "must be at most %" PRIu64 ", got %s", UINT64_MAX, s);
		*(uint64_t *)dst = (uint64_t)v;
		return 0;
	}
	case K_ENUM:
		for (int i = 0; kk->names[i]; i++) {
			if (!strcmp(s, kk->names[i])) {
				*(int *)dst = i;
				return 0;
			}
		}
		{
			const char *near = cfg_suggest_name(kk->names, s);

			if (near)
				return cfg_report_key(
				    x, o, k, idx, NULL,
				    "expected one of %s, got %s (did you mean %s?)",
				    cfg_range_str(kk, NULL, r, sizeof(r)),
				    got(s, plain, g, sizeof(g)), near);
			return cfg_report_key(x, o, k, idx, NULL, "expected one of %s, got %s",
					      cfg_range_str(kk, NULL, r, sizeof(r)),
					      got(s, plain, g, sizeof(g)));
		}
	case K_STR:
	case K_PATH: {
		size_t n = strlen(s);
		const char *base = o->over >= 0 ? x->cwd : x->dir;

		if ((kk->flags & KF_NONEMPTY) && !n)
			return cfg_report_key(x, o, k, idx, NULL, "must not be empty");
		/* whole buffer: equal configs are equal bytes (memcmp) */
		memset(dst, 0, kk->size);
		/* an empty path stays empty: "none given" */
		if (kk->type == K_PATH && n && s[0] != '/' && base[0]) {
			if (strlen(base) + 1 + n >= kk->size)
				return cfg_report_key(x, o, k, idx, NULL,
						      "path too long (at most %zu characters)",
						      kk->size - 1);
			snprintf(dst, kk->size, "%s/%s", base, s);
			return 0;
		}
		if (n >= kk->size)
			return cfg_report_key(x, o, k, idx, NULL,
					      "too long (at most %zu characters)", kk->size - 1);
		memcpy(dst, s, n + 1);
		return 0;
	}
	default:
		return cfg_report_key(x, o, k, idx, NULL, "internal error: not a scalar key");
	}
}

/* ---------------------------------------------------------------------- */
/* YAML nodes                                                             */
/* ---------------------------------------------------------------------- */

static const char *node_desc(const yaml_node_t *n, char *buf, size_t len)
{
	switch (n->type) {
	case YAML_SCALAR_NODE:
		return got((const char *)n->data.scalar.value,
			   n->data.scalar.style == YAML_PLAIN_SCALAR_STYLE, buf, len);
	case YAML_SEQUENCE_NODE:
		return "a sequence";
	case YAML_MAPPING_NODE:
		return "a mapping";
	default:
		return "nothing";
	}
}

static bool scalar_plain(const yaml_node_t *n)
{
	return n->data.scalar.style == YAML_PLAIN_SCALAR_STYLE;
}

static yaml_node_t *seq_item(struct ctx *x, yaml_node_t *seq, int i)
{
	return yaml_document_get_node(x->doc, seq->data.sequence.items.start[i]);
}

static int seq_len(const yaml_node_t *seq)
{
	return (int)(seq->data.sequence.items.top - seq->data.sequence.items.start);
}

static int apply_points(struct ctx *x, int k, int idx, yaml_node_t *n, const struct origin *o)
{
	struct cfg_profile *p = &x->c->profile[idx];
	char g[64], sub[16], msg[160];
	int count, bad;

	if (n->type != YAML_SEQUENCE_NODE)
		return cfg_report_key(x, o, k, idx, NULL,
				      "expected a sequence of [t_s, V] points, got %s",
				      node_desc(n, g, sizeof(g)));
	count = seq_len(n);
	if (count < 2 || count > CFG_SEGMENTS_MAX)
		return cfg_report_key(x, o, k, idx, NULL, "expected 2..%d points [t_s, V], got %d",
				      CFG_SEGMENTS_MAX, count);
	for (int i = 0; i < count; i++) {
		yaml_node_t *pt = seq_item(x, n, i);
		struct origin po = o->over >= 0 ? *o : mark_origin(pt->start_mark, k, idx);
		double tv[2];

		snprintf(sub, sizeof(sub), "[%d]", i);
		if (pt->type != YAML_SEQUENCE_NODE)
			return cfg_report_key(x, &po, k, idx, sub,
					      "expected a point [t_s, V], got %s",
					      node_desc(pt, g, sizeof(g)));
		if (seq_len(pt) != 2)
			return cfg_report_key(x, &po, k, idx, sub,
					      "expected a point [t_s, V], got %d entries",
					      seq_len(pt));
		for (int j = 0; j < 2; j++) {
			yaml_node_t *e = seq_item(x, pt, j);
			struct origin eo = o->over >= 0 ? *o : mark_origin(e->start_mark, k, idx);

			if (e->type != YAML_SCALAR_NODE)
				return cfg_report_key(x, &eo, k, idx, sub,
						      "expected a number, got %s",
						      node_desc(e, g, sizeof(g)));
			if (!scalar_plain(e) ||
			    parse_double((const char *)e->data.scalar.value, &tv[j]))
				return cfg_report_key(x, &eo, k, idx, sub,
						      "expected a number, got %s",
						      node_desc(e, g, sizeof(g)));
			if (!isfinite(tv[j]))
				return cfg_report_key(x, &eo, k, idx, sub,
						      "must be a finite number, got '%s'",
						      (const char *)e->data.scalar.value);
		}
		p->points[i].t_s = tv[0];
		p->points[i].volts = tv[1];
		if (o->over < 0)
			x->pt[idx][i] = pt->start_mark;
	}
	p->n_points = count;
	bad = cfg_points_problem(&cfg_keys[k], p, msg, sizeof(msg));
	if (bad >= 0) {
		yaml_node_t *pt = seq_item(x, n, bad);
		struct origin po = o->over >= 0 ? *o : mark_origin(pt->start_mark, k, idx);

		snprintf(sub, sizeof(sub), "[%d]", bad);
		return cfg_report_key(x, &po, k, idx, sub, "%s", msg);
	}
	return 0;
}

static int apply_pair(struct ctx *x, int k, yaml_node_t *n, const struct origin *o)
{
	double *dst = field(x->c, &cfg_keys[k], 0);
	char g[64], sub[16];
	int ret;

	if (n->type == YAML_SCALAR_NODE && (cfg_keys[k].flags & KF_BOTH)) {
		/* one number for both: checked once, as joint 1's */
		ret = apply_number(x, k, 0, NULL, (const char *)n->data.scalar.value,
				   scalar_plain(n), o, &dst[0]);
		if (!ret)
			dst[1] = dst[0];
		return ret;
	}
	if (n->type != YAML_SEQUENCE_NODE)
		return cfg_report_key(
		    x, o, k, 0, NULL,
		    (cfg_keys[k].flags & KF_BOTH)
			? "expected a number or [joint 1, joint 2], a sequence of 2 numbers, got %s"
			: "expected [joint 1, joint 2], a sequence of 2 numbers, got %s",
		    node_desc(n, g, sizeof(g)));
	if (seq_len(n) != CFG_JOINTS)
		return cfg_report_key(
		    x, o, k, 0, NULL,
		    "expected [joint 1, joint 2], a sequence of 2 numbers, got %d "
		    "entries",
		    seq_len(n));
	for (int j = 0; j < CFG_JOINTS; j++) {
		yaml_node_t *e = seq_item(x, n, j);
		struct origin eo = o->over >= 0 ? *o : mark_origin(e->start_mark, k, 0);

		snprintf(sub, sizeof(sub), "[%d]", j);
		if (e->type != YAML_SCALAR_NODE)
			return cfg_report_key(x, &eo, k, 0, sub, "expected a number, got %s",
					      node_desc(e, g, sizeof(g)));
		ret = apply_number(x, k, 0, sub, (const char *)e->data.scalar.value,
				   scalar_plain(e), &eo, &dst[j]);
		if (ret)
			return ret;
	}
	return 0;
}

/* The value node @n of leaf key @k, instance @idx; @o is where it came from. */
static int apply_node(struct ctx *x, int k, int idx, yaml_node_t *n, const struct origin *o)
{
	const struct key *kk = &cfg_keys[k];
	char g[64];
	int ret;

	if (kk->type == K_PAIR)
		ret = apply_pair(x, k, n, o);
	else if (kk->type == K_POINTS)
		ret = apply_points(x, k, idx, n, o);
	else if (n->type != YAML_SCALAR_NODE)
		ret = cfg_report_key(x, o, k, idx, NULL, "expected %s, got %s",
				     kk->type == K_NUM	  ? "a number"
				     : kk->type == K_INT  ? "an integer"
				     : kk->type == K_U64  ? "a non-negative integer"
				     : kk->type == K_ENUM ? "a name"
							  : "a string",
				     node_desc(n, g, sizeof(g)));
	else if (strlen((const char *)n->data.scalar.value) != n->data.scalar.length)
		/* "a\0b": C strings would keep "a" and drop the rest unseen */
		ret = cfg_report_key(x, o, k, idx, NULL, "contains a NUL character (\\0)");
	else
		ret =
		    apply_scalar(x, k, idx, (const char *)n->data.scalar.value, scalar_plain(n), o);
	if (!ret)
		mark_present(x, k, idx, o);
	return ret;
}

/*
 * The key @name of a mapping whose keys are @prefix's children (@root:
 * the document's): its index in the table, or -1 if the schema has no
 * such key.  A name with '.' or '[' is never a key, though it may spell
 * one's path.
 */
/* The table path whose children group key @gk's mapping holds ("" for -1). */
static void group_prefix(int gk, char *prefix, size_t len)
{
	if (gk < 0)
		prefix[0] = '\0';
	else
		snprintf(prefix, len, "%s%s", cfg_keys[gk].path,
			 cfg_keys[gk].type == K_SEQ ? "[]" : "");
}

static int key_lookup(const char *prefix, bool root, const char *name)
{
	char pattern[KEYPATH_MAX];

	if (strchr(name, '.') || strchr(name, '['))
		return -1;
	snprintf(pattern, sizeof(pattern), "%s%s%s", prefix, root ? "" : ".", name);
	return cfg_key_find(pattern);
}

/*
 * Report the unknown key @name at @ko: in mapping @here, at instance path
 * @child, with the nearest key of @prefix's children if one is near.
 */
static int unknown_key(struct ctx *x, const struct origin *ko, const char *prefix,
		       const char *here, const char *child, const char *name)
{
	const char *near = cfg_suggest_key(prefix, name);
	bool odd = !*name || name[strspn(name, "abcdefghijklmnopqrstuvwxyz"
					       "ABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-")];

	/* a name with spaces or punctuation would garble "KEY: " */
	if (odd && near)
		return report(x, ko, here, "unknown key '%.60s' (did you mean %s?)", name, near);
	if (odd)
		return report(x, ko, here, "unknown key '%.60s'", name);
	if (near)
		return report(x, ko, child, "unknown key (did you mean %s?)", near);
	return report(x, ko, child, "unknown key");
}

static int walk_map(struct ctx *x, yaml_node_t *map, int gk, int idx, const char *ipath);

static int walk_seq(struct ctx *x, yaml_node_t *seq, int k, const char *ipath)
{
	char g[64], child[KEYPATH_MAX];
	struct origin o = mark_origin(seq->start_mark, k, 0);
	int n;

	if (seq->type != YAML_SEQUENCE_NODE)
		return report(x, &o, ipath,
			      "expected a sequence of %d mappings (joint 1 first), got %s",
			      CFG_JOINTS, node_desc(seq, g, sizeof(g)));
	n = seq_len(seq);
	if (n != CFG_JOINTS) {
		if (n > CFG_JOINTS)
			o = mark_origin(seq_item(x, seq, CFG_JOINTS)->start_mark, k, 0);
		return report(x, &o, ipath, "expected exactly %d entries (joint 1 first), got %d",
			      CFG_JOINTS, n);
	}
	for (int i = 0; i < n; i++) {
		int ret;

		if (snprintf(child, sizeof(child), "%s[%d]", ipath, i) >= (int)sizeof(child))
			return report(x, &o, ipath, "key path too long");
		ret = walk_map(x, seq_item(x, seq, i), k, i, child);
		if (ret)
			return ret;
	}
	return 0;
}

/* Mapping @map for group key @gk (-1 = the document), instance @idx. */
static int walk_map(struct ctx *x, yaml_node_t *map, int gk, int idx, const char *ipath)
{
	char prefix[KEYPATH_MAX], child[KEYPATH_MAX], g[64];
	struct origin o = mark_origin(map->start_mark, gk, idx);
	const char *here = *ipath ? ipath : "(root)";
	yaml_node_pair_t *pairs, *p;

	if (map->type != YAML_MAPPING_NODE)
		return report(x, &o, here, "expected a mapping, got %s",
			      node_desc(map, g, sizeof(g)));
	if (gk < 0)
		x->root = o;
	else
		x->org[gk][idx] = o;
	group_prefix(gk, prefix, sizeof(prefix));

	pairs = map->data.mapping.pairs.start;
	for (p = pairs; p < map->data.mapping.pairs.top; p++) {
		yaml_node_t *kn = yaml_document_get_node(x->doc, p->key);
		yaml_node_t *vn = yaml_document_get_node(x->doc, p->value);
		struct origin ko = mark_origin(kn->start_mark, gk, idx);
		const char *name;
		int k, ret;

		if (kn->type != YAML_SCALAR_NODE)
			return report(x, &ko, here, "keys must be plain names, got %s",
				      node_desc(kn, g, sizeof(g)));
		name = (const char *)kn->data.scalar.value;
		snprintf(child, sizeof(child), "%s%s%s", ipath, gk < 0 ? "" : ".", name);
		for (yaml_node_pair_t *q = pairs; q < p; q++) {
			yaml_node_t *qn = yaml_document_get_node(x->doc, q->key);

			if (qn->type == YAML_SCALAR_NODE &&
			    !strcmp((char *)qn->data.scalar.value, name))
				return report(x, &ko, child, "duplicate key (first at %d:%d)",
					      (int)qn->start_mark.line + 1,
					      (int)qn->start_mark.column + 1);
		}
		k = key_lookup(prefix, gk < 0, name);
		if (k < 0)
			return unknown_key(x, &ko, prefix, here, child, name);
		if (cfg_keys[k].type == K_MAP)
			ret = walk_map(x, vn, k, 0, child);
		else if (cfg_keys[k].type == K_SEQ)
			ret = walk_seq(x, vn, k, child);
		else {
			struct origin vo = mark_origin(vn->start_mark, k, idx);

			ret = apply_node(x, k, per_joint(&cfg_keys[k]) ? idx : 0, vn, &vo);
		}
		if (ret)
			return ret;
	}
	return 0;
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

static int report_syntax(struct ctx *x, yaml_parser_t *p)
{
	struct origin o = {.seen = true, .over = -1};
	char path[KEYPATH_MAX];

	int read_errno = errno;

	/* libyaml's loader fails some allocations without setting an error */
	if (p->error == YAML_MEMORY_ERROR || p->error == YAML_NO_ERROR) {
		report(x, NULL, "(root)", "out of memory while parsing");
		return -ENOMEM;
	}
	/* its reader says "input error" when the read itself failed */
	if (p->error == YAML_READER_ERROR && p->problem && !strcmp(p->problem, "input error")) {
		report(x, NULL, "(root)", "cannot read: %s",
		       strerror(read_errno ? read_errno : EIO));
		return read_errno ? -read_errno : -EIO;
	}
	syntax_path(x, path, sizeof(path));
	if (p->error == YAML_READER_ERROR) {
		offset_mark(x, p->problem_offset, &o.line, &o.col);
		return report(x, &o, path, "syntax error: %s",
			      p->problem ? p->problem : "bad input");
	}
	o.line = (int)p->problem_mark.line + 1;
	o.col = (int)p->problem_mark.column + 1;
	if (p->context)
		return report(x, &o, path, "syntax error: %s (%s at %d:%d)",
			      p->problem ? p->problem : "?", p->context,
			      (int)p->context_mark.line + 1, (int)p->context_mark.column + 1);
	return report(x, &o, path, "syntax error: %s", p->problem ? p->problem : "?");
}

/* ---------------------------------------------------------------------- */
/* Overrides                                                              */
/* ---------------------------------------------------------------------- */

/* A --set value for a K_PAIR or K_POINTS key is a YAML flow sequence. */
static int apply_yaml_value(struct ctx *x, int k, int idx, const char *value,
			    const struct origin *o)
{
	yaml_parser_t p;
	yaml_document_t doc;
	yaml_document_t *saved = x->doc;
	yaml_node_t *root;
	int ret;

	if (!yaml_parser_initialize(&p))
		return report_oom(x, o, NULL);
	yaml_parser_set_input_string(&p, (const unsigned char *)value, strlen(value));
	if (!yaml_parser_load(&p, &doc)) {
		ret = report(x, o, NULL, "syntax error at column %d: %s",
			     (int)p.problem_mark.column + 1, p.problem ? p.problem : "?");
		goto err_parser;
	}
	x->doc = &doc;
	root = yaml_document_get_root_node(&doc);
	if (!root)
		ret = cfg_report_key(x, o, k, idx, NULL, "expected a sequence, got an empty value");
	else
		ret = apply_node(x, k, idx, root, o);
	x->doc = saved;
	yaml_document_delete(&doc);
err_parser:
	yaml_parser_delete(&p);
	return ret;
}

/* Apply --set number @i: "rig.links.1.mass_kg" or "rig.links[1].mass_kg". */
static int apply_override(struct ctx *x, int i)
{
	const struct cfg_override *ov = &x->over[i];
	struct origin o = {.seen = true, .over = i};
	char shown[KEYPATH_MAX], msg[2 * KEYPATH_MAX + 64];
	int k, idx, elem;

	if (!ov->key || !ov->value)
		return report(x, &o, NULL, "missing key or value");
	if (cfg_resolve_key(ov->key, &k, &idx, &elem, shown, sizeof(shown), msg, sizeof(msg)))
		return report(x, &o, NULL, "%s", msg);
	o.key = k;
	o.idx = idx;
	if (cfg_keys[k].type == K_PAIR && elem >= 0) {
		double *dst = field(x->c, &cfg_keys[k], 0);
		char sub[16];
		int ret;

		snprintf(sub, sizeof(sub), "[%d]", elem);
		ret = apply_number(x, k, 0, sub, ov->value, true, &o, &dst[elem]);
		if (!ret)
			mark_present(x, k, 0, &o);
		return ret;
	}
	if (cfg_keys[k].type == K_PAIR || cfg_keys[k].type == K_POINTS)
		return apply_yaml_value(x, k, idx, ov->value, &o);
	{
		int ret = apply_scalar(x, k, idx, ov->value, true, &o);

		if (!ret)
			mark_present(x, k, idx, &o);
		return ret;
	}
}

/* ---------------------------------------------------------------------- */
/* Public: load                                                           */
/* ---------------------------------------------------------------------- */

int cfg_override_parse(char *arg, struct cfg_override *o)
{
	char *eq = strchr(arg, '=');

	if (!eq || eq == arg)
		return -EINVAL;
	*eq = '\0';
	o->key = arg;
	o->value = eq + 1;
	return 0;
}

/* "config/paper-0.05.yaml" -> "paper-0.05" */
static void base_name(const char *path, char *out, size_t len)
{
	const char *b = strrchr(path, '/');
	const char *dot;
	size_t n;

	memset(out, 0, len);
	b = b ? b + 1 : path;
	dot = strrchr(b, '.');
	n = dot && dot != b ? (size_t)(dot - b) : strlen(b);
	if (n >= len)
		n = len - 1;
	memcpy(out, b, n);
	out[n] = '\0';
}

/* The directory of @path, absolute when realpath() can tell. */
static void dir_of(const char *path, char *out, size_t len)
{
	char d[CFG_PATH_MAX], *abs;
	const char *slash = strrchr(path, '/');

	if (!slash)
		snprintf(d, sizeof(d), ".");
	else if (slash == path)
		snprintf(d, sizeof(d), "/");
	else
		snprintf(d, sizeof(d), "%.*s", (int)(slash - path), path);
	abs = realpath(d, NULL);
	snprintf(out, len, "%s", abs ? abs : d);
	free(abs);
}

int cfg_load(const char *path, const struct cfg_override *over, int n_over, struct cfg *c,
	     char *err, size_t errlen)
{
	return cfg_load_checked(path, over, n_over, NULL, c, err, errlen);
}

/* The model-level @check of cfg_load_checked, reported at its key's place. */
static int deep_check(struct ctx *x, const struct cfg *c,
		      int (*check)(const struct cfg *c, const char **key, char *msg, size_t len))
{
	char msg[CFG_ERR_MAX];
	const char *key = NULL;
	int k;

	msg[0] = '\0';
	if (!check || !check(c, &key, msg, sizeof(msg)))
		return 0;
	k = key ? cfg_key_find(key) : -1;
	if (k < 0 || per_joint(&cfg_keys[k]))
		return report(x, NULL, key ? key : "(root)", "%s", msg);
	return cfg_report_key(x, NULL, k, 0, NULL, "%s", msg);
}

/*
 * The whole file into @buf (at most CFG_FILE_MAX bytes, read through the
 * one opener of user-named files: a FIFO or a device is refused at once,
 * never waited on).  Return: 0 or -errno with the message in @x's buffer.
 */
static int read_text(struct ctx *x, const char *path, unsigned char **buf, size_t *len)
{
	int fd = openfile_fd(path, CFG_FILE_MAX, x->err, x->errlen), ret = 0;
	size_t n = 0;

	if (fd < 0)
		return fd;
	*buf = malloc(CFG_FILE_MAX + 1);
	if (!*buf) {
		close(fd);
		snprintf(x->err, x->errlen, "%s: out of memory", path);
		return -ENOMEM;
	}
	for (;;) {
		ssize_t r = read(fd, *buf + n, CFG_FILE_MAX + 1 - n);

		if (r < 0 && errno == EINTR)
			continue;
		if (r < 0) {
			ret = -errno;
			snprintf(x->err, x->errlen, "%s: cannot read: %s", path, strerror(errno));
			break;
		}
		if (r == 0)
			break;
		n += (size_t)r;
		if (n > CFG_FILE_MAX) { /* a file that grew, or one of /proc that says 0 bytes */
			ret = -EFBIG;
			snprintf(x->err, x->errlen, "%s: more than the %d bytes an experiment file may have",
				 path, CFG_FILE_MAX);
			break;
		}
	}
	close(fd);
	if (ret) {
		free(*buf);
		*buf = NULL;
		return ret;
	}
	*len = n;
	return 0;
}

/*
 * The pre-pass over the event stream, before a document is built (libyaml's
 * loader holds the whole file as nodes, ~30 bytes of memory per byte of
 * keys): nesting deeper than CFG_DEPTH_MAX is refused, and so is the first
 * unknown key, as the walk would word it, as soon as it is read.  Only
 * mappings the walk would enter are checked: the root, a K_MAP's value and
 * the first CFG_JOINTS items of a K_SEQ's.  Everything else (values, other
 * shapes, duplicates, aliases, a syntax error) is left to the walk; after
 * an alias or past the first document this pass checks depth alone.
 */
#define SCAN_SKIP (-2) /* a collection whose keys are not checked */

struct scan_frame {
	bool seq;
	int gk, idx;             /* the group key and instance, or SCAN_SKIP */
	int items;               /* children so far (a mapping's alternate keys, values) */
	int key;                 /* a mapping's last key in the table, or SCAN_SKIP */
	char ipath[KEYPATH_MAX]; /* as the walk's: "rig.links[1]" */
	char child[KEYPATH_MAX]; /* ipath of the last key */
};

/* Open the collection of event @ev below @up (NULL: the document's root). */
static void scan_open(struct scan_frame *f, const struct scan_frame *up, const yaml_event_t *ev)
{
	bool seq = ev->type == YAML_SEQUENCE_START_EVENT;
	int k = SCAN_SKIP;

	f->seq = seq;
	f->items = 0;
	f->key = SCAN_SKIP;
	f->idx = 0;
	f->ipath[0] = '\0';
	if (!up) {
		k = seq ? SCAN_SKIP : -1;
	} else if (!up->seq && up->items % 2 && up->key >= 0) {
		/* a key's value: K_MAP and K_SEQ alone hold mappings the walk enters */
		int t = cfg_keys[up->key].type;

		if ((t == K_MAP && !seq) || (t == K_SEQ && seq))
			k = up->key;
		snprintf(f->ipath, sizeof(f->ipath), "%s", up->child);
	} else if (up->seq && !seq && up->gk >= 0 && up->items < CFG_JOINTS) {
		k = up->gk;
		f->idx = up->items;
		if (snprintf(f->ipath, sizeof(f->ipath), "%s[%d]", up->ipath, up->items) >=
		    (int)sizeof(f->ipath))
			k = SCAN_SKIP;
	}
	f->gk = k;
}

/* A mapping's key @name at @ko.  Return: 0, or the unknown key's report. */
static int scan_key(struct ctx *x, struct scan_frame *f, const char *name, yaml_mark_t m)
{
	char prefix[KEYPATH_MAX];
	struct origin ko;

	f->key = SCAN_SKIP;
	if (f->gk == SCAN_SKIP)
		return 0;
	snprintf(f->child, sizeof(f->child), "%s%s%s", f->ipath, f->gk < 0 ? "" : ".", name);
	group_prefix(f->gk, prefix, sizeof(prefix));
	f->key = key_lookup(prefix, f->gk < 0, name);
	if (f->key >= 0)
		return 0;
	ko = mark_origin(m, f->gk, f->idx);
	return unknown_key(x, &ko, prefix, *f->ipath ? f->ipath : "(root)", f->child, name);
}

static int scan_stream(struct ctx *x)
{
	struct scan_frame *st = calloc(CFG_DEPTH_MAX, sizeof(*st));
	yaml_parser_t p;
	yaml_event_t ev;
	bool keys = true; /* still checking keys */
	int depth = 0, ret = 0;

	if (!st || !yaml_parser_initialize(&p)) {
		free(st);
		return report_oom(x, NULL, "(root)");
	}
	yaml_parser_set_input_string(&p, x->text, x->text_len);
	while (!ret && yaml_parser_parse(&p, &ev)) {
		yaml_event_type_t t = ev.type;
		struct scan_frame *up = depth ? &st[depth - 1] : NULL;
		bool node = t == YAML_SCALAR_EVENT || t == YAML_ALIAS_EVENT;

		if (t == YAML_ALIAS_EVENT || t == YAML_DOCUMENT_END_EVENT)
			keys = false;
		if (t == YAML_MAPPING_START_EVENT || t == YAML_SEQUENCE_START_EVENT) {
			if (++depth > CFG_DEPTH_MAX) {
				struct origin o = mark_origin(ev.start_mark, -1, 0);

				ret = report(x, &o, "(root)",
					     "nested more than %d mappings and sequences deep",
					     CFG_DEPTH_MAX);
			} else {
				if (up && !up->seq && up->items % 2 == 0)
					up->key = SCAN_SKIP; /* a key that is not a name */
				scan_open(&st[depth - 1], up, &ev);
			}
		} else if (t == YAML_MAPPING_END_EVENT || t == YAML_SEQUENCE_END_EVENT) {
			depth--;
			node = true; /* a child of the collection above is complete */
			up = depth ? &st[depth - 1] : NULL;
		} else if (t == YAML_SCALAR_EVENT && up && !up->seq && up->items % 2 == 0) {
			if (keys)
				ret = scan_key(x, up, (const char *)ev.data.scalar.value, ev.start_mark);
			else
				up->key = SCAN_SKIP;
		} else if (t == YAML_ALIAS_EVENT && up && !up->seq && up->items % 2 == 0) {
			up->key = SCAN_SKIP;
		}
		if (node && up)
			up->items++;
		yaml_event_delete(&ev);
		if (t == YAML_STREAM_END_EVENT)
			break;
	}
	yaml_parser_delete(&p);
	free(st);
	return ret;
}

int cfg_load_checked(const char *path, const struct cfg_override *over, int n_over,
		     int (*check)(const struct cfg *c, const char **key, char *msg, size_t len),
		     struct cfg *c, char *err, size_t errlen)
{
	struct ctx *x;
	yaml_parser_t parser;
	yaml_document_t doc, extra;
	yaml_node_t *root;
	unsigned char *text = NULL;
	int ret;

	cfg_defaults(c);
	x = cfg_ctx_new(c, path, err, errlen);
	if (!x)
		return -ENOMEM;
	x->over = over;
	x->n_over = n_over;
	snprintf(c->source, sizeof(c->source), "%s", path);
	base_name(path, c->name, sizeof(c->name));
	dir_of(path, x->dir, sizeof(x->dir));
	dir_of("./x", x->cwd, sizeof(x->cwd)); /* the current directory, for --set file= */

	ret = read_text(x, path, &text, &x->text_len);
	if (ret)
		goto err_free;
	x->text = text;
	ret = scan_stream(x);
	if (ret)
		goto err_text;
	if (!yaml_parser_initialize(&parser)) {
		ret = report_oom(x, NULL, "(root)");
		goto err_text;
	}
	yaml_parser_set_input_string(&parser, text, x->text_len);
	if (!yaml_parser_load(&parser, &doc)) {
		ret = report_syntax(x, &parser);
		goto err_parser;
	}
	x->doc = &doc;
	root = yaml_document_get_root_node(&doc);
	if (!root) {
		struct origin o = {.seen = true, .line = 1, .col = 1, .over = -1};

		ret = report(x, &o, "(root)", "expected a mapping, got an empty document");
		goto err_doc;
	}
	ret = walk_map(x, root, -1, 0, "");
	if (ret)
		goto err_doc;
	/* a second document would be silently ignored: refuse it */
	if (!yaml_parser_load(&parser, &extra)) {
		ret = report_syntax(x, &parser);
		goto err_doc;
	}
	if (yaml_document_get_root_node(&extra)) {
		struct origin o = mark_origin(extra.start_mark, -1, 0);

		ret = report(x, &o, "(root)", "only one YAML document is allowed");
		yaml_document_delete(&extra);
		goto err_doc;
	}
	yaml_document_delete(&extra);

	for (int i = 0; i < n_over; i++) {
		ret = apply_override(x, i);
		if (ret)
			goto err_doc;
	}
	ret = cfg_check_presence(x);
	if (ret)
		goto err_doc;
	ret = cfg_check(x, c);
	if (!ret)
		ret = deep_check(x, c, check);
err_doc:
	yaml_document_delete(&doc);
err_parser:
	yaml_parser_delete(&parser);
err_text:
	free(text);
err_free:
	free(x);
	return ret;
}
