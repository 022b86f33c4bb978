/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * print.c - a config as YAML: every resolved value with its unit
 * (cfg_print), which cfg_load reads back to the same struct; the same text
 * without comments hashed (cfg_hash, for run logs); and only the branches
 * holding some parameters (cfg_print_params, for flexrig fit).
 */
#include <inttypes.h>
#include <stdio.h>
#include <string.h>

#include "config/internal.h"

/* Output goes to a FILE, or only into an FNV-1a hash (canonical text, no comments). */
struct sink {
	FILE *f;
	bool comments;
	uint64_t h;
	/* cfg_print_params: only the branches holding these, each with its note */
	const struct cfg_param *sel;
	const char *const *notes;
	int n_sel;
	int whole; /* inside a sequence that holds one: print all of it */
};

#define FNV64_OFFSET 0xcbf29ce484222325ULL
#define FNV64_PRIME  0x100000001b3ULL

static void sink_put(struct sink *s, const char *p, size_t n)
{
	if (s->f) {
		fwrite(p, 1, n, s->f);
		return;
	}
	for (size_t i = 0; i < n; i++) {
		s->h ^= (unsigned char)p[i];
		s->h *= FNV64_PRIME;
	}
}

#define COMMENT_COL 40

/*
 * One "key: value" line at @indent; "- " in place of the last two indent
 * columns if *@dash; "# comment" after it when comments are on.
 */
static void put_line(struct sink *s, int indent, bool *dash, const char *key, const char *value,
		     const char *comment)
{
	char line[4 * CFG_PATH_MAX + 256];
	int n;

	if (*dash) {
		n = snprintf(line, sizeof(line), "%*s- %s:", indent - 2, "", key);
		*dash = false;
	} else {
		n = snprintf(line, sizeof(line), "%*s%s:", indent, "", key);
	}
	if (n < 0 || (size_t)n >= sizeof(line))
		return;
	if (value && *value)
		n += snprintf(line + n, sizeof(line) - n, " %s", value);
	if (s->comments && comment && *comment && (size_t)n < sizeof(line)) {
		int pad = n < COMMENT_COL ? COMMENT_COL - n : 1;

		n += snprintf(line + n, sizeof(line) - n, "%*s# %s", pad, "", comment);
	}
	if ((size_t)n >= sizeof(line) - 1)
		n = (int)sizeof(line) - 2;
	line[n++] = '\n';
	sink_put(s, line, (size_t)n);
}

static void put_comment(struct sink *s, int indent, const char *text)
{
	char line[256];
	int n;

	if (!s->comments)
		return;
	n = snprintf(line, sizeof(line), "%*s# %s\n", indent, "", text);
	if (n > 0 && (size_t)n < sizeof(line))
		sink_put(s, line, (size_t)n);
}

/* A YAML double-quoted scalar. */
static void quote(const char *s, char *out, size_t len)
{
	size_t n = 0;

	if (len < 3)
		return;
	out[n++] = '"';
	for (; *s && n + 5 < len; s++) {
		unsigned char ch = (unsigned char)*s;

		if (ch == '"' || ch == '\\') {
			out[n++] = '\\';
			out[n++] = (char)ch;
		} else if (ch < 0x20 || ch == 0x7f) {
			n += snprintf(out + n, len - n, "\\x%02x", ch);
		} else {
			out[n++] = (char)ch;
		}
	}
	out[n++] = '"';
	out[n] = '\0';
}

/* The caller's note for key instance (@k, @idx), or NULL (cfg_print_params). */
static const char *sel_note(const struct sink *s, int k, int idx)
{
	for (int i = 0; i < s->n_sel; i++)
		if (s->sel[i].key == k && (!per_joint(&cfg_keys[k]) || s->sel[i].idx == idx))
			return s->notes && s->notes[i] ? s->notes[i] : NULL;
	return NULL;
}

/* Does key @k (instance @idx) hold, or is it, one of the selected keys? */
static bool sel_holds(const struct sink *s, int k, int idx)
{
	size_t n = strlen(cfg_keys[k].path);

	for (int i = 0; i < s->n_sel; i++) {
		const struct key *sk = &cfg_keys[s->sel[i].key];

		if (per_joint(&cfg_keys[k]) && cfg_keys[k].type != K_SEQ && s->sel[i].idx != idx)
			continue;
		if (s->sel[i].key == k || (!strncmp(sk->path, cfg_keys[k].path, n) &&
					   (sk->path[n] == '.' || sk->path[n] == '[')))
			return true;
	}
	return false;
}

static bool is_profile_key(const struct key *k)
{
	return !strncmp(k->path, "profile.joints[].", 17);
}

static void print_group(struct sink *s, const struct cfg *c, const char *prefix, int idx,
			int indent, bool dash);

