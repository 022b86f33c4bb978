/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * schema.c - the key table as an API: find a key or its parent, name an
 * instance, say a key's range and check a value against it, suggest the
 * key or name a typo meant; the defaults (cfg_defaults), numeric keys as
 * parameters (cfg_param_find) and the table as docs/config.md's markdown
 * (cfg_schema_print).  No YAML here, and no load context.
 */
#include <ctype.h>
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "config/errmsg.h"
#include "config/internal.h"

/* ---------------------------------------------------------------------- */
/* Lookups                                                                */
/* ---------------------------------------------------------------------- */

int cfg_key_find(const char *pattern)
{
	for (int k = 0; k < cfg_n_keys; k++)
		if (!strcmp(cfg_keys[k].path, pattern))
			return k;
	return -1;
}

/* The table path whose children group key @gk's mapping holds ("" for -1). */
void cfg_group_prefix(int gk, char *prefix, size_t len)
{
	if (gk < 0)
		prefix[0] = '\0';
	else
		snprintf(prefix, len, "%s%s", cfg_keys[gk].path,
			 cfg_keys[gk].type == K_SEQ ? "[]" : "");
}

/*
 * The key @name of a mapping whose keys are @prefix's children (@root:
 * the document's): its index in the table, or -1 if the schema has no
 * such key.  A name with '.' or '[' is never a key, though it may spell
 * one's path.
 */
int cfg_key_lookup(const char *prefix, bool root, const char *name)
{
	char pattern[KEYPATH_MAX];

	if (strchr(name, '.') || strchr(name, '['))
		return -1;
	snprintf(pattern, sizeof(pattern), "%s%s%s", prefix, root ? "" : ".", name);
	return cfg_key_find(pattern);
}

/* The group holding key @k, and which of its instances holds instance @idx; -1 = root. */
int cfg_parent_key(int k, int idx, int *pidx)
{
	char p[KEYPATH_MAX];
	size_t n = parent_len(cfg_keys[k].path);

	*pidx = 0;
	if (!n)
		return -1;
	memcpy(p, cfg_keys[k].path, n);
	p[n] = '\0';
	if (n > 2 && !strcmp(p + n - 2, "[]")) {
		p[n - 2] = '\0';
		*pidx = idx;
	}
	return cfg_key_find(p);
}

/* "rig.links[].mass_kg", 1 -> "rig.links[1].mass_kg" */
void cfg_inst_path(const struct key *k, int idx, char *buf, size_t len)
{
	const char *b = strstr(k->path, "[]");

	if (!b || k->type == K_SEQ)
		snprintf(buf, len, "%s", k->path);
	else
		snprintf(buf, len, "%.*s[%d]%s", (int)(b - k->path), k->path, idx, b + 2);
}

/* ---------------------------------------------------------------------- */
/* Ranges                                                                 */
/* ---------------------------------------------------------------------- */

/* Shortest "%g" that reads back to exactly @v, so cfg_print round-trips. */
const char *cfg_fmt_num(double v, char *buf, size_t len)
{
	for (int prec = 15; prec <= 17; prec++) {
		snprintf(buf, len, "%.*g", prec, v);
		if (strtod(buf, NULL) == v)
			break;
	}
	return buf;
}

/*
 * The allowed values: "(0, 10] m", "+1 or -1", "[0, 100] kg, or -1 = same
 * as the rig", "consistent | paper".  @unit NULL leaves the unit out.
 */
