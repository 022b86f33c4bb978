/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * h5tree.c - trees as HDF5 groups and attributes, for flexrig export:
 * config.yaml's nodes (a mapping a group, a scalar an attribute, number
 * sequences vectors and matrices) and summary.json's and metrics.json's
 * values (an object a group, the rest attributes), each beside its text.
 * The mapping is docs/hdf5.md's layout.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "analysis/export_internal.h"
#include "config/errmsg.h"

#define EXACT_INT_MAX 9007199254740992.0 /* 2^53: every integer up to here is a double */

/* ---- config.yaml as groups and attributes ---- */

enum num_kind { NUM_NO, NUM_F64, NUM_I64, NUM_U64 };

/*
 * A plain scalar that reads as a number: a double, or a 64-bit integer
 * when it is a whole number a double cannot hold exactly (seeds).
 */
static enum num_kind scalar_number(const struct cfg_node *n, double *d, int64_t *i, uint64_t *u)
{
	const char *v = n->value, *digits;
	char *end;

	if (n->kind != CFG_NODE_SCALAR || n->quoted || n->null || !v[0] ||
	    strspn(v, "0123456789+-.eE") != strlen(v))
		return NUM_NO;
	*d = strtod(v, &end);
	if (*end || end == v || !isfinite(*d))
		return NUM_NO;
	digits = v + (v[0] == '-' || v[0] == '+');
	if (!digits[0] || strspn(digits, "0123456789") != strlen(digits) ||
	    fabs(*d) <= EXACT_INT_MAX)
		return NUM_F64;
	errno = 0;
	if (v[0] == '-') {
		*i = strtoll(v, &end, 10);
		return errno ? NUM_F64 : NUM_I64;
	}
	*u = strtoull(v, &end, 10);
	return errno ? NUM_F64 : NUM_U64;
}

static int put_yaml(struct h5 *h, hid_t loc, const struct cfg_node *n, const char *key);

static int yaml_fail(struct h5 *h, const struct cfg_node *n, const char *key, const char *what)
{
	if (!h->ret) {
		errmsg(h->err, h->errlen, "%s:%d:%d: %s: %s", h->yaml_path, n->line, n->col, key,
		       what);
		h->ret = -EINVAL;
		h->why = EXPORT_BAD_RUN;
	}
	return h->ret;
}

/* A sequence: of mappings -> groups "0", "1", ...; of numbers -> a vector;
 * of equal-length number sequences -> a matrix; of strings -> a string vector. */
static int put_yaml_seq(struct h5 *h, hid_t loc, const struct cfg_node *n, const char *key)
{
	size_t maps = 0, nums = 0, scalars = 0, rows = 0, cols = 0, k = 0;
	const struct cfg_node *c;
	double *v;
	int64_t i64;
	uint64_t u64;
	double d;

	for (c = n->first; c; c = c->next) {
		maps += c->kind == CFG_NODE_MAP;
		scalars += c->kind == CFG_NODE_SCALAR && !c->null;
		nums += scalar_number(c, &d, &i64, &u64) != NUM_NO;
		if (c->kind == CFG_NODE_SEQ) {
			size_t m = 0;
			for (const struct cfg_node *e = c->first; e; e = e->next)
				m += scalar_number(e, &d, &i64, &u64) != NUM_NO;
			if (m == c->n && m > 0 && (rows == 0 || m == cols)) {
				cols = m;
				rows++;
			}
		}
	}
	if (n->n == 0)
		return h5_attr_f64s(h, loc, key, NULL, 0, 0);
	if (maps == n->n) {
		hid_t g = h5_group(h, loc, key);
		char idx[24];

		for (c = n->first; c && !h->ret; c = c->next, k++) {
			snprintf(idx, sizeof(idx), "%zu", k); /* 0-based, as --set rig.links.1 */
			put_yaml(h, g, c, idx);
		}
		return h5_close_group(h, g);
	}
	if (nums != n->n && rows != n->n && scalars != n->n)
		return yaml_fail(h, n, key, "a sequence of mixed kinds, which run.h5 cannot hold");
	if (scalars == n->n && nums != n->n) {
		const char **s = calloc(n->n, sizeof(*s));

		if (!s)
			return yaml_fail(h, n, key, "out of memory");
		for (c = n->first; c; c = c->next)
			s[k++] = c->value;
		h5_attr_strs(h, loc, key, s, n->n);
		free(s);
		return h->ret;
	}
	v = malloc(n->n * (rows == n->n ? cols : 1) * sizeof(*v));
	if (!v)
		return yaml_fail(h, n, key, "out of memory");
	for (c = n->first; c; c = c->next)
		if (rows == n->n)
			for (const struct cfg_node *e = c->first; e; e = e->next)
				scalar_number(e, &v[k++], &i64, &u64);
		else
			scalar_number(c, &v[k++], &i64, &u64);
	h5_attr_f64s(h, loc, key, v, n->n, rows == n->n ? cols : 0);
	free(v);
	return h->ret;
}

