/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * internal.h - what config/'s files share, and nothing outside config/
 * includes: questions asked of the key table (schema.c), the load context
 * with its error reports (cfgerr.c), applying a value (apply.c), the
 * overrides (override.c), the pre-scan (prescan.c) and the checks
 * (check.c).  Functions with external linkage carry the cfg_ prefix; they
 * are still private.
 */
#ifndef FLEXRIG_CFG_INTERNAL_H
#define FLEXRIG_CFG_INTERNAL_H

#include <stdbool.h>
#include <stddef.h>
#include <string.h>

#include <yaml.h>

#include "config/cfg.h"
#include "config/keys.h"

#define KEYPATH_MAX 256 /* dotted instance path, e.g. profile.joints[1].points[63] */

/* ---------------------------------------------------------------------- */
/* The key table (schema.c)                                               */
/* ---------------------------------------------------------------------- */

/* Length of the pattern prefix of @path's parent: "rig.links[]" for "rig.links[].mass_kg". */
static inline size_t parent_len(const char *path)
{
	const char *dot = strrchr(path, '.');

	return dot ? (size_t)(dot - path) : 0;
}

static inline bool is_child_of(const struct key *k, const char *prefix)
{
	size_t n = parent_len(k->path);

	return n == strlen(prefix) && !memcmp(k->path, prefix, n);
}

static inline const char *leaf_name(const struct key *k)
{
	const char *dot = strrchr(k->path, '.');

	return dot ? dot + 1 : k->path;
}

static inline bool per_joint(const struct key *k)
{
	return strstr(k->path, "[]") != NULL;
}

static inline bool is_group(const struct key *k)
{
	return k->type == K_MAP || k->type == K_SEQ;
}

static inline void *field(struct cfg *c, const struct key *k, int idx)
{
	return (char *)c + k->off + (size_t)idx * k->stride;
}

static inline const void *cfield(const struct cfg *c, const struct key *k, int idx)
{
	return (const char *)c + k->off + (size_t)idx * k->stride;
}

static inline int n_names(const char *const *names)
{
	int n = 0;

	while (names[n])
		n++;
	return n;
}

/* Does key @k apply to joint @idx of @c (profile keys depend on the type)? */
static inline bool applies(const struct cfg *c, const struct key *k, int idx)
{
	return !k->kinds || (k->kinds & PK(c->profile[idx].kind));
}

static inline const char *unit_of(const struct key *k)
{
	return k->unit && strcmp(k->unit, "-") ? k->unit : "";
}

/* The index of the key whose pattern is @pattern ("rig.links[].mass_kg"), or -1. */
int cfg_key_find(const char *pattern);

/* The group holding key @k, and which of its instances holds instance @idx; -1 = root. */
int cfg_parent_key(int k, int idx, int *pidx);

/* "rig.links[].mass_kg", 1 -> "rig.links[1].mass_kg" */
void cfg_inst_path(const struct key *k, int idx, char *buf, size_t len);

/* Shortest "%g" that reads back to exactly @v, so cfg_print round-trips. */
const char *cfg_fmt_num(double v, char *buf, size_t len);

/* The allowed values: "(0, 10] m", "+1 or -1", "consistent | paper"; @unit NULL: no unit. */
const char *cfg_range_str(const struct key *k, const char *unit, char *buf, size_t len);

/* Is @v allowed for @k (bounds, and the KF_ flags on values)? */
bool cfg_in_range(const struct key *k, double v);

/* "must be in (0, 10] m, got -1"; @v NULL: got the text @s. */
void cfg_range_msg(const struct key *k, const double *v, const char *s, char *buf, size_t len);

/* The key under @prefix closest to @typed, or NULL if none is close. */
const char *cfg_suggest_key(const char *prefix, const char *typed);

/* The name in @names closest to @typed, or NULL if none is close. */
const char *cfg_suggest_name(const char *const *names, const char *typed);

/* "bang-bang, segments": the profile types in @kinds (PK_*). */
void cfg_kinds_str(unsigned kinds, char *buf, size_t len);

/* The table path whose children group key @gk's mapping holds ("" for -1). */
void cfg_group_prefix(int gk, char *prefix, size_t len);

/*
 * The key @name of a mapping whose keys are @prefix's children (@root:
 * the document's): its index in the table, or -1 if the schema has no
 * such key.  A name with '.' or '[' is never a key.
 */
int cfg_key_lookup(const char *prefix, bool root, const char *name);

/* Key @k, instance @idx of @c, back to its default (from the table). */
void cfg_set_default(struct cfg *c, const struct key *k, int idx);

/*
 * A dotted key as typed ("rig.links.1.mass_kg", "rig.links[1].mass_kg") to
 * key *@kp, joint *@idxp and element *@elemp of a [j1, j2] key (else -1).
 * Return: 0, or -EINVAL with the reason in @msg.
 */
int cfg_resolve_key(const char *key, int *kp, int *idxp, int *elemp, char *shown, size_t shownlen,
		    char *msg, size_t msglen);

/* ---------------------------------------------------------------------- */
/* The load context and its error reports (cfgerr.c)                      */
/* ---------------------------------------------------------------------- */

/* Where a value came from: a place in the file, or a --set. */
struct origin {
	bool seen;
	int line, col; /* 1-based; 0 = no place (cfg_validate) */
	int over;      /* index into the overrides, or -1 */
	int key, idx;  /* the key instance this origin belongs to */
};

