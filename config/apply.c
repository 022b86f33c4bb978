/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * apply.c - a value into the config: one scalar, pair or list of points,
 * from a YAML node of the file or the text of a --set, parsed, range-checked
 * against its key and stored in the key's field.
 */
#include <ctype.h>
#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <yaml.h>

#include "config/internal.h"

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

/*
 * The unit of @s if it is a number and then a word, like "5 s" or "50g"
 * (a unit written in), with the number in @v; NULL if it is not.
 */
static const char *number_with_unit(const char *s, double *v)
{
	char *end;

	errno = 0;
	*v = strtod(s, &end);
	if (end == s || errno || !isfinite(*v))
		return NULL;
	while (*end == ' ')
		end++;
	if (isalpha((unsigned char)*end) || (unsigned char)*end >= 0x80 || *end == '%')
		return end;
	return NULL;
}

/* One number for key @k at instance @idx (element @sub for K_PAIR), range-checked. */
int cfg_apply_number(struct ctx *x, int k, int idx, const char *sub, const char *s, bool plain,
		     const struct origin *o, double *dst)
{
	const struct key *kk = &cfg_keys[k];
	char g[64], msg[160];
	const char *unit = NULL;
	double v;
	int ret = plain ? parse_double(s, &v) : -EINVAL;

	if (ret == -ERANGE)
		return cfg_report_key(x, o, k, idx, sub,
				      "number out of the range of a double: '%.40s'", s);
	if (ret && plain && (unit = number_with_unit(s, &v)) && !strcmp(unit, kk->unit))
		return cfg_report_key(x, o, k, idx, sub,
				      "expected a number, got '%.40s': the unit is the key's (%s); "
				      "write the number alone: %g",
				      s, kk->unit, v);
	if (ret && plain && unit)
		return cfg_report_key(x, o, k, idx, sub,
				      "expected a number, got '%.40s': the key's unit is %s; write "
				      "the value in %s, without a unit",
				      s, kk->unit, kk->unit);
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

/* An integer for K_INT key @k, instance @idx, range-checked. */
static int apply_int(struct ctx *x, int k, int idx, const char *s, bool plain,
		     const struct origin *o, int *dst)
{
	const struct key *kk = &cfg_keys[k];
	char g[64], msg[160];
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
	*dst = (int)v;
	return 0;
}

/* A non-negative integer for K_U64 key @k, instance @idx. */
static int apply_u64(struct ctx *x, int k, int idx, const char *s, bool plain,
		     const struct origin *o, uint64_t *dst)
{
	char g[64];
	char *end;
	unsigned long long v;

	if (!plain || !*s || *s < '0' || *s > '9')
		return cfg_report_key(x, o, k, idx, NULL, "expected a non-negative integer, got %s",
				      got(s, plain, g, sizeof(g)));
	errno = 0;
	v = strtoull(s, &end, 10);
	if (*end)
		return cfg_report_key(x, o, k, idx, NULL, "expected a non-negative integer, got %s",
				      got(s, plain, g, sizeof(g)));
	if (errno == ERANGE)
		return cfg_report_key(x, o, k, idx, NULL, "must be at most %" PRIu64 ", got %s",
				      UINT64_MAX, s);
	*dst = (uint64_t)v;
	return 0;
}

/* One of K_ENUM key @k's names, as its index; a typo gets the name it meant. */
static int apply_enum(struct ctx *x, int k, int idx, const char *s, bool plain,
		      const struct origin *o, int *dst)
{
	const struct key *kk = &cfg_keys[k];
	char g[64], r[96];
	const char *near;

	for (int i = 0; kk->names[i]; i++) {
		if (!strcmp(s, kk->names[i])) {
			*dst = i;
			return 0;
		}
	}
	near = cfg_suggest_name(kk->names, s);
	if (near)
		return cfg_report_key(
		    x, o, k, idx, NULL, "expected one of %s, got %s (did you mean %s?)",
		    cfg_range_str(kk, NULL, r, sizeof(r)), got(s, plain, g, sizeof(g)), near);
	return cfg_report_key(x, o, k, idx, NULL, "expected one of %s, got %s",
			      cfg_range_str(kk, NULL, r, sizeof(r)), got(s, plain, g, sizeof(g)));
}

/*
 * A string for K_STR or K_PATH key @k, instance @idx; a relative path is
 * taken from the file's directory, or for a --set the current one.
 */
static int apply_text(struct ctx *x, int k, int idx, const char *s, const struct origin *o,
		      char *dst)
{
	const struct key *kk = &cfg_keys[k];
	size_t n = strlen(s);
	const char *base = o->over >= 0 ? x->cwd : x->dir;

	if ((kk->flags & KF_NONEMPTY) && !n)
		return cfg_report_key(x, o, k, idx, NULL, "must not be empty");
	/* whole buffer: equal configs are equal bytes (memcmp) */
	memset(dst, 0, kk->size);
	/* an empty path stays empty: "none given" */
	if (kk->type == K_PATH && n && s[0] != '/' && base[0] &&
	    !((kk->flags & KF_BARE) && !strchr(s, '/'))) {
		if (strlen(base) + 1 + n >= kk->size)
			return cfg_report_key(x, o, k, idx, NULL,
					      "path too long (at most %zu characters)",
					      kk->size - 1);
		snprintf(dst, kk->size, "%s/%s", base, s);
		return 0;
	}
	if (n >= kk->size)
		return cfg_report_key(x, o, k, idx, NULL, "too long (at most %zu characters)",
				      kk->size - 1);
	memcpy(dst, s, n + 1);
	return 0;
}

/* A scalar for key @k, instance @idx, from the file or a --set. */
int cfg_apply_scalar(struct ctx *x, int k, int idx, const char *s, bool plain,
		     const struct origin *o)
{
	const struct key *kk = &cfg_keys[k];
	void *dst = field(x->c, kk, idx);

	switch (kk->type) {
	case K_NUM:
		return cfg_apply_number(x, k, idx, NULL, s, plain, o, dst);
	case K_INT:
		return apply_int(x, k, idx, s, plain, o, dst);
	case K_U64:
		return apply_u64(x, k, idx, s, plain, o, dst);
	case K_ENUM:
		return apply_enum(x, k, idx, s, plain, o, dst);
	case K_STR:
	case K_PATH:
		return apply_text(x, k, idx, s, o, dst);
	default:
		return cfg_report_key(x, o, k, idx, NULL, "internal error: not a scalar key");
	}
}

/* ---------------------------------------------------------------------- */
/* YAML nodes                                                             */
/* ---------------------------------------------------------------------- */

const char *cfg_node_desc(const yaml_node_t *n, char *buf, size_t len)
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

static int apply_points(struct ctx *x, int k, int idx, yaml_node_t *n, const struct origin *o)
{
	struct cfg_profile *p = &x->c->profile[idx];
	char g[64], sub[16], msg[160];
	int count, bad;

	if (n->type != YAML_SEQUENCE_NODE)
		return cfg_report_key(x, o, k, idx, NULL,
				      "expected a sequence of [t_s, V] points, got %s",
				      cfg_node_desc(n, g, sizeof(g)));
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
					      cfg_node_desc(pt, g, sizeof(g)));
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
						      cfg_node_desc(e, g, sizeof(g)));
			if (!scalar_plain(e) ||
			    parse_double((const char *)e->data.scalar.value, &tv[j]))
				return cfg_report_key(x, &eo, k, idx, sub,
						      "expected a number, got %s",
						      cfg_node_desc(e, g, sizeof(g)));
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
		ret = cfg_apply_number(x, k, 0, NULL, (const char *)n->data.scalar.value,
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
		    cfg_node_desc(n, g, sizeof(g)));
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
					      cfg_node_desc(e, g, sizeof(g)));
		ret = cfg_apply_number(x, k, 0, sub, (const char *)e->data.scalar.value,
				       scalar_plain(e), &eo, &dst[j]);
		if (ret)
			return ret;
	}
	return 0;
}