/* One YAML node named @key into @loc: a mapping as a group, a scalar as an attribute. */
static int put_yaml(struct h5 *h, hid_t loc, const struct cfg_node *n, const char *key)
{
	int64_t i64 = 0;
	uint64_t u64 = 0;
	double d = 0;
	hid_t g;

	if (h->ret)
		return h->ret;
	if (!key[0] || strchr(key, '/') || !strcmp(key, "."))
		return yaml_fail(h, n, key, "a key that cannot name an HDF5 object");
	switch (n->kind) {
	case CFG_NODE_MAP:
		g = h5_group(h, loc, key);
		for (const struct cfg_node *c = n->first; c && !h->ret; c = c->next)
			put_yaml(h, g, c, c->key);
		return h5_close_group(h, g);
	case CFG_NODE_SEQ:
		return put_yaml_seq(h, loc, n, key);
	case CFG_NODE_SCALAR:
		if (n->null)
			return 0; /* no value: no attribute */
		/* YAML's core schema: true and false are booleans, int8 1 and 0 as in the JSON */
		if (!n->quoted && (!strcmp(n->value, "true") || !strcmp(n->value, "false")))
			return h5_attr_i8(h, loc, key, n->value[0] == 't');
		switch (scalar_number(n, &d, &i64, &u64)) {
		case NUM_F64:
			return h5_attr_f64(h, loc, key, d);
		case NUM_I64:
			return h5_attr_i64(h, loc, key, i64);
		case NUM_U64:
			return h5_attr_u64(h, loc, key, u64);
		case NUM_NO:
			break;
		}
		return h5_attr_str(h, loc, key, n->value);
	}
	return 0;
}

/* /config: config.yaml's text, then its values ("yaml" would hide the text). */
int h5_config(struct h5 *h, const char *yaml, const struct cfg_node *root)
{
	hid_t g = h5_group(h, h->file, "config");

	h5_text_dataset(h, g, "yaml", yaml);
	for (const struct cfg_node *c = root->first; c && !h->ret; c = c->next) {
		if (!strcmp(c->key, "yaml"))
			yaml_fail(h, c, c->key,
				  "a key that would hide the config's text (/config/yaml)");
		put_yaml(h, g, c, c->key);
	}
	return h5_close_group(h, g);
}

/* ---- summary.json and metrics.json as groups and attributes ---- */

static int put_json(struct h5 *h, hid_t loc, const char *key, json_t *v);

/* HDF5 names cannot hold '/'; JSON keys could. */
static void safe_name(const char *key, char *out, size_t len)
{
	snprintf(out, len, "%s", key[0] && strcmp(key, ".") ? key : "_");
	for (char *p = out; *p; p++)
		if (*p == '/')
			*p = '_';
}