const char *cfg_range_str(const struct key *k, const char *unit, char *buf, size_t len)
{
	char lo[32], hi[32];

	if (k->type == K_ENUM) {
		size_t n = 0;

		buf[0] = '\0';
		for (int i = 0; k->names[i] && n < len; i++)
			n += snprintf(buf + n, len - n, "%s%s", i ? " | " : "", k->names[i]);
		return buf;
	}
	if (k->type == K_U64) {
		snprintf(buf, len, "integer >= 0");
		return buf;
	}
	if (k->flags & KF_SIGN) {
		snprintf(buf, len, "+1 or -1");
		return buf;
	}
	if (k->type != K_NUM && k->type != K_INT && k->type != K_PAIR) {
		buf[0] = '\0';
		return buf;
	}
	snprintf(buf, len, "%c%s, %s%c%s%s%s%s", (k->flags & KF_LO_OPEN) ? '(' : '[',
		 cfg_fmt_num(k->lo, lo, sizeof(lo)), cfg_fmt_num(k->hi, hi, sizeof(hi)),
		 (k->flags & KF_HI_OPEN) ? ')' : ']', unit && *unit ? " " : "", unit ? unit : "",
		 (k->flags & KF_NONZERO) ? ", not 0" : "",
		 (k->flags & KF_MINUS1) ? ", or -1 = same as the rig" : "");
	return buf;
}

bool cfg_in_range(const struct key *k, double v)
{
	if (k->flags & KF_SIGN)
		return v == 1 || v == -1;
	if ((k->flags & KF_MINUS1) && v == -1)
		return true;
	if ((k->flags & KF_NONZERO) && v == 0)
		return false;
	if ((k->flags & KF_INTEGRAL) && v != floor(v))
		return false;
	if ((k->flags & KF_LO_OPEN) ? !(v > k->lo) : !(v >= k->lo))
		return false;
	if ((k->flags & KF_HI_OPEN) ? !(v < k->hi) : !(v <= k->hi))
		return false;
	return true;
}

/* "must be in (0, 10] m, got -1"; @v NULL: got the text @s. */
void cfg_range_msg(const struct key *k, const double *v, const char *s, char *buf, size_t len)
{
	char r[128], g[32];

	if (v)
		s = cfg_fmt_num(*v, g, sizeof(g));
	if (k->flags & KF_SIGN)
		errmsg(buf, len, "must be +1 or -1, got %s", s);
	else
		errmsg(buf, len, "must be %sin %s, got %s",
		       (k->flags & KF_INTEGRAL) ? "a whole number " : "",
		       cfg_range_str(k, unit_of(k), r, sizeof(r)), s);
}

/* ---------------------------------------------------------------------- */
/* Suggestions                                                            */
/* ---------------------------------------------------------------------- */

/* Levenshtein distance, case-insensitive, on the first 63 characters. */
static int edit_distance(const char *a, const char *b)
{
	int d[64][64];
	int la = (int)strnlen(a, 63), lb = (int)strnlen(b, 63);

	for (int i = 0; i <= la; i++)
		d[i][0] = i;
	for (int j = 0; j <= lb; j++)
		d[0][j] = j;
	for (int i = 1; i <= la; i++) {
		for (int j = 1; j <= lb; j++) {
			int cost = (a[i - 1] | 0x20) != (b[j - 1] | 0x20);
			int m = d[i - 1][j - 1] + cost;

			if (d[i - 1][j] + 1 < m)
				m = d[i - 1][j] + 1;
			if (d[i][j - 1] + 1 < m)
				m = d[i][j - 1] + 1;
			d[i][j] = m;
		}
	}
	return d[la][lb];
}

static bool close_enough(const char *typed, const char *known, int d)
{
	int len = (int)strlen(known);

	return d <= 2 || d <= len / 3 || strstr(known, typed) == known;
}

/* The key under @prefix closest to @typed, or NULL if none is close. */
const char *cfg_suggest_key(const char *prefix, const char *typed)
{
	const char *best = NULL;
	int best_d = INT_MAX;

	for (int k = 0; k < cfg_n_keys; k++) {
		int d;

		if (!is_child_of(&cfg_keys[k], prefix))
			continue;
		d = edit_distance(typed, leaf_name(&cfg_keys[k]));
		if (d < best_d && close_enough(typed, leaf_name(&cfg_keys[k]), d)) {
			best_d = d;
			best = leaf_name(&cfg_keys[k]);
		}
	}
	return best;
}