/*
 * A K_KV mapping (control.plugin.params): each key and scalar value kept
 * as text, in order, for the plugin to read.
 */
static int apply_kv(struct ctx *x, int k, yaml_node_t *n, const struct origin *o)
{
	struct cfg_params *dst = field(x->c, &cfg_keys[k], 0);
	char g[64], sub[80];

	if (n->type != YAML_MAPPING_NODE)
		return cfg_report_key(x, o, k, 0, NULL,
				      "expected a mapping of names to values, got %s",
				      cfg_node_desc(n, g, sizeof(g)));
	memset(dst, 0, sizeof(*dst));
	for (yaml_node_pair_t *p = n->data.mapping.pairs.start; p < n->data.mapping.pairs.top;
	     p++) {
		yaml_node_t *kn = yaml_document_get_node(x->doc, p->key);
		yaml_node_t *vn = yaml_document_get_node(x->doc, p->value);
		struct origin ko = o->over >= 0 ? *o : mark_origin(kn->start_mark, k, 0);
		struct origin vo = o->over >= 0 ? *o : mark_origin(vn->start_mark, k, 0);
		const char *key, *val;

		if (kn->type != YAML_SCALAR_NODE || !kn->data.scalar.length ||
		    strlen((const char *)kn->data.scalar.value) != kn->data.scalar.length)
			return cfg_report_key(x, &ko, k, 0, NULL,
					      "keys must be plain names, got %s",
					      cfg_node_desc(kn, g, sizeof(g)));
		key = (const char *)kn->data.scalar.value;
		snprintf(sub, sizeof(sub), ".%.60s", key);
		if (key[strspn(key,
			       "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-")])
			return cfg_report_key(
			    x, &ko, k, 0, NULL,
			    "'%.60s': a parameter's name is letters, digits, _ and -", key);
		if (strlen(key) >= sizeof(dst->p[0].key))
			return cfg_report_key(x, &ko, k, 0, sub,
					      "name too long (at most %zu characters)",
					      sizeof(dst->p[0].key) - 1);
		for (int i = 0; i < dst->n; i++)
			if (!strcmp(dst->p[i].key, key))
				return cfg_report_key(x, &ko, k, 0, sub, "duplicate parameter");
		if (vn->type != YAML_SCALAR_NODE)
			return cfg_report_key(x, &vo, k, 0, sub, "expected a scalar, got %s",
					      cfg_node_desc(vn, g, sizeof(g)));
		val = (const char *)vn->data.scalar.value;
		if (strlen(val) != vn->data.scalar.length)
			return cfg_report_key(x, &vo, k, 0, sub, "contains a NUL character (\\0)");
		if (strlen(val) >= sizeof(dst->p[0].value))
			return cfg_report_key(x, &vo, k, 0, sub,
					      "too long (at most %zu characters)",
					      sizeof(dst->p[0].value) - 1);
		for (const char *c = val; *c; c++)
			if ((unsigned char)*c < 0x20)
				return cfg_report_key(x, &vo, k, 0, sub,
						      "must not contain control characters");
		if (dst->n == CFG_PARAMS_MAX)
			return cfg_report_key(x, &ko, k, 0, NULL, "more than %d parameters",
					      CFG_PARAMS_MAX);
		memcpy(dst->p[dst->n].key, key, strlen(key) + 1);
		memcpy(dst->p[dst->n].value, val, strlen(val) + 1);
		dst->n++;
	}
	return 0;
}