static int put_json_array(struct h5 *h, hid_t loc, const char *key, json_t *a)
{
	size_t n = json_array_size(a), objs = 0, nums = 0, strs = 0, rows = 0, cols = 0, i, k = 0;
	json_t *e;
	double *v;

	json_array_foreach(a, i, e)
	{
		objs += json_is_object(e);
		nums += json_is_number(e) || json_is_null(e);
		strs += json_is_string(e);
		if (json_is_array(e) && json_array_size(e) > 0 &&
		    (rows == 0 || json_array_size(e) == cols)) {
			size_t m = 0, j;
			json_t *x;
			json_array_foreach(e, j, x)
			{
				m += json_is_number(x) || json_is_null(x);
			}
			if (m == json_array_size(e)) {
				cols = m;
				rows++;
			}
		}
	}
	if (n == 0)
		return h5_attr_f64s(h, loc, key, NULL, 0, 0);
	if (objs == n) {
		hid_t g = h5_group(h, loc, key);
		char idx[24];

		json_array_foreach(a, i, e)
		{
			snprintf(idx, sizeof(idx), "%zu", i); /* 0-based, as in the JSON */
			put_json(h, g, idx, e);
		}
		return h5_close_group(h, g);
	}
	if (strs == n) {
		const char **s = calloc(n, sizeof(*s));

		if (!s)
			return h5_fail(h, loc, "%s: out of memory", key);
		json_array_foreach(a, i, e)
		{
			s[i] = json_string_value(e);
		}
		h5_attr_strs(h, loc, key, s, n);
		free(s);
		return h->ret;
	}
	if (nums != n && rows != n) {
		/* mixed: kept as its JSON text */
		char *t = json_dumps(a, JSON_COMPACT | JSON_REAL_PRECISION(17));

		if (!t)
			return h5_fail(h, loc, "%s: out of memory", key);
		h5_attr_str(h, loc, key, t);
		free(t);
		return h->ret;
	}
	v = malloc(n * (rows == n ? cols : 1) * sizeof(*v));
	if (!v)
		return h5_fail(h, loc, "%s: out of memory", key);
	json_array_foreach(a, i, e)
	{
		if (rows == n) {
			size_t j;
			json_t *x;
			json_array_foreach(e, j, x)
			{
				v[k++] = json_is_number(x) ? json_number_value(x) : NAN;
			}
		} else {
			v[k++] = json_is_number(e) ? json_number_value(e) : NAN;
		}
	}
	h5_attr_f64s(h, loc, key, v, n, rows == n ? cols : 0);
	free(v);
	return h->ret;
}

/* One JSON value named @key into @loc: an object as a group, anything else as an attribute. */
static int put_json(struct h5 *h, hid_t loc, const char *key, json_t *v)
{
	char name[256];
	const char *k;
	json_t *m;
	hid_t g;

	if (h->ret)
		return h->ret;
	safe_name(key, name, sizeof(name));
	switch (json_typeof(v)) {
	case JSON_OBJECT:
		g = h5_group(h, loc, name);
		json_object_foreach(v, k, m)
		{
			put_json(h, g, k, m);
		}
		return h5_close_group(h, g);
	case JSON_ARRAY:
		return put_json_array(h, loc, name, v);
	case JSON_STRING:
		return h5_attr_str(h, loc, name, json_string_value(v));
	case JSON_INTEGER:
		return h5_attr_i64(h, loc, name, (int64_t)json_integer_value(v));
	case JSON_REAL:
		return h5_attr_f64(h, loc, name, json_real_value(v));
	case JSON_TRUE:
	case JSON_FALSE:
		return h5_attr_i8(h, loc, name, json_is_true(v) ? 1 : 0);
	case JSON_NULL:
		return 0; /* not known: no attribute (the JSON text keeps the null) */
	}
	return 0;
}

/* /NAME: the JSON file's text as dataset "json", its members as groups and attributes. */
int h5_json_file(struct h5 *h, const char *name, const char *text, json_t *o)
{
	const char *k;
	json_t *m;
	hid_t g = h5_group(h, h->file, name);

	h5_text_dataset(h, g, "json", text);
	json_object_foreach(o, k, m)
	{
		if (!strcmp(k, "json"))
			continue; /* the text's own name; the text holds it */
		put_json(h, g, k, m);
	}
	return h5_close_group(h, g);
}