const char *cfg_suggest_name(const char *const *names, const char *typed)
{
	const char *best = NULL;
	int best_d = INT_MAX;

	for (int i = 0; names[i]; i++) {
		int d = edit_distance(typed, names[i]);

		if (d < best_d && close_enough(typed, names[i], d)) {
			best_d = d;
			best = names[i];
		}
	}
	return best;
}

/* ---------------------------------------------------------------------- */
/* Defaults                                                               */
/* ---------------------------------------------------------------------- */

void cfg_kinds_str(unsigned kinds, char *buf, size_t len)
{
	size_t n = 0;

	buf[0] = '\0';
	for (int i = 0; cfg_kind_names[i] && n < len; i++)
		if (kinds & PK(i))
			n += snprintf(buf + n, len - n, "%s%s", n ? ", " : "", cfg_kind_names[i]);
}

/* Key @k, instance @idx, back to its default (from the table). */
void cfg_set_default(struct cfg *c, const struct key *k, int idx)
{
	void *p = field(c, k, idx);

	switch (k->type) {
	case K_NUM:
		*(double *)p = k->def[idx];
		break;
	case K_INT:
	case K_ENUM:
		*(int *)p = (int)k->def[idx];
		break;
	case K_U64:
		*(uint64_t *)p = (uint64_t)k->def[idx];
		break;
	case K_PAIR:
		for (int j = 0; j < CFG_JOINTS; j++)
			((double *)p)[j] = k->def[j];
		break;
	case K_STR:
	case K_PATH:
		memset(p, 0, k->size);
		if (k->sdef)
			snprintf(p, k->size, "%s", k->sdef);
		break;
	case K_KV:
		memset(p, 0, k->size);
		break;
	case K_POINTS:
		memset(c->profile[idx].points, 0, sizeof(c->profile[idx].points));
		c->profile[idx].n_points = 0;
		break;
	default:
		break;
	}
}

void cfg_defaults(struct cfg *c)
{
	/* zero first: padding and unused string bytes too, so configs compare with memcmp */
	memset(c, 0, sizeof(*c));
	for (int k = 0; k < cfg_n_keys; k++)
		for (int i = 0; i < (per_joint(&cfg_keys[k]) ? CFG_JOINTS : 1); i++)
			cfg_set_default(c, &cfg_keys[k], i);
	snprintf(c->name, sizeof(c->name), "unnamed");
}

/* ---------------------------------------------------------------------- */
/* Keys as typed: --set, cfg_param_find                                   */
/* ---------------------------------------------------------------------- */

/* A key as typed being resolved, one segment at a time (cfg_resolve_key). */
struct resolve {
	char pattern[KEYPATH_MAX]; /* the table path so far, "rig.links[]" */
	char *shown;		   /* the path as typed so far, normalised */
	size_t shownlen;
	char *msg;
	size_t msglen;
	int k, idx, elem;
	bool want_index; /* a K_SEQ's joint index comes next */
};

/* rig.links[1].mass_kg -> rig.links.1.mass_kg, into @norm (as long as @key) */
static void normalise_key(const char *key, char *norm)
{
	size_t n = 0;

	for (const char *s = key; *s; s++)
		if (*s != ']')
			norm[n++] = *s == '[' ? '.' : *s;
	norm[n] = '\0';
}

/* A number segment @seg: a K_SEQ's joint index, or one element of a K_PAIR. */
static int resolve_index(struct resolve *r, const char *seg)
{
	size_t pl = strlen(r->pattern), sl = strlen(r->shown);
	char *end;
	long v = strtol(seg, &end, 10);

	if (!*seg || *end || v < 0 || v >= CFG_JOINTS) {
		errmsg(r->msg, r->msglen, "expected a joint index 0 or 1 after %s, got '%s'",
		       r->shown, seg);
		return -EINVAL;
	}
	if (r->want_index) {
		snprintf(r->pattern + pl, sizeof(r->pattern) - pl, "[]");
		r->idx = (int)v;
		r->want_index = false;
	} else if (r->elem >= 0) {
		errmsg(r->msg, r->msglen, "%s is a single number", r->shown);
		return -EINVAL;
	} else {
		r->elem = (int)v;
	}
	snprintf(r->shown + sl, r->shownlen - sl, "[%ld]", v);
	return 0;
}

