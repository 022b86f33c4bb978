/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * prescan.c - the pass over the YAML event stream before a document is
 * built: nesting too deep and the first unknown key are refused as they
 * are read, in bounded memory.
 */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>

#include <yaml.h>

#include "config/internal.h"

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
	int gk, idx;		 /* the group key and instance, or SCAN_SKIP */
	int items;		 /* children so far (a mapping's alternate keys, values) */
	int key;		 /* a mapping's last key in the table, or SCAN_SKIP */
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
	cfg_group_prefix(f->gk, prefix, sizeof(prefix));
	f->key = cfg_key_lookup(prefix, f->gk < 0, name);
	if (f->key >= 0)
		return 0;
	ko = mark_origin(m, f->gk, f->idx);
	return cfg_unknown_key(x, &ko, prefix, *f->ipath ? f->ipath : "(root)", f->child, name);
}

int cfg_prescan(struct ctx *x)
{
	struct scan_frame *st = calloc(CFG_DEPTH_MAX, sizeof(*st));
	yaml_parser_t p;
	yaml_event_t ev;
	bool keys = true; /* still checking keys */
	int depth = 0, ret = 0;

	if (!st || !yaml_parser_initialize(&p)) {
		free(st);
		return cfg_report_oom(x, NULL, "(root)");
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

				ret = cfg_report(x, &o, "(root)",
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
				ret = scan_key(x, up, (const char *)ev.data.scalar.value,
					       ev.start_mark);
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