struct ctx {
	struct cfg *c;
	const char *file;	/* as given, for messages */
	char dir[CFG_PATH_MAX]; /* the file's directory, absolute if possible */
	char cwd[CFG_PATH_MAX]; /* for --set file=... */
	bool no_fs; /* a client's file, from its descriptor: no path opened or stat()ed */
	const struct cfg_override *over;
	int n_over;
	yaml_document_t *doc;
	const unsigned char *text; /* the whole file, read once (at most CFG_FILE_MAX bytes) */
	size_t text_len;
	char *err;
	size_t errlen;
	struct origin root;
	yaml_mark_t pt[CFG_JOINTS][CFG_SEGMENTS_MAX]; /* each point of a `points` key in the file */
	struct origin org[][CFG_JOINTS];	      /* per key of the table, per joint */
};

static inline struct origin mark_origin(yaml_mark_t m, int k, int idx)
{
	return (struct origin){.seen = true,
			       .line = (int)m.line + 1,
			       .col = (int)m.column + 1,
			       .over = -1,
			       .key = k,
			       .idx = idx};
}

/*
 * cfg_ctx_new - a load context for @c, messages about @file into @err.
 * Return: it (free() it), or NULL with "FILE: out of memory" in @err.
 */
struct ctx *cfg_ctx_new(struct cfg *c, const char *file, char *err, size_t errlen);

/*
 * cfg_report_key - the error about key instance (@k, @idx) plus @sub (e.g.
 * "[1]") into the context's buffer, at @o or, if NULL, where the key (or its
 * closest present ancestor) came from.  Return: -EINVAL.
 */
__attribute__((format(printf, 6, 7))) int cfg_report_key(struct ctx *x, const struct origin *o,
							 int k, int idx, const char *sub,
							 const char *fmt, ...);

/*
 * cfg_report - "FILE:LINE:COL: PATH: msg", "--set KEY=VALUE: [PATH: ]msg"
 * or, with no place, "FILE: PATH: msg" into the context's buffer; @path
 * NULL: no PATH.  Return: -EINVAL.
 */
__attribute__((format(printf, 4, 5))) int cfg_report(struct ctx *x, const struct origin *o,
						     const char *path, const char *fmt, ...);

/* "out of memory" as cfg_report() words it.  Return: -ENOMEM, not a config error. */
int cfg_report_oom(struct ctx *x, const struct origin *o, const char *path);

/* Mark (@k, @idx) and every absent ancestor as present, from @o. */
void cfg_mark_present(struct ctx *x, int k, int idx, const struct origin *o);

/*
 * Report the unknown key @name at @ko: in mapping @here, at instance path
 * @child, with the nearest key of @prefix's children if one is near.
 * Return: -EINVAL.
 */
int cfg_unknown_key(struct ctx *x, const struct origin *ko, const char *prefix, const char *here,
		    const char *child, const char *name);

/*
 * The error of parser @p, which failed on the context's text, with the
 * key path it stopped at.  Return: -EINVAL, or -ENOMEM / -errno when it
 * was no syntax error (out of memory, a failed read).
 */
int cfg_report_syntax(struct ctx *x, yaml_parser_t *p);

/* ---------------------------------------------------------------------- */
/* Applying values (apply.c)                                              */
/* ---------------------------------------------------------------------- */

static inline yaml_node_t *seq_item(struct ctx *x, yaml_node_t *seq, int i)
{
	return yaml_document_get_node(x->doc, seq->data.sequence.items.start[i]);
}

static inline int seq_len(const yaml_node_t *seq)
{
	return (int)(seq->data.sequence.items.top - seq->data.sequence.items.start);
}

/* "a sequence", "a mapping" or the scalar as quoted in messages, in @buf. */
const char *cfg_node_desc(const yaml_node_t *n, char *buf, size_t len);

/*
 * One number @s (@plain: not quoted) for key @k at instance @idx (element
 * @sub for K_PAIR), range-checked, into *@dst.  Return: 0 or -EINVAL.
 */
int cfg_apply_number(struct ctx *x, int k, int idx, const char *sub, const char *s, bool plain,
		     const struct origin *o, double *dst);

/* A scalar for key @k, instance @idx, from the file or a --set.  Return: 0 or -EINVAL. */
int cfg_apply_scalar(struct ctx *x, int k, int idx, const char *s, bool plain,
		     const struct origin *o);

/*
 * The value node @n of leaf key @k, instance @idx; @o is where it came
 * from.  The key is marked present.  Return: 0 or -EINVAL.
 */
int cfg_apply_node(struct ctx *x, int k, int idx, yaml_node_t *n, const struct origin *o);

/* ---------------------------------------------------------------------- */
/* Overrides (override.c) and the pre-scan (prescan.c)                    */
/* ---------------------------------------------------------------------- */

/* Apply --set number @i of the context.  Return: 0, -EINVAL or -ENOMEM. */
int cfg_apply_override(struct ctx *x, int i);

/*
 * Before the document is built: nesting deeper than CFG_DEPTH_MAX, and the
 * first unknown key, refused on the event stream of the context's text.
 * Return: 0, -EINVAL or -ENOMEM.
 */
int cfg_prescan(struct ctx *x);

/* ---------------------------------------------------------------------- */
/* Checks (check.c)                                                       */
/* ---------------------------------------------------------------------- */

/*
 * A profile's points: at least 2, at most CFG_SEGMENTS_MAX, finite, times
 * in range and strictly increasing.  Return: the index of the bad point (or
 * -1 when it is about the count) with a message in @msg, or -2 if fine.
 */
int cfg_points_problem(const struct key *k, const struct cfg_profile *p, char *msg, size_t len);

/* Keys of the wrong profile type, then missing required keys.  Return: 0 or -EINVAL. */
int cfg_check_presence(struct ctx *x);

/* Every key's bounds, then the cross-key checks.  Return: 0 or -EINVAL. */
int cfg_check(struct ctx *x, const struct cfg *c);

#endif