/* A name segment @seg: a child of the group so far, or the nearest name in the reason. */
static int resolve_name(struct resolve *r, const char *seg)
{
	size_t pl = strlen(r->pattern), sl = strlen(r->shown);
	char prefix[KEYPATH_MAX], before[KEYPATH_MAX];

	if (r->k >= 0 && !is_group(&cfg_keys[r->k])) {
		errmsg(r->msg, r->msglen, "%s is a value, it has no key '%s'", r->shown, seg);
		return -EINVAL;
	}
	snprintf(prefix, sizeof(prefix), "%s", r->pattern);
	snprintf(before, sizeof(before), "%s", r->shown);
	snprintf(r->pattern + pl, sizeof(r->pattern) - pl, "%s%s", pl ? "." : "", seg);
	snprintf(r->shown + sl, r->shownlen - sl, "%s%s", sl ? "." : "", seg);
	r->k = cfg_key_find(r->pattern);
	if (r->k < 0) {
		const char *near = cfg_suggest_key(prefix, seg);

		if (near)
			errmsg(r->msg, r->msglen, "unknown key %s (did you mean %s%s%s?)", r->shown,
			       before, sl ? "." : "", near);
		else
			errmsg(r->msg, r->msglen, "unknown key %s", r->shown);
		return -EINVAL;
	}
	r->want_index = cfg_keys[r->k].type == K_SEQ;
	return 0;
}

/* The last segment read: a key that takes a value, its joint given if it has joints. */
static int resolve_end(const struct resolve *r)
{
	if (r->k < 0) {
		errmsg(r->msg, r->msglen, "empty key");
		return -EINVAL;
	}
	if (r->want_index) {
		errmsg(r->msg, r->msglen, "%s needs a joint index, e.g. %s.0.<key>", r->shown,
		       r->shown);
		return -EINVAL;
	}
	if (cfg_keys[r->k].type == K_MAP) {
		errmsg(r->msg, r->msglen, "%s is a mapping; set one of its keys", r->shown);
		return -EINVAL;
	}
	return 0;
}

/*
 * Resolve a dotted key, "rig.links.1.mass_kg" or "rig.links[1].mass_kg",
 * to table key *@k, joint *@idx and, for one element of a [j1, j2] key,
 * *@elem (else -1); *@shown gets the path as typed, normalised.  Groups
 * (mappings) are refused.  Return: 0, or -EINVAL with the reason in @msg.
 */
int cfg_resolve_key(const char *key, int *kp, int *idxp, int *elemp, char *shown, size_t shownlen,
		    char *msg, size_t msglen)
{
	struct resolve r = {.shown = shown,
			    .shownlen = shownlen,
			    .msg = msg,
			    .msglen = msglen,
			    .k = -1,
			    .elem = -1};
	char norm[KEYPATH_MAX], *save, *seg;
	int ret;

	shown[0] = '\0';
	if (strlen(key) >= sizeof(norm)) {
		errmsg(msg, msglen, "key too long");
		return -EINVAL;
	}
	normalise_key(key, norm);
	for (seg = strtok_r(norm, ".", &save); seg; seg = strtok_r(NULL, ".", &save)) {
		if (r.want_index || (r.k >= 0 && cfg_keys[r.k].type == K_PAIR))
			ret = resolve_index(&r, seg);
		else
			ret = resolve_name(&r, seg);
		if (ret)
			return ret;
	}
	ret = resolve_end(&r);
	if (ret)
		return ret;
	*kp = r.k;
	*idxp = r.idx;
	*elemp = r.elem;
	return 0;
}