static void print_key(struct sink *s, const struct cfg *c, int k, int idx, int indent, bool *dash)
{
	const struct key *kk = &cfg_keys[k];
	const void *p = cfield(c, kk, idx);
	char v[4 * CFG_PATH_MAX + 8], a[32], b[32], r[96];
	const char *note;

	switch (kk->type) {
	case K_MAP:
		put_line(s, indent, dash, leaf_name(kk), NULL, NULL);
		print_group(s, c, kk->path, 0, indent + 2, false);
		return;
	case K_SEQ: {
		char prefix[KEYPATH_MAX];

		put_line(s, indent, dash, leaf_name(kk), NULL, NULL);
		snprintf(prefix, sizeof(prefix), "%s[]", kk->path);
		s->whole++;
		for (int i = 0; i < CFG_JOINTS; i++) {
			snprintf(v, sizeof(v), "joint %d", i + 1);
			put_comment(s, indent + 2, v);
			print_group(s, c, prefix, i, indent + 4, true);
		}
		s->whole--;
		return;
	}
	case K_NUM:
		note = s->sel ? sel_note(s, k, idx) : NULL;
		put_line(s, indent, dash, leaf_name(kk),
			 cfg_fmt_num(*(const double *)p, v, sizeof(v)), note ? note : kk->unit);
		return;
	case K_INT:
		snprintf(v, sizeof(v), "%d", *(const int *)p);
		put_line(s, indent, dash, leaf_name(kk), v, kk->unit);
		return;
	case K_U64:
		snprintf(v, sizeof(v), "%" PRIu64, *(const uint64_t *)p);
		put_line(s, indent, dash, leaf_name(kk), v, kk->unit);
		return;
	case K_ENUM: {
		int e = *(const int *)p;

		put_line(s, indent, dash, leaf_name(kk),
			 e >= 0 && e < n_names(kk->names) ? kk->names[e] : "?",
			 cfg_range_str(kk, NULL, r, sizeof(r)));
		return;
	}
	case K_STR:
	case K_PATH:
		quote(p, v, sizeof(v));
		put_line(s, indent, dash, leaf_name(kk), v, NULL);
		return;
	case K_PAIR:
		snprintf(v, sizeof(v), "[%s, %s]",
			 cfg_fmt_num(((const double *)p)[0], a, sizeof(a)),
			 cfg_fmt_num(((const double *)p)[1], b, sizeof(b)));
		note = s->sel ? sel_note(s, k, idx) : NULL;
		snprintf(r, sizeof(r), "%s, [joint 1, joint 2]", kk->unit);
		put_line(s, indent, dash, leaf_name(kk), v, note ? note : r);
		return;
	case K_KV: {
		const struct cfg_params *kv = p;

		put_line(s, indent, dash, leaf_name(kk), kv->n ? NULL : "{}", NULL);
		for (int i = 0; i < kv->n && i < CFG_PARAMS_MAX; i++) {
			bool no = false;

			quote(kv->p[i].value, v, sizeof(v));
			put_line(s, indent + 2, &no, kv->p[i].key, v, NULL);
		}
		return;
	}
	case K_POINTS: {
		const struct cfg_profile *prof = &c->profile[idx];

		put_line(s, indent, dash, leaf_name(kk), NULL, kk->unit);
		for (int i = 0; i < prof->n_points && i < CFG_SEGMENTS_MAX; i++) {
			int n = snprintf(v, sizeof(v), "%*s- [%s, %s]\n", indent + 2, "",
					 cfg_fmt_num(prof->points[i].t_s, a, sizeof(a)),
					 cfg_fmt_num(prof->points[i].volts, b, sizeof(b)));

			sink_put(s, v, (size_t)n);
		}
		return;
	}
	}
}

static void print_group(struct sink *s, const struct cfg *c, const char *prefix, int idx,
			int indent, bool dash)
{
	for (int k = 0; k < cfg_n_keys; k++) {
		if (!is_child_of(&cfg_keys[k], prefix))
			continue;
		if (is_profile_key(&cfg_keys[k]) && !applies(c, &cfg_keys[k], idx))
			continue;
		if (s->sel && !s->whole && !sel_holds(s, k, idx))
			continue;
		print_key(s, c, k, idx, indent, &dash);
	}
}

static void print_all(struct sink *s, const struct cfg *c)
{
	print_group(s, c, "", 0, 0, false);
}

void cfg_print(const struct cfg *c, FILE *out)
{
	struct sink s = {.f = out, .comments = true};

	fprintf(out, "# flexrig config '%s' from %s, hash %016" PRIx64 "\n", c->name,
		c->source[0] ? c->source : "(none)", cfg_hash(c));
	print_all(&s, c);
}

void cfg_print_noted(const struct cfg *c, const struct cfg_param *p, const char *const *notes,
		     int n, FILE *out)
{
	/* whole > 0: every key printed, the selected ones with their notes */
	struct sink s = {
	    .f = out, .comments = true, .sel = p, .notes = notes, .n_sel = n, .whole = 1};

	print_all(&s, c);
}

uint64_t cfg_hash(const struct cfg *c)
{
	struct sink s = {.f = NULL, .comments = false, .h = FNV64_OFFSET};

	print_all(&s, c);
	return s.h;
}

void cfg_print_params(const struct cfg *c, const struct cfg_param *p, const char *const *notes,
		      int n, FILE *out)
{
	struct sink s = {.f = out, .comments = true, .sel = p, .notes = notes, .n_sel = n};

	if (n > 0)
		print_all(&s, c);
}
