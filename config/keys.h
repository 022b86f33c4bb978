/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * keys.h - config/'s private view of the key table (config/keys.c): one
 * entry per key of the experiment file, with its type, place in struct
 * cfg, unit, bounds, flags, default and doc line.  Only config/ includes it.
 */
#ifndef FLEXRIG_CFG_KEYS_H
#define FLEXRIG_CFG_KEYS_H

#include <stddef.h>

#include "config/cfg.h"

#define ARRAY_SIZE(a) (sizeof(a) / sizeof((a)[0]))

enum key_type {
	K_MAP,	  /* a mapping of further keys */
	K_SEQ,	  /* a sequence of CFG_JOINTS mappings, joint 1 first; children are "path[]." */
	K_NUM,	  /* double */
	K_INT,	  /* int */
	K_U64,	  /* uint64_t, non-negative integer */
	K_ENUM,	  /* int-sized enum, spelled as in .names */
	K_STR,	  /* char[.size] */
	K_PATH,	  /* char[.size], resolved against the YAML file's directory */
	K_PAIR,	  /* double[CFG_JOINTS], written [joint 1, joint 2] */
	K_POINTS, /* struct cfg_profile .points/.n_points, written [[t_s, V], ...] */
	K_KV,	  /* struct cfg_params: a mapping of scalars, kept as text */
};

#define KF_REQ	    0x01 /* required when its parent is present (and the profile type fits) */
#define KF_LO_OPEN  0x02 /* lower bound excluded */
#define KF_HI_OPEN  0x04 /* upper bound excluded */
#define KF_MINUS1   0x08 /* -1 is also allowed, meaning "same as the rig" */
#define KF_SIGN	    0x10 /* exactly +1 or -1 */
#define KF_INTEGRAL 0x20 /* a whole number, though stored as a double */
#define KF_NONZERO  0x40 /* 0 excluded from the range */
#define KF_NONEMPTY 0x80 /* strings: "" rejected */
#define KF_BARE	    0x100 /* K_PATH: a bare name (no '/') stays a name, unresolved */
#define KF_BOTH	    0x200 /* K_PAIR: a single number is both joints' value */

/* Profile types a key belongs to; 0 = every type. */
#define PK(k)	(1u << (k))
#define PK_BB	PK(CFG_PROFILE_BANGBANG)
#define PK_SEG	PK(CFG_PROFILE_SEGMENTS)
#define PK_CSV	PK(CFG_PROFILE_CSV)
#define PK_TRAP PK(CFG_PROFILE_TRAPEZOID)
#define PK_SP	(PK(CFG_PROFILE_STEP) | PK(CFG_PROFILE_TRAPEZOID) | PK(CFG_PROFILE_MINJERK))
#define PK_MOVE (PK(CFG_PROFILE_TRAPEZOID) | PK(CFG_PROFILE_MINJERK))

struct key {
	const char *path; /* pattern: "rig.links[].mass_kg"; "[]" = one per joint */
	enum key_type type;
	size_t off;	  /* of joint 1's field in struct cfg */
	size_t stride;	  /* from joint 1's field to joint 2's, for keys under "[]" */
	size_t size;	  /* of the field; K_STR, K_PATH: the buffer's */
	const char *unit; /* as printed after values; "-" = dimensionless */
	double lo, hi;	  /* numeric bounds, closed unless KF_*_OPEN */
	unsigned flags;
	double def[CFG_JOINTS];	  /* default per joint (def[0] when not per joint) */
	const char *sdef;	  /* string default */
	const char *const *names; /* K_ENUM values, NULL-terminated */
	unsigned kinds;		  /* profile types the key belongs to (PK_*), 0 = all */
	const char *doc;	  /* one line for docs/config.md */
};

/* The table, in docs/config.md's order: a group before its keys. */
extern const struct key cfg_keys[];
extern const int cfg_n_keys;

/* profile.joints[].type's names, indexed by enum cfg_profile_kind, NULL-terminated */
extern const char *const cfg_kind_names[];

#endif