int cfg_param_find(const char *key, struct cfg_param *p, char *err, size_t errlen)
{
	char shown[KEYPATH_MAX], msg[2 * KEYPATH_MAX + 64];
	const struct key *kk;
	int k, idx, elem;

	memset(p, 0, sizeof(*p));
	if (cfg_resolve_key(key, &k, &idx, &elem, shown, sizeof(shown), msg, sizeof(msg))) {
		errmsg(err, errlen, "%s", msg);
		return -EINVAL;
	}
	kk = &cfg_keys[k];
	if (kk->type == K_PAIR && elem < 0) {
		errmsg(err, errlen, "%s is a pair [joint 1, joint 2]; name one element, e.g. %s.0",
		       shown, shown);
		return -EINVAL;
	}
	if (kk->type != K_NUM && kk->type != K_PAIR) {
		errmsg(err, errlen, "%s is not a real number (%s)", shown,
		       kk->type == K_INT || kk->type == K_U64 ? "an integer"
		       : kk->type == K_ENUM		      ? "a name"
		       : kk->type == K_POINTS		      ? "a list of points"
							      : "a string");
		return -EINVAL;
	}
	if (kk->flags & (KF_SIGN | KF_INTEGRAL)) {
		errmsg(err, errlen, "%s takes whole values only", shown);
		return -EINVAL;
	}
	p->key = k;
	p->idx = per_joint(kk) ? idx : 0;
	p->elem = elem;
	cfg_inst_path(kk, p->idx, p->path, sizeof(p->path));
	if (elem >= 0) {
		size_t n = strlen(p->path);

		snprintf(p->path + n, sizeof(p->path) - n, "[%d]", elem);
	}
	snprintf(p->unit, sizeof(p->unit), "%s", unit_of(kk));
	p->lo = kk->lo;
	p->hi = kk->hi;
	p->lo_open = kk->flags & KF_LO_OPEN;
	p->hi_open = kk->flags & KF_HI_OPEN;
	p->off =
	    kk->off + (size_t)p->idx * kk->stride + (elem > 0 ? sizeof(double) * (size_t)elem : 0);
	return 0;
}

double *cfg_param_ptr(struct cfg *c, const struct cfg_param *p)
{
	return (double *)((char *)c + p->off);
}

/* ---------------------------------------------------------------------- */
/* Schema, as the markdown tables of docs/config.md                       */
/* ---------------------------------------------------------------------- */

static const char *type_name(const struct key *k)
{
	switch (k->type) {
	case K_MAP:
		return "mapping";
	case K_SEQ:
		return "2 mappings";
	case K_NUM:
		return "number";
	case K_INT:
		return "integer";
	case K_U64:
		return "integer";
	case K_ENUM:
		return "name";
	case K_STR:
		return "string";
	case K_PATH:
		return "path";
	case K_PAIR:
		return "[j1, j2]";
	case K_POINTS:
		return "[[t, V], ...]";
	case K_KV:
		return "mapping of scalars";
	}
	return "?";
}

static void default_str(const struct key *k, char *buf, size_t len)
{
	char a[32], b[32];

	if (k->flags & KF_REQ) {
		snprintf(buf, len, "required");
		return;
	}
	switch (k->type) {
	case K_NUM:
	case K_INT:
	case K_U64:
		if (per_joint(k) && k->def[0] != k->def[1])
			snprintf(buf, len, "%s / %s", cfg_fmt_num(k->def[0], a, sizeof(a)),
				 cfg_fmt_num(k->def[1], b, sizeof(b)));
		else
			snprintf(buf, len, "%s", cfg_fmt_num(k->def[0], a, sizeof(a)));
		return;
	case K_PAIR:
		snprintf(buf, len, "[%s, %s]", cfg_fmt_num(k->def[0], a, sizeof(a)),
			 cfg_fmt_num(k->def[1], b, sizeof(b)));
		return;
	case K_ENUM:
		snprintf(buf, len, "`%s`", k->names[(int)k->def[0]]);
		return;
	case K_KV:
	case K_STR:
	case K_PATH:
		if (k->sdef)
			snprintf(buf, len, "`%s`", k->sdef);
		else if (!strcmp(k->path, "name"))
			snprintf(buf, len, "file's base name");
		else
			snprintf(buf, len, "empty");
		return;
	default:
		snprintf(buf, len, "-");
		return;
	}
}