/* The value node @n of leaf key @k, instance @idx; @o is where it came from. */
int cfg_apply_node(struct ctx *x, int k, int idx, yaml_node_t *n, const struct origin *o)
{
	const struct key *kk = &cfg_keys[k];
	char g[64];
	int ret;

	if (kk->type == K_PAIR)
		ret = apply_pair(x, k, n, o);
	else if (kk->type == K_POINTS)
		ret = apply_points(x, k, idx, n, o);
	else if (kk->type == K_KV)
		ret = apply_kv(x, k, n, o);
	else if (n->type != YAML_SCALAR_NODE)
		ret = cfg_report_key(x, o, k, idx, NULL, "expected %s, got %s",
				     kk->type == K_NUM	  ? "a number"
				     : kk->type == K_INT  ? "an integer"
				     : kk->type == K_U64  ? "a non-negative integer"
				     : kk->type == K_ENUM ? "a name"
							  : "a string",
				     cfg_node_desc(n, g, sizeof(g)));
	else if (strlen((const char *)n->data.scalar.value) != n->data.scalar.length)
		/* "a\0b": C strings would keep "a" and drop the rest unseen */
		ret = cfg_report_key(x, o, k, idx, NULL, "contains a NUL character (\\0)");
	else
		ret = cfg_apply_scalar(x, k, idx, (const char *)n->data.scalar.value,
				       scalar_plain(n), o);
	if (!ret)
		cfg_mark_present(x, k, idx, o);
	return ret;
}
