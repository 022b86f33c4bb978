/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * tree.h - a YAML file as a plain tree of mappings, sequences and scalar
 * texts, for readers that need a file's shape, not its meaning (flexrig
 * export copies a run's config.yaml into run.h5).  It validates nothing:
 * cfg_load is the only way to a config.  YAML stays inside config/.
 */
#ifndef FLEXRIG_CFG_TREE_H
#define FLEXRIG_CFG_TREE_H

#include <stdbool.h>
#include <stddef.h>

enum cfg_node_kind { CFG_NODE_MAP, CFG_NODE_SEQ, CFG_NODE_SCALAR };

struct cfg_node {
	enum cfg_node_kind kind;
	char *key;     /* its key in the parent mapping; NULL in a sequence and at the root */
	char *value;   /* CFG_NODE_SCALAR: the text, "" for an empty value */
	bool quoted;   /* a scalar written in quotes (a string, whatever it reads like) */
	bool null;     /* a plain empty scalar, `~` or `null`: no value */
	int line, col; /* where it starts, 1-based */
	size_t n;      /* children */
	struct cfg_node *first, *next; /* children in file order; the next sibling */
};

/*
 * cfg_tree_load - parse @path (one YAML document) into *@root.  Anchors
 * and aliases are followed; nesting deeper than 32 levels is refused.
 * Context: init.
 * Return: 0; -errno when the file cannot be read ("PATH: reason");
 * -EINVAL for a syntax error ("PATH:LINE:COL: problem") or an empty
 * document; -ENOMEM.
 */
int cfg_tree_load(const char *path, struct cfg_node **root, char *err, size_t errlen);

/* cfg_tree_get - the child of mapping @map with key @key, or NULL.  Context: any. */
const struct cfg_node *cfg_tree_get(const struct cfg_node *map, const char *key);

/* cfg_tree_free - release a tree from cfg_tree_load; NULL is fine.  Context: init. */
void cfg_tree_free(struct cfg_node *root);

#endif