void cfg_schema_print(FILE *out)
{
	const char *section = NULL;

	for (int k = 0; k < cfg_n_keys; k++) {
		const struct key *kk = &cfg_keys[k];
		char shown[KEYPATH_MAX], def[96], r[128], kinds[64];
		size_t n = 0;
		const char *top = kk->path;
		size_t top_len = strcspn(top, ".");

		if (!section || strlen(section) != top_len || strncmp(section, top, top_len)) {
			bool leafy = !is_group(kk) && !strchr(kk->path, '.');

			if (section)
				fprintf(out, "\n");
			fprintf(out, "### %s\n\n", leafy ? "Top level" : kk->path);
			if (is_group(kk) && kk->doc)
				fprintf(out, "%c%s.\n\n", toupper((unsigned char)kk->doc[0]),
					kk->doc + 1);
			fprintf(out, "| key | type | unit | default | allowed | meaning |\n");
			fprintf(out, "|---|---|---|---|---|---|\n");
			section = kk->path;
		}
		/* rig.links[].mass_kg -> rig.links[i].mass_kg */
		for (const char *p = kk->path; *p && n + 2 < sizeof(shown); p++) {
			shown[n++] = *p;
			if (p[0] == '[' && p[1] == ']')
				shown[n++] = 'i';
		}
		shown[n] = '\0';
		if (kk->type == K_MAP && !strchr(kk->path, '.'))
			continue; /* the section heading says it */
		default_str(kk, def, sizeof(def));
		cfg_range_str(kk, NULL, r, sizeof(r));
		if (kk->type == K_ENUM) {
			/* "a | b" would split the markdown table's cell */
			size_t m = 0;

			for (int i = 0; kk->names[i] && m < sizeof(r); i++)
				m += snprintf(r + m, sizeof(r) - m, "%s`%s`", i ? ", " : "",
					      kk->names[i]);
		}
		if (kk->flags & KF_INTEGRAL)
			strncat(r, ", whole", sizeof(r) - strlen(r) - 1);
		kinds[0] = '\0';
		if (kk->kinds) {
			char ks[48];

			cfg_kinds_str(kk->kinds, ks, sizeof(ks));
			snprintf(kinds, sizeof(kinds), " (%s)", ks);
		}
		fprintf(out, "| `%s` | %s | %s | %s | %s | %s%s |\n", shown, type_name(kk),
			kk->unit && strcmp(kk->unit, "-") ? kk->unit : "", def, r,
			kk->doc ? kk->doc : "", kinds);
	}
}

int cfg_first_difference(const struct cfg *a, const struct cfg *b, const char *prefix, char *out,
			 size_t len)
{
	size_t np = strlen(prefix);

	for (int k = 0; k < cfg_n_keys; k++) {
		const struct key *kk = &cfg_keys[k];
		const char *br = strstr(kk->path, "[]");
		int n = br ? CFG_JOINTS : 1;

		if (is_group(kk) || strncmp(kk->path, prefix, np))
			continue;
		for (int i = 0; i < n; i++) {
			const void *x = cfield(a, kk, i), *y = cfield(b, kk, i);
			char path[160];

			if (!memcmp(x, y, kk->size))
				continue;
			if (br)
				snprintf(path, sizeof(path), "%.*s[%d]%s", (int)(br - kk->path),
					 kk->path, i, br + 2);
			else
				snprintf(path, sizeof(path), "%s", kk->path);
			if (kk->type == K_NUM)
				errmsg(out, len, "%s: %.9g here, %.9g in the running rig's", path,
				       *(const double *)x, *(const double *)y);
			else if (kk->type == K_PAIR)
				errmsg(out, len,
				       "%s: [%.9g, %.9g] here, [%.9g, %.9g] in the running rig's",
				       path, ((const double *)x)[0], ((const double *)x)[1],
				       ((const double *)y)[0], ((const double *)y)[1]);
			else
				errmsg(out, len, "%s differs from the running rig's", path);
			return 1;
		}
	}
	return 0;
}
